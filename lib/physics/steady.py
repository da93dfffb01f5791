"""Steady-state detection from a run's time series.

A flow is declared steady at time t_now when, over the span [t_now - 3 window, t_now], no watched
series shows a significant linear trend: the span is cut into 12 contiguous blocks (each longer
than the correlation time of the series, for windows of tens of t0), a straight line is fitted
to the block means, and the change it predicts over the span must satisfy

    |slope| * 3 window <= max(rel_tol * scale, n_sigma * err(slope) * 3 window),

with err(slope) from the noise of the block means, estimated from their successive differences
(the mean square successive difference, von Neumann et al. 1941, Ann. Math. Stat. 12, 367):
s^2 = sum (x_{i+1} - x_i)^2 / (2 (n - 1)). Unlike the scatter about the fitted line, it is not
inflated by curvature, so a decay-then-plateau inside the span (a transient that ends, or a pile
that arrests) shows as a significant trend instead of widening its own allowance. ``scale`` is the series'
typical size (|mean| for v_x and the kinetic energy; the flow height for heights, such as the
large grains' mass centre, a segregation measure). The steady state then began at
t_now - 3 window. A layer that keeps accelerating (or segregating) changes by more than the
tolerance over the span and is never declared steady; a flow whose drift over the span is
within the tolerance is steady by definition (choose rel_tol accordingly).

Watched series are given as ``{name: (values, scale or None)}`` sampled at times ``t``.
"""
from __future__ import annotations

import numpy as np

from lib.physics import stats

__all__ = ["span_trend", "is_steady", "still_steady", "first_steady", "steadiness", "STOPPED_VX",
           "is_stopped"]

#: mean v_x (sqrt(g d_s)) below which a stationary layer is a static pile ('stopped'), not a flow
STOPPED_VX = 0.01


def is_stopped(vx_mean):
    """True if a window's mean velocity samples (sqrt(g d_s)) average below STOPPED_VX."""
    return abs(float(np.mean(vx_mean))) < STOPPED_VX

N_BLOCKS = 12


def span_trend(t, x, t0, t1):
    """Linear trend of x over [t0, t1] from block means: (mean, change over the span, its
    standard error); NaNs if fewer than 2 samples per block."""
    t = np.asarray(t, float)
    sel = (t >= t0 - 1e-9) & (t <= t1 + 1e-9) & np.isfinite(x)
    tt, xx = t[sel], np.asarray(x, float)[sel]
    if len(xx) < 2 * N_BLOCKS:
        return np.nan, np.nan, np.nan
    tb, xb = stats.block_means(tt, N_BLOCKS), stats.block_means(xx, N_BLOCKS)
    a = np.vstack([tb - tb.mean(), np.ones_like(tb)]).T
    (slope, mean), res, *_ = np.linalg.lstsq(a, xb, rcond=None)
    s2 = np.sum(np.diff(xb) ** 2) / (2 * (N_BLOCKS - 1))      # noise, blind to smooth trends
    slope_err = np.sqrt(s2 / np.sum((tb - tb.mean()) ** 2))
    span = t1 - t0
    return float(mean), float(slope * span), float(slope_err * span)


def is_steady(t, series, t_now, window, rel_tol, n_sigma=3.0, slack=1.0):
    """True if no watched series has a significant trend over [t_now - 3 window, t_now].

    ``slack`` > 1 widens both thresholds: a run already declared steady is re-tested with
    slack 2, so that noise does not revoke it but a flow that starts to stop or accelerate
    does (hysteresis)."""
    t = np.asarray(t, float)
    if len(t) == 0 or t_now - 3 * window < t[0] - 1e-9:
        return False
    for name, (x, scale) in series.items():
        x = np.asarray(x, float)
        if not np.any(np.isfinite(x)):
            continue                      # e.g. no large grains: nothing to watch
        mean, change, err = span_trend(t, x, t_now - 3 * window, t_now)
        if not np.isfinite(mean):
            return False
        s = abs(mean) if scale is None else float(scale)
        if abs(change) > slack * max(rel_tol * s, n_sigma * err):
            return False
    return True


def still_steady(t, series, t_steady, t_now, rel_tol, n_sigma=3.0, slack=2.0):
    """Re-test of a flow declared steady at ``t_steady``: no significant trend over its whole
    averaging window [t_steady, t_now] (12 blocks of that window), thresholds widened by
    ``slack``. The window as a whole is what the average is made of, so this revokes a flow
    that drifts (starts to accelerate or keeps segregating) but not one that only fluctuates:
    testing just the last 3 windows of 200 t0 revoked a Dr = 4, Sr = 3/4 flow at t = 2340 for
    a 200 t0 excursion of its velocity (its 200 t0 means scatter by 6 %) and threw away 2100 t0
    of averaging, although its large grains' height and D(y) had not moved since t = 600."""
    return is_steady(t, series, t_now, (t_now - t_steady) / 3.0, rel_tol, n_sigma, slack)


def first_steady(t, series, window, rel_tol, n_sigma=3.0, step=None):
    """Offline detection: the earliest start t_now - 3 window of a steady triple of windows,
    scanning t_now over the record every ``step`` (default window / 4); None if never."""
    t = np.asarray(t, float)
    if len(t) == 0:
        return None
    step = window / 4 if step is None else step
    for t_now in np.arange(t[0] + 3 * window, t[-1] + 1e-9, step):
        if is_steady(t, series, t_now, window, rel_tol, n_sigma):
            return float(t_now - 3 * window)
    return None


def steadiness(t, x, t_from, n_blocks, rel_tol=0.02):
    """Verdict on whether series ``x`` is stationary over t >= t_from.

    Compares the means of the two halves of the window: steady when their difference is within
    3 standard errors (block averaging over n_blocks // 2 blocks per half) or within
    ``rel_tol`` of the mean. Returns ('steady' | 'not steady' | 'unknown', relative drift).
    """
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    w = x[t >= t_from]
    nb = max(n_blocks // 2, 2)
    if len(w) < 2 * nb:
        return "unknown", float("nan")
    a, b = np.array_split(w, 2)
    diff = b.mean() - a.mean()
    err = np.hypot(*[stats.block_error(stats.block_means(h, nb)) for h in (a, b)])
    scale = abs(w.mean())
    rel = abs(diff) / scale if scale > 0 else float("inf")
    ok = abs(diff) <= 3 * err or rel <= rel_tol
    return ("steady" if ok else "not steady"), float(rel)
