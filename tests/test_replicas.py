"""lib.study.replicas on replicas of known scatter: the ratio, chi-square and pooled factor find the
factor by which stated errors fall short, and honest errors pass."""
import numpy as np
import pytest

from lib.physics import params
from lib.study import replicas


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


def test_combine_takes_the_larger_of_stated_and_scatter_errors():
    m, e = replicas.combine([1.0, 1.2, 0.8, 1.0], [0.01, 0.01, 0.01, 0.01])
    assert m == pytest.approx(1.0) and e == pytest.approx(np.std([1, 1.2, 0.8, 1], ddof=1) / 2)
    m, e = replicas.combine([1.0, 1.0001], [0.1, 0.1])
    assert e == pytest.approx(np.sqrt(0.02) / 2)
    assert replicas.combine([2.0], [0.1]) == (2.0, 0.1)


def test_aggregate_combines_the_seeds_of_one_scene():
    from lib.study import aggregate
    base = dict(Dr=3.0, Sr=0.5, theta=17.0, H=30.0, L=50.0, kn=1e5, dtFrac=0.1, e=0.1, mu=0.4,
                detectSteady=1, status="complete", steady="steady")
    q = {k: 1.0 for k in ("I_D", "I", "mu_star", "nu_bulk", "D_central", "vx_mean", "vx_surface",
                          "vx_slip", "y_large")}
    q.update({k + "_err": 0.01 for k in list(q)})
    rows = [dict(base, seed=s, **dict(q, I_D=0.03 + 0.001 * s)) for s in (1, 2, 3)]
    rows.append(dict(base, seed=4, theta=20.0, **q))
    rows.append(dict(base, seed=5, status="failed: x", **q))
    out = aggregate.combine_replicas(rows)
    three = next(r for r in out if r["theta"] == 17.0)
    assert three["R"] == 3 and three["seeds"] == "1 2 3"
    assert three["I_D"] == pytest.approx(0.032) and three["I_D_err"] == pytest.approx(0.01 * np.sqrt(3) / 3)


def test_calibrate_sets_a_floor_only_where_the_excess_is_significant():
    rng = np.random.default_rng(6)
    quenched, honest = [], []
    for m in np.linspace(1, 2, 6):
        own = m * (1 + 0.05 * rng.normal(size=4))
        quenched.append((own + 0.005 * m * rng.normal(size=4), np.full(4, 0.005 * m)))
        honest.append((m + 0.01 * rng.normal(size=4), np.full(4, 0.01)))
    floors = replicas.calibrate({"vx_mean": quenched, "I_D": honest})
    assert set(floors) == {"vx_mean"} and 0.02 < floors["vx_mean"] < 0.1
    assert floors["vx_mean"] == float(f"{floors['vx_mean']:.2g}")
