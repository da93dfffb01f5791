import dataclasses

import numpy as np
import pytest

from lib.physics import rheology, stats


def test_mean_diameter_eq4():
    d = rheology.mean_diameter([0.8, 0.4, 0.0, 0.0], [0.0, 0.4, 0.8, 0.0], dr=4.0)
    np.testing.assert_allclose(d[:3], [1.0, 2.5, 4.0])
    assert np.isnan(d[3])


def test_weight_above_uniform_layer_eq3():
    edges = np.arange(0.0, 31.0)
    nu = np.full(30, 0.8)
    p, tau = rheology.weight_above(edges, nu, 20.0)
    y = 0.5 * (edges[1:] + edges[:-1])
    np.testing.assert_allclose(p, 0.8 * (30 - y) * np.cos(np.radians(20)))
    np.testing.assert_allclose(tau / p, np.tan(np.radians(20)))


def test_flow_height_of_uniform_layer():
    edges = np.arange(0.0, 41.0)
    nu = np.where(edges[:-1] < 30, 0.8, 0.0)
    h, nu_bulk = rheology.flow_height(edges, nu)
    assert h == pytest.approx(30.0)
    assert nu_bulk == pytest.approx(0.8)


def test_block_error_of_independent_samples():
    rng = np.random.default_rng(1)
    x = rng.normal(0, 2.0, 200000)
    blocks = [x[s].mean() for s in stats.block_slices(len(x), 50)]
    assert stats.block_error(blocks) == pytest.approx(2.0 / np.sqrt(len(x)), rel=0.3)


def test_block_error_sees_correlation():
    # AR(1) with correlation 0.95: the true error is sqrt((1+a)/(1-a)) ~ 6.2x the naive one
    rng = np.random.default_rng(2)
    a, n = 0.95, 100000
    noise = rng.normal(size=n)
    x = np.empty(n)
    x[0] = 0.0
    for i in range(1, n):
        x[i] = a * x[i - 1] + noise[i]
    naive = x.std() / np.sqrt(n)
    blocks = [x[s].mean() for s in stats.block_slices(n, 20)]
    err = stats.block_error(blocks)
    assert err / naive == pytest.approx(np.sqrt((1 + a) / (1 - a)), rel=0.4)


def test_block_error_ignores_nan_blocks():
    err = stats.block_error([[1.0, np.nan], [3.0, np.nan], [2.0, 1.0]])
    assert err[0] == pytest.approx(np.std([1, 3, 2], ddof=1) / np.sqrt(3))
    assert np.isnan(err[1])


def test_bagnold_profile_gives_constant_inertial_number():
    # v(y) = (2/3) A (H^1.5 - (H - y)^1.5), P = nu cos(theta) (H - y): I = A sqrt(nu cos) ... const
    h, nu, th = 30.0, 0.8, np.radians(20)
    y = np.linspace(0.5, 25.5, 26)
    i_true = 0.2
    a = i_true * np.sqrt(nu * np.cos(th))
    vx = (2 / 3) * a * (h ** 1.5 - (h - y) ** 1.5)
    p = nu * np.cos(th) * (h - y)
    i = rheology.inertial_number(rheology.shear_rate(y, vx), 1.0, p)
    np.testing.assert_allclose(i[1:-1], i_true, rtol=2e-3)   # O(dy^2 / (H-y)^2) truncation


def test_pressure_shear_signs():
    sigma = np.array([[[1.0, -0.3], [-0.3, 2.0]]])
    p, tau = rheology.pressure_shear(sigma)
    assert p[0] == 2.0 and tau[0] == 0.3


def test_momentum_balance_of_an_exact_layer_and_of_its_sign_error():
    from tests.test_analysis import bagnold_run
    run, _ = bagnold_run(20.0, sr=0.5, dr=3.0)
    pr = run.profiles
    mask = pr.y < 25
    bal = rheology.momentum_balance(pr, 20.0, mask)
    assert bal.dP == pytest.approx(0.0, abs=1e-12) and bal.dtau == pytest.approx(0.0, abs=1e-12)
    assert bal.dP_err > 0 and bal.n == 25
    assert bal.tau_w / bal.P_w == pytest.approx(np.tan(np.radians(20.0)))
    assert bal.mu == pytest.approx(bal.tan_theta, rel=1e-9) and bal.mu_err >= 0
    assert bal.rel_max < 1e-9 and len(bal.rel) == 25
    none = rheology.momentum_balance(pr, 20.0, np.zeros(len(pr.y), bool))
    assert none.n == 0 and np.isnan(none.rel_max) and np.isnan(none.mu)
    flipped = pr.sigma * np.array([[1, -1], [-1, 1]])          # tau = +sigma_xy: the sign error
    bad = rheology.momentum_balance(pr, 20.0, mask, sigma=flipped)
    assert bad.dtau == pytest.approx(-2 * bal.tau_w) and bad.dP == pytest.approx(0.0, abs=1e-12)
    assert bad.dtau_err == pytest.approx(bal.dtau_err)         # the whole stress's errors


def test_flow_point_of_a_synthetic_bagnold_layer():
    from lib.physics.profiles import Profiles
    h, nu0, th, i_true = 30.0, 0.8, np.radians(20), 0.2
    edges = np.arange(0.0, 31.0)
    y = 0.5 * (edges[1:] + edges[:-1])
    a = i_true * np.sqrt(nu0 * np.cos(th))
    vx = (2 / 3) * a * (h ** 1.5 - (h - y) ** 1.5)
    p = nu0 * np.cos(th) * (h - y)
    sigma = np.zeros((30, 2, 2))
    sigma[:, 1, 1] = p
    sigma[:, 0, 1] = sigma[:, 1, 0] = -p * np.tan(th)
    nu = np.full(30, nu0)
    rng = np.random.default_rng(0)
    blocks = {"nu": np.tile(nu, (8, 1)), "nu_s": np.tile(nu, (8, 1)), "nu_l": np.zeros((8, 30)),
              "vx": vx * (1 + 0.01 * rng.normal(size=(8, 1))), "sigma": np.tile(sigma, (8, 1, 1, 1))}
    z = np.zeros(30)
    pr = Profiles(edges=edges, y=y, nu=nu, nu_s=nu, nu_l=z, vx=vx, sigma=sigma, sigma_kin=0 * sigma,
                  nu_err=z, nu_s_err=z, nu_l_err=z, vx_err=z, sigma_err=0 * sigma, n_samples=8,
                  t_first=0, t_last=1, blocks=blocks)
    fp = rheology.flow_point(pr, dr=3.0)
    assert fp.H == pytest.approx(30.0)
    assert fp.I_D == pytest.approx(i_true, rel=2e-3) and fp.I == pytest.approx(fp.I_D)
    assert fp.mu == pytest.approx(np.tan(th))
    assert fp.D == 1.0
    assert 0 < fp.I_D_err < 0.01 * i_true            # 1 % velocity noise between blocks
    assert fp.n_central == 20                         # centres 5.5 ... 24.5
    # block by block, in time's order: the blocks' spread is the error, a slower block shows
    per = rheology.block_points(pr, dr=3.0)
    assert set(per) == {"I_D", "mu", "I", "D", "nu"} and per["I_D"].shape == (8,)
    assert fp.I_D_err == pytest.approx(stats.block_error(per["I_D"]) * pr.err_factor)
    pr.blocks["vx"][0] *= 0.9
    slow = rheology.block_points(pr, dr=3.0)["I_D"]
    assert slow[0] == pytest.approx(0.9 * per["I_D"][0]) and np.all(slow[1:] == per["I_D"][1:])
    no_blocks = dataclasses.replace(pr, blocks=None)
    assert rheology.block_points(no_blocks, 3.0) is None
    assert np.isnan(rheology.flow_point(no_blocks, 3.0).I_D_err)


def test_friction_fit_recovers_parameters_within_errors():
    from lib.physics.lawfit import fit_friction_law
    rng = np.random.default_rng(4)
    phi, b = 0.27, 0.55
    hits = 0
    for trial in range(200):
        x = rng.uniform(0.02, 0.3, 12)
        s = np.full(12, 0.01)
        y = phi + b * x + rng.normal(0, s)
        f = fit_friction_law(x, y, s)
        hits += abs(f.phi - phi) < f.phi_err and abs(f.b - b) < f.b_err
    # both within one sigma: about 0.68^2 < p < 0.68 (they are correlated); never all, never few
    assert 0.4 * 200 < hits < 0.8 * 200


def test_friction_fit_with_errors_in_x():
    from lib.physics.lawfit import fit_friction_law
    x = np.array([0.05, 0.1, 0.15, 0.2, 0.25])
    f = fit_friction_law(x, 0.3 + 0.5 * x, np.full(5, 0.01), np.full(5, 0.01))
    assert f.phi == pytest.approx(0.3) and f.b == pytest.approx(0.5)
    with pytest.raises(ValueError, match="two finite"):
        fit_friction_law([0.1, np.nan], [0.3, 0.4])


def test_friction_fit_is_not_flattened_by_scatter_in_I_D():
    """Ramp windows scatter in I_D by a good part of the range (D_r = 8: 0.03 of 0.04); a fit
    of mu* on I_D as if I_D were exact gives b x var(true) / var(measured) (here ~0.4 b).
    With the errors in I_D the line is York's: b within its error, the error honest."""
    from lib.physics.lawfit import fit_friction_law
    rng = np.random.default_rng(7)
    pulls, naive = [], []
    for trial in range(200):
        truth = rng.uniform(0.05, 0.2, 60)
        sx, sy = np.full(60, 0.03), np.full(60, 0.01)
        x, y = truth + rng.normal(0, sx), 0.28 + 0.6 * truth + rng.normal(0, sy)
        f = fit_friction_law(x, y, sy, sx)
        pulls.append((f.b - 0.6) / f.b_err)
        naive.append(fit_friction_law(x, y, sy).b)
    assert abs(np.mean(pulls)) < 0.25 and 0.8 < np.std(pulls) < 1.25
    var_true = 0.15 ** 2 / 12                        # the dilution the errors in x undo
    assert np.mean(naive) == pytest.approx(0.6 * var_true / (var_true + 0.03 ** 2), rel=0.1)


def test_friction_fit_limits_and_symmetry():
    from lib.physics.lawfit import fit_friction_law
    rng = np.random.default_rng(3)
    x = rng.uniform(0.02, 0.3, 15)
    sy, sx = rng.uniform(0.005, 0.02, 15), rng.uniform(0.005, 0.02, 15)
    y = 0.27 + 0.55 * x + rng.normal(0, sy)
    # no error in x: weighted least squares, closed form
    w = 1 / sy ** 2
    a = np.array([[w.sum(), (w * x).sum()], [(w * x).sum(), (w * x * x).sum()]])
    phi, b = np.linalg.solve(a, [(w * y).sum(), (w * x * y).sum()])
    f = fit_friction_law(x, y, sy)
    assert (f.phi, f.b) == pytest.approx((phi, b), rel=1e-9)
    assert f.b_err == pytest.approx(np.sqrt(np.linalg.inv(a)[1, 1]) * max(1, np.sqrt(f.chi2 / f.dof)))
    # errors in both: the line does not depend on which axis is which (York's property)
    xy, yx = fit_friction_law(x, y, sy, sx), fit_friction_law(y, x, sx, sy)
    assert yx.b == pytest.approx(1 / xy.b, rel=1e-8)
    assert -yx.phi / yx.b == pytest.approx(xy.phi, rel=1e-8)


def test_serial_points_widen_the_errors_when_their_noise_is_correlated():
    from lib.physics.lawfit import fit_friction_law
    rng = np.random.default_rng(5)
    n = 200
    x = np.linspace(0.03, 0.15, n)
    noise = np.convolve(rng.normal(0, 0.01, n + 9), np.ones(10) / np.sqrt(10), "valid")
    y, s = 0.28 + 0.8 * x + noise, np.full(n, 0.01)
    white, serial = fit_friction_law(x, y, s), fit_friction_law(x, y, s, serial=True)
    assert serial.b == white.b and serial.b_err > 2 * white.b_err
    rng_y = 0.28 + 0.8 * x + rng.normal(0, 0.01, n)
    assert fit_friction_law(x, rng_y, s, serial=True).b_err < 1.3 * fit_friction_law(x, rng_y, s).b_err


def test_window_errors_come_to_the_windows_scatter_about_the_trend():
    from lib.physics.lawfit import window_errors
    rng = np.random.default_rng(2)
    theta = np.linspace(17, 21, 200)
    stated = np.linspace(0.002, 0.004, 200)
    v = 0.04 + 0.02 * (theta - 17) + 0.003 * (theta - 17) ** 2 + rng.normal(0, 3 * stated)
    out = window_errors(theta, v, stated)
    assert out / stated == pytest.approx(np.full(200, 3.0), rel=0.15)   # relative sizes kept
    with pytest.raises(ValueError, match="finite windows"):
        window_errors(theta[:4], v[:4], stated[:4])


def test_why_unusable_is_the_one_filter_of_mixture_points():
    from lib.study.catalogue import why_unusable
    ok = {"status": "complete", "steady": "steady"}
    assert why_unusable(ok) == ""
    assert "failed" in why_unusable(dict(ok, status="failed: overlap"))
    assert "not steady" in why_unusable(dict(ok, steady="not steady"))
    assert "stopped" in why_unusable(dict(ok, steady="stopped"))
    assert why_unusable(ok, has_profiles=False) == "no profiles"


def _ar1(rng, shape, a):
    from scipy.signal import lfilter
    z = rng.normal(size=shape) * np.sqrt(1 - a ** 2)
    z[..., 0] /= np.sqrt(1 - a ** 2)              # start in the stationary distribution
    return lfilter([1.0], [1.0, -a], z, axis=-1)


def test_correlation_time_of_an_exponentially_correlated_series():
    dt = 0.5
    x = _ar1(np.random.default_rng(3), 200000, np.exp(-dt / 20.0))
    assert stats.correlation_time(x, dt) == pytest.approx(20.0, rel=0.1)
    short = _ar1(np.random.default_rng(6), (60, 1200), np.exp(-dt / 20.0))   # T = 30 tau
    assert np.median([stats.correlation_time(xi, dt) for xi in short]) == pytest.approx(20, rel=0.2)
    assert stats.correlation_time(np.random.default_rng(4).normal(size=20000), dt) < 2 * dt
    assert np.isnan(stats.correlation_time(np.ones(100), dt))


def test_error_factor_of_records_as_long_as_the_chute_averages():
    # 600 t0 records in 10 blocks: tau = 100 t0 (the chute's drifts) needs ~2.1, tau = 2 t0 ~1
    dt, n = 0.5, 1200
    sl = stats.block_slices(n, 10)
    for tau, lo, hi in ((100.0, 1.6, 2.6), (2.0, 0.95, 1.1)):
        x = _ar1(np.random.default_rng(9), (120, n), np.exp(-dt / tau))
        true = x.mean(axis=1).std()
        rms = np.sqrt(np.mean([stats.block_error([xi[s].mean() for s in sl]) ** 2 for xi in x]))
        f = np.median([stats.error_factor(xi, dt, 10)[1] for xi in x])
        assert lo < f < hi
        assert f * rms == pytest.approx(true, rel=0.2)


def test_widened_errors_of_a_slow_record_match_its_scatter_in_one_window_and_the_next():
    # successive 600 t0 windows of records correlated over 100 t0 (T / tau = 6, the slowest
    # law points): the rms widened error matches the true scatter of a window's mean, and the
    # means of the two windows differ by z combined errors with E[z^2] near 1; a cap of tau at
    # T / 10 leaves both short (rms 0.8, E[z^2] 2.0 here against 1.45)
    dt, n, tau, pairs = 0.5, 1200, 100.0, 150
    x = _ar1(np.random.default_rng(11), (pairs, 2 * n), np.exp(-dt / tau))
    first, err, z2 = [], {"cap": [], "T/10": []}, {"cap": [], "T/10": []}
    for xi in x:
        w = (xi[:n], xi[n:])
        eb = [float(stats.block_error(stats.block_means(v, 10))) for v in w]
        taus, fac = zip(*(stats.error_factor(v, dt, 10) for v in w))
        t10 = [stats.block_error_factor(min(t, n * dt / 10), n * dt / 10, 10) for t in taus]
        d = w[1].mean() - w[0].mean()
        first.append(w[0].mean())
        for k, f in (("cap", fac), ("T/10", t10)):
            err[k].append(eb[0] * f[0])
            z2[k].append(d ** 2 / ((eb[0] * f[0]) ** 2 + (eb[1] * f[1]) ** 2))
    rms = {k: np.sqrt(np.mean(np.square(v))) / np.std(first) for k, v in err.items()}
    assert stats.RESOLVED == pytest.approx(1 / 6)
    assert 0.85 < rms["cap"] < 1.15 and rms["T/10"] < 0.85
    assert 0.7 < np.mean(z2["cap"]) < 1.6 < np.mean(z2["T/10"])


def test_block_error_factor_restores_the_true_scatter_of_means():
    # 10 blocks of 60 t0 of a series correlated over 100 t0 (the chute's drifts): block errors
    # are ~2x too small, and the factor corrects them to the scatter between realisations
    dt, tau, n_blocks, n = 0.5, 100.0, 10, 1200
    x = _ar1(np.random.default_rng(5), (2000, n), np.exp(-dt / tau))
    true = x.mean(axis=1).std()
    sl = stats.block_slices(n, n_blocks)
    errs = [stats.block_error([xi[s].mean() for s in sl]) for xi in x]
    rms = np.sqrt(np.mean(np.square(errs)))
    f = stats.block_error_factor(tau, n * dt / n_blocks, n_blocks)
    assert 1.7 < f < 2.6 and true / rms > 1.7
    assert f * rms == pytest.approx(true, rel=0.1)
    assert stats.block_error_factor(0.1, 60.0, 10) == pytest.approx(1.0, abs=0.01)
    assert stats.block_error_factor(float("nan"), 60.0, 10) == 1.0


def test_serial_factor_is_one_for_white_noise_and_the_ar1_factor_otherwise():
    from lib.physics.stats import serial_factor
    rng = np.random.default_rng(11)
    assert serial_factor(rng.normal(size=400)) == pytest.approx(1.0, abs=0.1)
    x = np.zeros(4000)
    for k in range(1, len(x)):                       # AR(1), r1 = 0.5: sqrt(1.5 / 0.5)
        x[k] = 0.5 * x[k - 1] + rng.normal()
    assert serial_factor(x) == pytest.approx(np.sqrt(3.0), rel=0.05)
    assert serial_factor([1.0, 2.0, 3.0]) == 1.0     # too few points to tell


def test_block_means_are_the_means_over_block_slices():
    from lib.physics import stats
    x = np.random.default_rng(3).normal(size=1001)
    for k in (2, 7, 250):
        want = [x[s].mean() for s in stats.block_slices(len(x), k)]
        np.testing.assert_allclose(stats.block_means(x, k), want, rtol=0, atol=1e-14)
