"""Standard errors of time averages from block averaging.

Successive samples of a flow are correlated, so the naive sigma / sqrt(n_samples) underestimates
the error. The n samples are cut into n_blocks contiguous blocks; if each block is longer than
the correlation time, block values are independent and the error of the mean is
std(block values, ddof=1) / sqrt(n_blocks) (Flyvbjerg & Petersen, J. Chem. Phys. 91, 461, 1989).

Chute flows drift on ~100 t0 (segregation, layering), comparable with the blocks of a few-hundred-t0
average, so block errors alone come out ~2x too small (docs/benchmark.md). ``correlation_time``
measures the correlation time of a densely sampled series (the mean velocity), and
``block_error_factor`` is the factor by which block errors underestimate the true error for an
exponentially correlated series with that time.
"""
from __future__ import annotations

import numpy as np

__all__ = ["block_slices", "block_means", "block_error", "correlation_time", "block_error_factor", "error_factor",
           "serial_factor", "RESOLVED"]


def block_slices(n_samples, n_blocks):
    """``n_blocks`` contiguous slices covering range(n_samples) as evenly as possible."""
    if n_blocks < 2 or n_samples < n_blocks:
        raise ValueError(f"need n_samples={n_samples} >= n_blocks={n_blocks} >= 2")
    bounds = np.linspace(0, n_samples, n_blocks + 1).round().astype(int)
    return [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:])]


def block_means(x, n_blocks):
    """Means of ``x`` (n,) over the :func:`block_slices` of its n samples: (n_blocks,), in one
    pass (np.add.reduceat; the blocking curve takes thousands of blocks per record)."""
    x = np.asarray(x, float)
    starts = np.array([s.start for s in block_slices(len(x), n_blocks)])
    return np.add.reduceat(x, starts) / np.diff(np.append(starts, len(x)))


def block_error(block_values):
    """Standard error of the mean from per-block values along axis 0, ignoring NaN blocks.

    (n_blocks, ...) -> (...); NaN where fewer than two blocks are finite.
    """
    v = np.asarray(block_values, float)
    n = np.sum(np.isfinite(v), axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.nansum(v, axis=0) / n
        var = np.nansum((v - mean) ** 2, axis=0) / (n - 1)
        err = np.sqrt(var / n)
    return np.where(n >= 2, err, np.nan)


def correlation_time(x, dt):
    """Correlation time (units of ``dt``) of a series sampled every ``dt``, from its blocking curve.

    The sample variance of block means is computed for 4 ... n/4 blocks (Flyvbjerg & Petersen's
    blocking curve, 24 levels spaced geometrically) and fitted, in log, with what exponential
    correlation rho(s) = exp(-s / tau) predicts for it: E[var(block means)] = sigma^2 n / (n - 1) (V(b) - V(T)), V the variance of a
    mean (:func:`_var_of_mean`), T the record, b = T / n. Unlike the integrated autocorrelation
    with a self-consistent window, this stays usable when tau is a tenth of the record (the
    chute's regime), because the model includes the subtraction of the record's own mean; the
    log-variances are corrected for their chi^2 bias (fewer than 4 blocks is too noisy). A record
    cannot bound tau far beyond a quarter of its length: estimates above T / 4 mean "not
    resolved" (the search stops at 10 T). NaN if fewer than 16 finite samples or x is constant.
    """
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    n = len(x)
    if n < 16 or np.ptp(x) == 0:
        return float("nan")
    big_t = n * dt
    counts = np.unique(np.geomspace(4, n // 4, 24).astype(int))
    s2 = np.array([np.var(block_means(x, k), ddof=1) for k in counts])
    keep = s2 > 0
    counts, s2 = counts[keep], s2[keep]

    def predicted(tau):                      # blocking curve for unit variance
        return counts / (counts - 1) * (_var_of_mean(big_t / counts, tau) - _var_of_mean(big_t, tau))

    from scipy.optimize import minimize_scalar   # lazy: scipy is only needed here
    from scipy.special import digamma

    k = counts - 1                               # degrees of freedom of each level
    # log of a chi^2_k / k variable is biased by digamma(k/2) - log(k/2) (-1.27 for k = 1) and
    # has variance ~ 2 / k: remove the bias, weight by k
    log_s2 = np.log(s2) - (digamma(k / 2) - np.log(k / 2))

    def misfit(log_tau):
        r = log_s2 - np.log(predicted(np.exp(log_tau)))
        log_sigma2 = np.sum(k * r) / np.sum(k)       # the best sigma^2 for this tau
        return float(np.sum(k * (r - log_sigma2) ** 2))

    best = minimize_scalar(misfit, bounds=(np.log(dt / 10), np.log(10 * big_t)), method="bounded")
    return float(np.exp(best.x))


def _var_of_mean(length, tau):
    """Variance of the mean over ``length`` of unit-variance noise with rho(s) = exp(-|s|/tau)."""
    r = tau / length
    return 2 * r * (1 - r * (1 - np.exp(-1 / r)))


def block_error_factor(tau, block_len, n_blocks):
    """True error / expected block error for the mean of n_blocks blocks of length block_len,
    for a series with exponential correlation of time tau (same units): >= 1, -> 1 when
    block_len >> tau, sqrt(n_blocks) when tau >> the whole span. 1 if tau is unknown (NaN).

    E[std(blocks, ddof=1)^2 / n] = (V(b) - V(n b)) / (n - 1) with V(L) the variance of a mean
    over L (the expectation of a sample variance of correlated means); the true variance is V(n b).
    """
    if not np.isfinite(tau) or tau <= 0:
        return 1.0
    n = int(n_blocks)
    v_all, v_block = _var_of_mean(n * block_len, tau), _var_of_mean(block_len, tau)
    return float(np.sqrt((n - 1) * v_all / (v_block - v_all)))


#: the longest correlation time of a record of length T that :func:`error_factor` takes from
#: :func:`correlation_time`, as a fraction of T: longer estimates count as T * RESOLVED
RESOLVED = 1 / 6


def error_factor(x, dt, n_blocks):
    """(tau, factor) for the block errors of a record ``x`` sampled every ``dt`` and averaged in
    ``n_blocks`` blocks: tau from :func:`correlation_time`, factor from
    :func:`block_error_factor` with tau capped at :data:`RESOLVED` of the record T: estimates
    beyond scatter by factors of several (a record of 6 tau gives anything from 0.7 tau to
    10 T), so a longer correlation counts as T / 6 and the factor is then a lower bound (2.1
    for 10 blocks). Multiply block errors of quantities that share the record's drifts by
    ``factor``.

    The cap is the one whose errors are right for the slowest law points (T / tau = 4-10).
    Measured on exponentially correlated records (T = 600, dt = 0.5, 10 blocks, 400 records
    per case), the rms widened error over the true scatter of the mean at T / tau = 40, 20,
    10, 6, 4 is 1.10, 1.26, 1.18, 0.95, 0.83 with the cap at T / 6, and 1.09, 1.18, 0.99,
    0.78, 0.68 with it at T / 10; at T / 4 it is 1.31 and 1.34 at
    T / tau = 20 and 10, too wide for flows whose tau is resolved. For successive windows of
    one record (the extensions of law points), the mean z^2 of their difference is 1.09,
    1.24, 1.79 at T / tau = 10, 6, 4 with the cap at T / 6 against 1.35, 1.67, 2.50 at
    T / 10; tests/test_rheology_stats.py repeats a small version of both."""
    x = np.asarray(x, float)
    tau = correlation_time(x, dt)
    record = np.sum(np.isfinite(x)) * dt
    return tau, block_error_factor(min(tau, RESOLVED * record), record / n_blocks, n_blocks)


def serial_factor(resid):
    """Error factor sqrt((1 + r1) / (1 - r1)) for a mean or fit over successive points whose
    residuals ``resid`` (in order) have lag-1 autocorrelation r1, taken in [0, 0.95]: the
    variance of a mean of an AR(1) series over the white-noise one. For records sampled once
    per window (ramp windows), where :func:`error_factor`'s continuous-time model, made for
    series sampled much faster than their correlation time, reads about 1.4 into white noise.
    1 for fewer than four points."""
    z = np.asarray(resid, float)
    z = z[np.isfinite(z)]
    if len(z) < 4 or np.ptp(z) == 0:
        return 1.0
    r1 = min(max(float(np.corrcoef(z[:-1], z[1:])[0, 1]), 0.0), 0.95)
    return float(np.sqrt((1 + r1) / (1 - r1)))
