"""Is the law local? lib.physics.locality's test of one law across heights against one law per height."""
import math

import numpy as np
import pytest

from lib.physics import locality


def _points(laws, rng, slopes=(17, 19, 21), err=0.002, key=(1.0, 0.0)):
    """Exact points of mu* = phi + b I_D per height {H: (phi, b)}, scattered by their errors."""
    out = []
    for h, (phi, b) in laws.items():
        for th in slopes:
            mu = np.tan(np.radians(th))
            i_d = (mu - phi) / b
            out.append(locality.Point(key=key, H=h, theta=th, I_D=i_d + rng.normal(0, 1e-3),
                                      I_D_err=1e-3, mu=mu + rng.normal(0, err), mu_err=err))
    return out


def test_one_law_for_all_heights_is_not_rejected():
    pts = _points({10: (0.26, 1.1), 20: (0.26, 1.1), 50: (0.26, 1.1)}, np.random.default_rng(1))
    loc, = locality.locality(pts)
    assert loc.local is True and loc.p > locality.SIGNIFICANCE
    assert loc.one.phi == pytest.approx(0.26, abs=0.01) and loc.one.b == pytest.approx(1.1, abs=0.1)
    assert set(loc.per) == {10, 20, 50} and loc.heights == (10, 20, 50)


def test_a_law_that_moves_with_height_is_rejected():
    pts = _points({10: (0.30, 1.1), 20: (0.27, 1.1), 50: (0.26, 1.1)}, np.random.default_rng(2))
    loc, = locality.locality(pts)
    assert loc.local is False and loc.p < 1e-6
    assert loc.per[10].phi > loc.per[50].phi + 0.02


def test_a_height_with_one_slope_is_judged_by_its_distance():
    rng = np.random.default_rng(3)
    pts = _points({20: (0.26, 1.1), 30: (0.26, 1.1)}, rng)
    far = _points({50: (0.30, 1.1)}, rng, slopes=(17,))
    loc, = locality.locality(pts + far)
    assert 50 in loc.alone and 50 not in loc.per
    assert loc.alone[50] > 3 and loc.local is False          # above the common law
    alone, = locality.locality(_points({30: (0.26, 1.1)}, rng, slopes=(17,)))
    assert alone.one is None and alone.local is None and math.isnan(alone.p)


def test_large_grain_layers():
    assert locality.large_layers(30, 0.75, 8) == pytest.approx(2.8125)
    assert locality.large_layers(30, 0, 1) == 0


def test_the_b_a_single_point_implies():
    law = locality.Law(phi=0.25, phi_err=0.0, b=0.6, b_err=0.05, chi2=0.0, dof=1, n=3)
    pt = locality.Point(key=(8.0, 0.75), H=50, theta=17, I_D=0.07, I_D_err=0.0, mu=0.32,
                        mu_err=0.0035)
    b, err = locality.implied_b(pt, law)
    assert b == pytest.approx(1.0) and err == pytest.approx(0.05)
