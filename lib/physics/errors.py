"""The error model: how a single run's stated errors are made to cover run-to-run scatter.

A chute run's errors start as block errors of its averaging window (lib.physics.stats), widened for
the flow's correlation time by :func:`widen`, the one rule every reader of a run applies (the
reader lib.run.h5schema.read_run, the flow summary lib.run.summary, the precision test during
a run lib.run.runfiles.i_d_from and the sub-windows of lib.study.benchmark). Whether the
widened errors hold from one window of a flow to the next is measured by the extensions of
law points (docs/study.md, "extensions"); whether they cover the scatter
between independent runs of one scene is measured with replicas (docs/benchmark.md,
"Seed-to-seed scatter"; lib.study.replicas). :func:`honest` applies the correction that measurement
chose, in one place, to every error of a flow summary (lib.run.summary) and to the precision
stop (lib.run.summary.precision_error):

    err_honest = sqrt(err_widened^2 + (FLOOR[q] * |value|)^2)

a relative floor per quantity q: the spread of the means of independent scenes (each seed
draws its own bed, sizes and deposit), which no averaging time inside one run removes
(lib.study.replicas.relative_floor, pooled over the replica scenes).
"""
from __future__ import annotations

import math

from lib.physics import stats
from lib.physics.profiles import widen_errors

__all__ = ["MODEL", "FLOOR", "widen", "honest", "honest_error", "honest_ratio_error", "precision_reached"]

#: relative floor per flow-summary quantity (names of lib.run.h5schema.SUMMARY); quantities not
#: listed keep their widened block errors. Calibrated on the committed replicas
#: (campaigns/replicas.table in campaigns/results/paper: the quasi-monodisperse layer, Dr 3 Sr 1/2
#: and Dr 4 Sr 3/4 at 17 deg, four seeds each) by lib.study.replicas.calibrate;
#: docs/benchmark.md shows the numbers (and each scene left out of the calibration),
#: tests/test_study_docs.py fails when these differ from what the committed replicas give.
#: <I_D>, <I>, <mu*> need none: their replicas scatter as their errors say.
FLOOR: dict[str, float] = {
    "nu_bulk": 0.00095,
    "vx_mean": 0.032,
    "D_central": 0.0051,
    "y_large": 0.019,
    "vx_surface": 0.029,
    "vx_slip": 0.058,
}

#: name of the model in force, stored with every summary (``/summary`` attribute error_model);
#: a stored summary made under another model is recomputed by lib.run.summary.of
MODEL = (f"correlation-widened blocks (tau resolved to T/{1 / stats.RESOLVED:g})"
         + "".join(f"; {q} floor {f:g}" for q, f in FLOOR.items()))


def widen(profiles, timeseries):
    """``profiles`` (lib.physics.profiles.Profiles, or None) with errors widened for the
    correlation of the flow over their window: the factor of the mean-velocity record
    ``timeseries['vx_mean']`` (sampled at ``timeseries['t']``, t0) by
    lib.physics.stats.error_factor (the blocking curve of Flyvbjerg & Petersen, J. Chem. Phys.
    91, 461, 1989, fitted with exponential correlation; tau resolved up to a sixth of the
    window), applied by lib.physics.profiles.widen_errors (idempotent: widening twice does not
    compound). The mean velocity is the one densely sampled record of a result that moves with
    the central <I_D> (its blocks and those of I_D correlate at 0.6-0.9 in slow flows); the
    results keep I_D itself only per averaging block (10), too few for a correlation time."""
    if profiles is None:
        return None
    return widen_errors(profiles, timeseries["t"], timeseries["vx_mean"])


def honest_error(quantity: str, value: float, err: float) -> float:
    """The honest standard error of one ``quantity`` from its widened block error ``err``."""
    f = FLOOR.get(quantity, 0.0)
    if not f or not math.isfinite(value):
        return err
    return math.hypot(err, f * abs(value))


def honest(summary: dict) -> dict:
    """``summary`` with every ``<q>_err`` of a quantity with a floor through :func:`honest_error`."""
    out = dict(summary)
    for q in FLOOR:
        if q in out and f"{q}_err" in out:
            out[f"{q}_err"] = honest_error(q, out[q], out[f"{q}_err"])
    return out


def precision_reached(quantity: str, value: float, err: float, precision: float):
    """(done, relative honest error, why) for a run that averages until ``quantity`` is known
    to ``precision`` (relative): done when the honest error is within it ('precision'), or when
    the block part ``err`` has fallen to half the floor ('floor': averaging longer could lower
    the honest error by at most 12 %, one run cannot do better; replicas can, as 1/sqrt(R))."""
    if not math.isfinite(value) or value == 0 or not math.isfinite(err):
        return False, math.inf, ""
    rel = honest_error(quantity, value, err) / abs(value)
    if rel <= precision:
        return True, rel, "precision"
    if FLOOR.get(quantity, 0.0) and err <= 0.5 * FLOOR[quantity] * abs(value):
        return True, rel, "floor"
    return False, rel, ""


def honest_ratio_error(ratio: float, err: float, numerator: str, denominator: str) -> float:
    """Honest error of a ratio of two runs' quantities (e.g. I_D of a mixture over the
    quasi-monodisperse I): the floors of both add in quadrature, relative to the ratio."""
    f = math.hypot(FLOOR.get(numerator, 0.0), FLOOR.get(denominator, 0.0))
    if not f or not math.isfinite(ratio):
        return err
    return math.hypot(err, f * abs(ratio))
