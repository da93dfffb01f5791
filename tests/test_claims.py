"""lib.physics.claims on Bagnold layers of known segregation and shear: each measure finds what the
layer was built with, and says no where the claim does not hold."""
import dataclasses

import numpy as np
import pytest

from lib.physics import claims
from tests.test_analysis import bagnold_run


def test_a_layer_graded_from_small_to_large_has_three_layers_and_D_from_1_to_Dr():
    run, _ = bagnold_run(17, sr=0.5, dr=4.0)
    lay = claims.layers(run.profiles, 4.0)
    assert lay.three_layers and lay.small > 3 and lay.large > 3 and lay.mixed > 10
    assert lay.c_bed < 0.05 and lay.c_top > 0.9
    assert lay.D_bed == pytest.approx(1.0, abs=0.2) and lay.D_top > 3.5


def test_a_mono_layer_or_an_inverted_one_has_not():
    mono, _ = bagnold_run(17)
    assert not claims.layers(mono.profiles, 1.0).three_layers
    run, _ = bagnold_run(17, sr=0.5, dr=4.0)
    pr = run.profiles
    flipped = dataclasses.replace(pr, nu_s=pr.nu_l, nu_l=pr.nu_s)    # large grains at the bed
    assert not claims.layers(flipped, 4.0).three_layers


def test_weight_balance_of_a_layer_in_equilibrium_and_of_one_that_is_not():
    run, _ = bagnold_run(20)
    dev, ratio, tan = claims.weight_balance(run.profiles, 20)
    assert dev < 0.01 and ratio == pytest.approx(tan, rel=1e-9)
    pr = run.profiles
    light = dataclasses.replace(pr, sigma=pr.sigma * 0.9)
    assert claims.weight_balance(light, 20)[0] == pytest.approx(0.1, abs=0.01)


@pytest.mark.parametrize("beta", [1.0, 0.0])
def test_shear_ratio_between_the_layers_follows_D_under_Bagnold_scaling(beta):
    run, _ = bagnold_run(17, sr=0.5, dr=4.0, beta=beta)
    ratio, d_ratio = claims.shear_ratio(run.profiles, 4.0)
    assert d_ratio > 2
    assert ratio == pytest.approx(d_ratio if beta == 1.0 else 1.0, rel=0.05)


def test_basal_shear_sees_a_sliding_layer():
    run, _ = bagnold_run(17)
    pr = run.profiles
    assert 1.0 < claims.basal_shear(pr) < 1.6
    vx = pr.vx + np.where(pr.y > 2, 3.0, 1.5 * pr.y)          # 3 sqrt(g d_s) gained in 2 d_s
    assert claims.basal_shear(dataclasses.replace(pr, vx=vx)) > 2


def test_law_difference_in_combined_errors():
    from lib.physics import claims
    z = claims.law_difference(dict(phi=0.29, phi_err=0.003, b=0.8, b_err=0.06),
                              dict(phi=0.26, phi_err=0.004, b=1.1, b_err=0.08))
    assert z == pytest.approx((6.0, -3.0))


def test_b_trend_recovers_a_plane_and_refuses_too_few_mixtures():
    from lib.physics import claims
    fits = [dict(Dr=dr, Sr=sr, b=1.2 - 0.05 * dr - 0.4 * sr, b_err=0.05)
            for dr in (2, 4, 8) for sr in (0.25, 0.75)]
    (c_dr, e_dr), (c_sr, e_sr) = claims.b_trend(fits)
    assert c_dr == pytest.approx(-0.05) and c_sr == pytest.approx(-0.4)
    assert 0 < e_dr < 0.05 and 0 < e_sr < 0.3
    assert claims.b_trend(fits[:3]) is None
    assert claims.b_trend([dict(f, Sr=0.5) for f in fits]) is None       # one S_r only
