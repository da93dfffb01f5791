"""The design of a law's extensions (lib.physics.lawfit.extension_design): the cheapest
extension averaging times that bring the fit's predicted phi and b errors to their targets."""
import numpy as np
import pytest

from lib.physics import lawfit

PHI, B = 0.26, 1.0


def law(x, sx=0.002, sy=0.004, t=600.0, noise=None):
    """(i_d, i_err, mu, mu_err, t_avg) of points on the line at ``x`` (on it exactly, or
    scattered by ``noise``, a numpy Generator, by their errors)."""
    x = np.asarray(x, float)
    n = len(x)
    mu = PHI + B * x
    if noise is not None:
        mu = mu + sy * noise.normal(size=n)
    return x, np.full(n, sx), mu, np.full(n, sy), np.full(n, float(t))


def errors(pts, extra):
    return lawfit.extended_errors(*pts, extra)


def test_with_no_extension_the_predicted_errors_are_the_fits_own():
    rng = np.random.default_rng(3)
    x, sx, mu, sy, t = law([0.03, 0.07, 0.1, 0.16], noise=rng)
    sx = sx * np.array([1.0, 2.0, 0.5, 1.5])
    f = lawfit.fit_friction_law(x, mu, sy, sx)
    assert errors((x, sx, mu, sy, t), np.zeros(4)) == pytest.approx((f.phi_err, f.b_err), rel=1e-12)


def test_the_predicted_errors_are_those_of_the_fit_with_the_extensions_as_points_of_their_own():
    """Points on the line (chi^2 = 0): York's fit of the points and of extensions at the same
    I_D, errors scaled by sqrt(t_avg / extra), gives the predicted errors exactly."""
    x, sx, mu, sy, t = law([0.03, 0.07, 0.12, 0.2])
    sx = sx * np.array([1.0, 2.0, 0.5, 1.5])
    extra = np.array([1200.0, 0.0, 300.0, 2400.0])
    on = extra > 0
    k = np.sqrt(t[on] / extra[on])
    f = lawfit.fit_friction_law(np.r_[x, x[on]], np.r_[mu, mu[on]], np.r_[sy, sy[on] * k],
                                np.r_[sx, sx[on] * k])
    assert errors((x, sx, mu, sy, t), extra) == pytest.approx((f.phi_err, f.b_err), rel=1e-9)


def test_extending_every_point_by_the_same_factor_divides_the_errors_by_its_root():
    pts = law([0.05, 0.1, 0.15])
    phi0, b0 = errors(pts, np.zeros(3))
    phi3, b3 = errors(pts, 3.0 * pts[4])               # 4 times the averaging in all
    assert (phi3, b3) == pytest.approx((phi0 / 2, b0 / 2), rel=1e-9)


def test_only_b_short_symmetric_points_the_middle_one_gets_nothing():
    pts = law([0.05, 0.10, 0.15])
    _, b0 = errors(pts, np.zeros(3))
    dt = lawfit.extension_design(*pts, np.ones(3), 1.0, b0 / 3)
    assert dt[1] == 0.0 and dt[0] == pytest.approx(dt[2], rel=1e-6)
    # var b = 1 / sum w (x - x_w)^2: the middle point adds nothing, the ends need 9 times more
    assert dt[0] == pytest.approx(8 * 600.0, rel=1e-6)
    assert errors(pts, dt)[1] <= b0 / 3 * (1 + 1e-6)


def test_only_phi_short_the_point_nearest_zero_gets_the_most_and_the_middle_nothing():
    pts = law([0.05, 0.10, 0.15])
    phi0, _ = errors(pts, np.zeros(3))
    dt = lawfit.extension_design(*pts, np.ones(3), phi0 / 2, 10.0)
    assert dt[1] == 0.0 and dt[0] > dt[2] > 0.0


@pytest.mark.parametrize("seed", range(6))
def test_the_design_meets_the_targets_and_is_never_dearer_than_the_uniform_factor(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 7))
    x = np.sort(rng.uniform(0.02, 0.25, n))
    pts = law(x, noise=rng)
    pts = (pts[0], pts[1] * rng.uniform(0.5, 2, n), pts[2], pts[3] * rng.uniform(0.5, 2, n),
           rng.uniform(300, 2000, n))
    cost = rng.uniform(1, 3, n)
    phi0, b0 = errors(pts, np.zeros(n))
    target = (phi0 / rng.uniform(1.2, 3), b0 / rng.uniform(1.2, 3))
    for shortest, step in ((0.0, 0.0), (pts[4], 50.0)):
        dt = lawfit.extension_design(*pts, cost, *target, shortest=shortest, step=step)
        phi, b = errors(pts, dt)
        assert phi <= target[0] * (1 + 1e-6) and b <= target[1] * (1 + 1e-6)
        assert np.all((dt == 0) | (dt >= np.asarray(shortest) - 1e-9))
        if step:
            assert np.allclose(dt / step, np.round(dt / step))
        factor = max((phi0 / target[0]) ** 2, (b0 / target[1]) ** 2)
        uniform = np.maximum(factor - 1, 1.0 if step else 0.0) * pts[4]
        if step:
            uniform = step * np.ceil(uniform / step - 1e-9)
        assert cost @ dt <= cost @ uniform * (1 + 1e-9)


def test_no_other_allocation_that_meets_the_targets_is_cheaper():
    """Random allocations: every one that reaches the targets costs at least the design's."""
    rng = np.random.default_rng(11)
    pts = law([0.03, 0.06, 0.11, 0.17], noise=rng)
    cost = np.array([1.0, 1.0, 1.0, 2.0])                  # the last point in a longer cell
    phi0, b0 = errors(pts, np.zeros(4))
    target = (phi0 / 2, b0 / 1.5)
    best = cost @ lawfit.extension_design(*pts, cost, *target)
    for _ in range(3000):
        dt = rng.exponential(1.0, 4) * rng.uniform(0, 20000)
        phi, b = errors(pts, dt)
        if phi <= target[0] and b <= target[1]:
            assert cost @ dt >= best * (1 - 1e-6)


def test_a_dearer_point_gets_less():
    pts = law([0.05, 0.10, 0.15])
    _, b0 = errors(pts, np.zeros(3))
    cheap = lawfit.extension_design(*pts, np.ones(3), 1.0, b0 / 2)
    dear = lawfit.extension_design(*pts, np.array([1.0, 1.0, 4.0]), 1.0, b0 / 2)
    assert dear[2] < cheap[2] and dear[0] > cheap[0]


def test_a_law_that_meets_the_targets_gets_nothing():
    pts = law([0.05, 0.10, 0.15])
    phi0, b0 = errors(pts, np.zeros(3))
    assert lawfit.extension_design(*pts, np.ones(3), phi0, b0, shortest=pts[4],
                                   step=50.0).tolist() == [0.0, 0.0, 0.0]


def test_the_shortest_extension_is_kept_or_the_point_left_out():
    pts = law([0.05, 0.10, 0.15])
    _, b0 = errors(pts, np.zeros(3))
    dt = lawfit.extension_design(*pts, np.ones(3), 1.0, b0 * 0.95, shortest=600.0, step=50.0)
    # a few per cent on b: one end extended by the shortest worth a job, nothing else
    assert sorted(dt.tolist()) == [0.0, 0.0, 600.0]


@pytest.mark.parametrize("change, match", [
    (dict(i_d=[0.1, 0.1, 0.1]), "distinct I_D"),
    (dict(i_d=[0.1]), "shape"),
    (dict(mu_err=[0.004, 0.0, 0.004]), "mu_err must be > 0"),
    (dict(t_avg=[600.0, np.nan, 600.0]), "non-finite"),
    (dict(cost=[1.0, -1.0, 1.0]), "cost must be > 0"),
    (dict(phi_target=0.0), "targets must be > 0"),
    (dict(shortest=-1.0), "shortest and step"),
])
def test_degenerate_inputs_are_refused_in_one_line(change, match):
    x, sx, mu, sy, t = law([0.05, 0.10, 0.15])
    kw = dict(i_d=x, i_err=sx, mu=mu, mu_err=sy, t_avg=t, cost=np.ones(3), phi_target=0.001,
              b_target=0.01)
    kw.update(change)
    with pytest.raises(ValueError, match=match) as err:
        lawfit.extension_design(**kw)
    assert "\n" not in str(err.value)
