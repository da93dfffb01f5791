"""Replicas: independent runs of one scene (same parameters, other seeds) and whether the
errors each run states cover the scatter between them.

For R replicas with values x_i and stated standard errors s_i of one quantity:

    scatter   = std(x_i, ddof=1)                      the run-to-run standard deviation
    ratio     = scatter / mean(s_i)                   1 if the stated errors are honest
    chi2      = sum ((x_i - xbar) / s_i)^2, dof = R - 1

If the errors are honest, chi2 follows a chi-square law with R - 1 degrees of freedom, so
chi2/dof lies in [chi2.ppf(0.025, dof), chi2.ppf(0.975, dof)] / dof with 95 % probability, and
the ratio's 95 % range is ratio * sqrt(dof / chi2.ppf([0.975, 0.025], dof)) (the sample
standard deviation of R normal values). With R = 4 that range spans a factor 6.6: one scene's
replicas say little alone, so :func:`pooled_factor` pools several scenes.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy import stats as sps

from lib.physics import params

__all__ = ["Scatter", "scatter", "scene_key", "group", "pooled_factor", "relative_floor",
           "combine", "calibrate", "QUANTITIES"]

#: flow-summary quantities compared between replicas (names of lib.run.h5schema.SUMMARY)
QUANTITIES = ("I_D", "I", "mu_star", "nu_bulk", "vx_mean", "D_central", "y_large",
              "vx_surface", "vx_slip")


@dataclasses.dataclass(frozen=True)
class Scatter:
    """One quantity over R replicas (see the module docstring); ``*_lo``/``*_hi`` are 95 %
    ranges: of chi2/dof expected for honest errors, and of the measured ratio."""

    n: int
    mean: float
    scatter: float
    err_mean: float
    ratio: float
    ratio_lo: float
    ratio_hi: float
    chi2: float
    dof: int
    chi2_lo: float
    chi2_hi: float


def scatter(values, errors) -> Scatter:
    """:class:`Scatter` of ``values`` (R,) with stated standard errors ``errors`` (R,); NaN
    entries are dropped; fewer than two left gives NaN statistics."""
    x, s = np.asarray(values, float), np.asarray(errors, float)
    ok = np.isfinite(x) & np.isfinite(s) & (s > 0)
    x, s = x[ok], s[ok]
    n, dof = len(x), len(x) - 1
    if n < 2:
        nan = math.nan
        return Scatter(n, float(np.mean(x)) if n else nan, nan, float(np.mean(s)) if n else nan,
                       nan, nan, nan, nan, max(dof, 0), nan, nan)
    sd = float(np.std(x, ddof=1))
    ratio = sd / float(np.mean(s))
    q_lo, q_hi = sps.chi2.ppf([0.025, 0.975], dof)
    return Scatter(n=n, mean=float(np.mean(x)), scatter=sd, err_mean=float(np.mean(s)),
                   ratio=ratio, ratio_lo=ratio * math.sqrt(dof / q_hi),
                   ratio_hi=ratio * math.sqrt(dof / q_lo),
                   chi2=float(np.sum(((x - x.mean()) / s) ** 2)), dof=dof,
                   chi2_lo=float(q_lo / dof), chi2_hi=float(q_hi / dof))


def scene_key(attrs) -> tuple:
    """What makes two results replicas of one scene: every result-changing parameter but the
    seed (lib.physics.params.SPEC without the bookkeeping ones), as a sorted tuple of (name, value)."""
    skip = set(params.BOOKKEEPING) | {"seed"}
    return tuple(sorted((s.name, attrs.get(s.name, s.default)) for s in params.SPEC
                        if s.name not in skip))


def group(items):
    """{scene_key: [item, ...]} of (attrs, anything) pairs, items in the order given."""
    out = {}
    for attrs, item in items:
        out.setdefault(scene_key(attrs), []).append(item)
    return out


def pooled_factor(scatters) -> tuple[float, float, float]:
    """(k, k_lo, k_hi): the factor by which stated errors must grow to cover the scatter of
    several scenes at once, k = sqrt(sum chi2 / sum dof), with its 95 % range."""
    chi2 = sum(s.chi2 for s in scatters if s.dof > 0 and math.isfinite(s.chi2))
    dof = sum(s.dof for s in scatters if s.dof > 0 and math.isfinite(s.chi2))
    if dof == 0:
        return math.nan, math.nan, math.nan
    q_lo, q_hi = sps.chi2.ppf([0.025, 0.975], dof)
    k = math.sqrt(chi2 / dof)
    return k, k * math.sqrt(dof / q_hi), k * math.sqrt(dof / q_lo)


def relative_floor(scenes) -> float:
    """The relative error floor f that makes the replicas' chi2 equal their degrees of
    freedom when every stated error s_i is replaced by sqrt(s_i^2 + (f xbar)^2), pooled over
    ``scenes`` [(values (R,), errors (R,)), ...]; 0 if the stated errors already cover the
    scatter. The model of quenched disorder: each seed's scene (bed, sizes, deposit) has a
    mean of its own, which no averaging time removes and which a single run cannot see."""
    from scipy.optimize import brentq
    data = []
    for x, s in scenes:
        x, s = np.asarray(x, float), np.asarray(s, float)
        ok = np.isfinite(x) & np.isfinite(s) & (s > 0)
        if ok.sum() >= 2:
            data.append((x[ok], s[ok]))
    if not data:
        return math.nan
    dof = sum(len(x) - 1 for x, _ in data)

    def excess(f):
        return sum(np.sum((x - x.mean()) ** 2 / (s ** 2 + (f * x.mean()) ** 2))
                   for x, s in data) - dof

    if excess(0.0) <= 0:
        return 0.0
    return float(brentq(excess, 0.0, 1.0))


def combine(values, errors) -> tuple[float, float]:
    """(mean, standard error) of one quantity over R replicas: the plain mean, with the larger
    of the error its members state (sqrt(sum s_i^2) / R) and their scatter's (std / sqrt(R)),
    so that a combined point is honest even when its members' errors are not."""
    x, s = np.asarray(values, float), np.asarray(errors, float)
    ok = np.isfinite(x)
    x, s = x[ok], s[ok]
    if not len(x):
        return math.nan, math.nan
    stated = float(np.sqrt(np.nansum(s ** 2)) / len(x))
    spread = float(np.std(x, ddof=1) / math.sqrt(len(x))) if len(x) > 1 else math.nan
    return float(np.mean(x)), float(np.nanmax([stated, spread]))


def calibrate(scenes_by_quantity, digits=2):
    """{quantity: relative floor} for lib.physics.errors.FLOOR from replicas: for each quantity,
    ``scenes_by_quantity[q]`` = [(values (R,), stated errors (R,)), ...] one pair per scene.
    A floor is set only where the pooled chi2/dof of the stated errors lies above its 95 %
    range (an excess the replicas show beyond chance); it is :func:`relative_floor`, rounded
    to ``digits`` significant figures (up, so that it covers)."""
    out = {}
    for q, scenes in scenes_by_quantity.items():
        sc = [scatter(x, s) for x, s in scenes]
        sc = [s for s in sc if s.dof > 0 and math.isfinite(s.chi2)]
        if not sc:
            continue
        chi2, dof = sum(s.chi2 for s in sc), sum(s.dof for s in sc)
        if chi2 / dof <= sps.chi2.ppf(0.975, dof) / dof:
            continue
        f = relative_floor(scenes)
        if f > 0:
            scale = 10 ** (math.floor(math.log10(f)) - digits + 1)
            out[q] = float(f"{math.ceil(f / scale) * scale:.{digits}g}")
    return out
