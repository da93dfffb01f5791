"""lib.replicas on replicas of known scatter: the ratio, chi-square and pooled factor find the
factor by which stated errors fall short, and honest errors pass."""
import numpy as np
import pytest

from lib import params, replicas


def test_honest_errors_give_ratio_one_and_chi2_inside_its_range():
    rng = np.random.default_rng(2)
    x = 0.05 + 0.002 * rng.normal(size=400)
    s = replicas.scatter(x, np.full(400, 0.002))
    assert s.ratio == pytest.approx(1.0, abs=0.1)
    assert s.chi2_lo < s.chi2 / s.dof < s.chi2_hi
    assert s.ratio_lo < 1.0 < s.ratio_hi


def test_understated_errors_are_found_with_their_factor():
    rng = np.random.default_rng(2)
    scenes = [replicas.scatter(m + 0.003 * rng.normal(size=4), np.full(4, 0.001))
              for m in np.linspace(0.03, 0.09, 60)]
    k, lo, hi = replicas.pooled_factor(scenes)
    assert lo < 3.0 < hi and k == pytest.approx(3.0, rel=0.15)
    one = scenes[0]
    assert one.n == 4 and one.dof == 3
    # four replicas alone: the ratio's 95 % range spans a factor of about 6.6
    assert one.ratio_hi / one.ratio_lo == pytest.approx(6.58, rel=0.01)


def test_nan_values_are_dropped_and_too_few_give_nan():
    s = replicas.scatter([0.1, np.nan, 0.12], [0.01, 0.01, np.nan])
    assert s.n == 1 and np.isnan(s.ratio)


def test_replicas_are_grouped_by_everything_but_the_seed():
    a = params.validate(params.defaults({"seed": 1}))
    b = dict(a, seed=2, out="x.h5", resume=1)
    c = dict(a, seed=3, theta=20.0)
    g = replicas.group([(a, "a"), (b, "b"), (c, "c")])
    assert sorted(map(sorted, g.values())) == [["a", "b"], ["c"]]


def test_relative_floor_recovers_a_quenched_scatter_and_is_zero_for_honest_errors():
    rng = np.random.default_rng(4)
    scenes = []
    for m in np.linspace(0.03, 0.09, 80):
        own = m * (1 + 0.04 * rng.normal(size=4))          # each seed's own mean: 4 %
        scenes.append((own + 0.01 * m * rng.normal(size=4), np.full(4, 0.01 * m)))
    assert replicas.relative_floor(scenes) == pytest.approx(0.04, rel=0.15)
    honest = [(m + 0.002 * rng.normal(size=4), np.full(4, 0.002)) for m in np.linspace(0.5, 1, 80)]
    assert replicas.relative_floor(honest) < 0.002
