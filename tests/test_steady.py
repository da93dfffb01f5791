import numpy as np
import pytest

from lib.physics import steady


def noisy(t, mean, rng, amp=0.05, corr=0.9):
    """mean(t) plus AR(1) noise of relative amplitude ``amp`` (correlated samples)."""
    e = np.empty(len(t))
    e[0] = 0
    z = rng.normal(size=len(t)) * np.sqrt(1 - corr ** 2)
    for i in range(1, len(t)):
        e[i] = corr * e[i - 1] + z[i]
    return mean * (1 + amp * e)


def test_transient_then_steady_is_detected_after_the_transient():
    rng = np.random.default_rng(0)
    t = np.arange(0, 1000, 0.5)
    tau = 80.0
    vx = noisy(t, 5 * (1 - np.exp(-t / tau)) + 1e-3, rng, amp=0.01)   # ~1 %, as v_x(t) of a real flow
    t_s = steady.first_steady(t, {"vx": (vx, None)}, window=50, rel_tol=0.02)
    assert t_s is not None
    # the remaining drift 5 exp(-t/tau) must be below a few % of 5 by then
    assert 5 * np.exp(-t_s / tau) < 0.2
    assert t_s < 600


def test_accelerating_flow_is_never_steady():
    rng = np.random.default_rng(1)
    t = np.arange(0, 1000, 0.5)
    vx = noisy(t, 1 + 0.02 * t, rng)              # a steep slope: v grows without bound
    assert steady.first_steady(t, {"vx": (vx, None)}, window=50, rel_tol=0.02) is None


def test_steady_velocity_but_still_segregating_is_not_steady():
    rng = np.random.default_rng(2)
    t = np.arange(0, 1000, 0.5)
    vx = noisy(t, np.full(len(t), 5.0), rng)
    y_large = 10 + 0.01 * t                       # large grains still rising, 0.5 d_s per window
    series = {"vx": (vx, None), "y_large": (y_large, 30.0)}
    assert steady.first_steady(t, series, window=50, rel_tol=0.01) is None
    assert steady.first_steady(t, {"vx": (vx, None)}, window=50, rel_tol=0.01) == pytest.approx(0.0)


def test_nan_series_is_ignored_and_short_records_are_not_steady():
    t = np.arange(0, 100, 0.5)
    flat = np.full(len(t), 2.0)
    assert steady.is_steady(t, {"vx": (flat, None), "y_large": (np.full(len(t), np.nan), 1)},
                            t_now=99.5, window=30, rel_tol=0.01)
    assert not steady.is_steady(t, {"vx": (flat, None)}, t_now=50, window=30, rel_tol=0.01)


def test_default_window_waits_out_a_slow_segregation_tail():
    # shaped on the Dr = 3, Sr = 1/2, theta = 20 deg run: v_x creeps up ~15 % over ~1000 t0
    from lib.physics import params
    rng = np.random.default_rng(3)
    t = np.arange(0, 2000, 0.5)
    vx = noisy(t, 5.35 - 1.2 * np.exp(-t / 400), rng, amp=0.01)
    d = params.defaults()
    t_s = steady.first_steady(t, {"vx": (vx, None)}, d["steadyWindow"], d["steadyTol"])
    # noise-limited (3 standard errors of the trend): about 4 % of creep is left at detection
    assert t_s is not None and 1.2 * np.exp(-t_s / 400) < 0.05 * 5.35
    early = steady.first_steady(t, {"vx": (vx, None)}, 50, 0.02)         # the former defaults
    assert early < t_s


def test_a_flow_that_starts_to_stop_loses_its_steadiness():
    rng = np.random.default_rng(5)
    t = np.arange(0, 900, 0.5)
    vx = noisy(t, np.where(t < 300, 0.85, 0.85 * np.exp(-(t - 300) / 150)), rng, amp=0.01)
    series = {"vx": (vx, None)}
    assert steady.is_steady(t, series, 290, 50, 0.02)                  # flat at first
    assert not steady.is_steady(t, series, 600, 50, 0.02, slack=2.0)   # then decaying: revoked
    flat = noisy(t, np.full(len(t), 0.85), rng, amp=0.01)
    assert steady.is_steady(t, {"vx": (flat, None)}, 600, 50, 0.02, slack=2.0)


def test_halves_steadiness_verdict():
    rng = np.random.default_rng(0)
    t = np.arange(0, 400, 0.5)
    flat = 5 + 0.1 * rng.normal(size=len(t))
    assert steady.steadiness(t, flat, 200, 10)[0] == "steady"
    ramp = 0.05 * t + 0.1 * rng.normal(size=len(t))       # accelerating flow
    assert steady.steadiness(t, ramp, 200, 10)[0] == "not steady"
    assert steady.steadiness(t, flat, 399, 10)[0] == "unknown"


def test_is_stopped_on_the_window_mean():
    from lib.physics.steady import STOPPED_VX, is_stopped
    assert is_stopped([0.0, 0.5 * STOPPED_VX, -0.5 * STOPPED_VX])
    assert not is_stopped([2 * STOPPED_VX] * 3)
    assert not is_stopped([-2 * STOPPED_VX] * 3)


def test_a_decay_then_plateau_inside_the_span_is_not_steady():
    # a 30 % transient that ends in the first sixth of the span: the scatter of the block means
    # about a straight line is dominated by the curvature and used to excuse the trend (the
    # e = 0.99 pile was 'steady' from t = 4); the successive-difference noise is not fooled
    rng = np.random.default_rng(7)
    t = np.arange(0, 1200, 0.5)
    x = noisy(t, 1 + 0.3 * np.exp(-t / 40), rng, amp=0.01)
    assert not steady.is_steady(t, {"x": (x, None)}, 600, 200, 0.01)
    assert steady.is_steady(t, {"x": (x, None)}, 800, 200, 0.01)     # once the span is past it


def test_flat_correlated_noise_is_steady_in_most_spans():
    # the stricter noise estimate must not reject a stationary flow: 1 % AR(1) noise with a
    # correlation time of ~10 t0, spans of 3 x 200 t0 at the default tolerance
    rng = np.random.default_rng(8)
    t = np.arange(0, 6000, 0.5)
    x = noisy(t, np.full(len(t), 5.0), rng, amp=0.01, corr=0.95)
    ok = [steady.is_steady(t, {"x": (x, None)}, tn, 200, 0.01) for tn in range(600, 6001, 600)]
    assert np.mean(ok) >= 0.9


def _slow_flow(seed, drift=0.0, amp=0.08):
    """3000 t0 of a flow with 50 t0 correlated fluctuations (200 t0 means scatter ~6 %, as
    the Dr = 4, Sr = 3/4 layer), optionally drifting by ``drift`` over its last 1200 t0."""
    rng = np.random.default_rng(seed)
    t = np.arange(0, 3000, 0.5)
    mean = 1.7 * (1 + drift * np.clip((t - 1800) / 1200, 0, None))
    return t, {"vx": (noisy(t, mean, rng, amp=amp, corr=np.exp(-0.5 / 50)), None)}


def test_a_fluctuating_steady_flow_keeps_its_averaging_window():
    checks = np.arange(1440, 3000, 60)
    revoked_by_last_span = 0
    for seed in range(10):
        t, s = _slow_flow(seed)
        assert all(steady.still_steady(t, s, 240, t_now, 0.01) for t_now in checks)
        revoked_by_last_span += not all(steady.is_steady(t, s, t_now, 200, 0.01, slack=2.0)
                                        for t_now in checks)
    assert revoked_by_last_span >= 1          # what the former re-test (last 600 t0) did


def test_a_flow_that_starts_to_drift_is_revoked():
    t, s = _slow_flow(3, drift=0.15, amp=0.01)
    assert steady.still_steady(t, s, 240, 1800, 0.01)
    assert not steady.still_steady(t, s, 240, 3000, 0.01)
