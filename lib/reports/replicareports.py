"""The replica tables of docs/benchmark.md as data (lib.reports.datatable): the seed-to-seed
scatter of the committed replicas against their stated errors (lib.study.replicas), per
replica its window, widening and bed, the error model (lib.physics.errors) fitted to them and
tested out of sample. Each function takes the chute runs' entries of the study's catalogue
(lib.study.catalogue); analysis/replica_tables.py renders them.

A scene is a mixture at a slope (lib.study.replicas.scene_key); its replicas are its runs of
other seeds. Times in t0, velocities in sqrt(g d_s), the bed's dip in d_s; the quantities are
those of lib.study.replicas.QUANTITIES.
"""
from __future__ import annotations

import math

import numpy as np

from lib.physics import errors, params, stats
from lib.physics import scene as scene_lib
from lib.run import summary
from lib.study import replicas
from lib.reports.datatable import Column as C, Measured, Table

__all__ = ["CROSSVAL_QUANTITIES", "scenes", "replica_scenes", "scatter", "error_model",
           "crossval", "blocking_growth", "diagnostics"]

#: the quantities the error model is tested out of sample on
CROSSVAL_QUANTITIES = ("I_D", "vx_mean", "y_large")


def scenes(runs, ordered=True):
    """[(scene label, [Run, ...])] of every scene with two replicas or more among the
    catalogue entries ``runs``, sorted by scene (or, ``ordered`` False, in the order of
    lib.study.replicas.group); a label is 'Dr 4 Sr 0.75 17°'."""
    out = []
    groups = replicas.group((e.attrs, e.run) for e in runs).items()
    for key, members in sorted(groups, key=lambda kv: str(kv[0])) if ordered else groups:
        if len(members) >= 2:
            a = members[0].attrs
            out.append((params.mixture_name(a["Dr"], a["Sr"]) + f" {a['theta']:g}°", members))
    return out


def _raw(members):
    """Each replica's flow summary with its stated errors before the error model."""
    return [summary.flow_summary(r, honest=False) for r in members]


def replica_scenes(runs):
    """{quantity: [(values, stated errors before the error model), ...]}, one pair of arrays
    per scene with at least two replicas: what lib.study.replicas.calibrate takes."""
    out = {q: [] for q in replicas.QUANTITIES}
    for _, members in scenes(runs, ordered=False):
        raw = _raw(members)
        for q in replicas.QUANTITIES:
            out[q].append((np.array([x[q] for x in raw]), np.array([x[q + "_err"] for x in raw])))
    return out


def scatter(runs):
    """Per scene and quantity (lib.study.replicas.scatter): replicas R, mean, scatter, mean
    stated error, their ratio with its 95 % range and chi^2/dof with the range expected of
    honest errors, before the error model (the correlation-widened block errors); the mean
    stated error and the ratio after it (lib.physics.errors). Returns (per scene, pooled):
    pooled per quantity over the scenes, before the error model, the factor
    k = sqrt(sum chi^2 / sum dof) by which the stated errors fall short, with its 95 % range
    (lib.study.replicas.pooled_factor)."""
    rows, pooled = [], {q: [] for q in replicas.QUANTITIES}
    for name, members in scenes(runs):
        raw = _raw(members)
        hon = [summary.flow_summary(r) for r in members]
        for q in replicas.QUANTITIES:
            before = replicas.scatter([s[q] for s in raw], [s[q + "_err"] for s in raw])
            after = replicas.scatter([s[q] for s in hon], [s[q + "_err"] for s in hon])
            if before.n < 2:
                continue
            pooled[q].append(before)
            rows.append((name, q, before.n, before.mean, before.scatter, before.err_mean,
                         before.ratio, before.ratio_lo, before.ratio_hi, before.chi2 / before.dof,
                         before.chi2_lo, before.chi2_hi, after.err_mean, after.ratio))
    per_scene = Table((C("scene"), C("quantity"), C("R"), C("mean", ".4g"), C("scatter", ".2g"),
                       C("err_before", ".2g"), C("ratio_before", ".2f"), C("ratio_lo", ".2f"),
                       C("ratio_hi", ".2f"), C("chi2_dof", ".2f"), C("chi2_lo", ".2f"),
                       C("chi2_hi", ".2f"), C("err_after", ".2g"), C("ratio_after", ".2f")), rows)
    return per_scene, Table(
        (C("quantity"), C("scenes"), C("k", ".2f"), C("k_lo", ".2f"), C("k_hi", ".2f")),
        [(q, len(sc)) + tuple(replicas.pooled_factor(sc)) for q, sc in pooled.items() if sc])


def error_model(runs):
    """Per quantity: the scenes, the pooled chi^2/dof of the replicas against their stated
    errors and its 95 % upper bound, the relative floor the replicas call for
    (lib.study.replicas.calibrate) and the one in force (lib.physics.errors.FLOOR)."""
    by_q = replica_scenes(runs)
    wanted = replicas.calibrate(by_q)
    rows = []
    for q, sc in by_q.items():
        st = [replicas.scatter(x, e) for x, e in sc]
        st = [x for x in st if x.dof > 0 and math.isfinite(x.chi2)]
        if not st:
            continue
        chi2, dof = sum(x.chi2 for x in st), sum(x.dof for x in st)
        rows.append((q, len(st), chi2 / dof, float(replicas.sps.chi2.ppf(0.975, dof) / dof),
                     float(wanted.get(q, 0)), float(errors.FLOOR.get(q, 0))))
    return Table((C("quantity"), C("scenes"), C("chi2_dof", ".2f"), C("bound_95", ".2f"),
                  C("floor_wanted", ".2g"), C("floor_in_force", ".2g")), rows)


def crossval(runs):
    """The error model tested out of sample: for each scene with replicas and each quantity of
    :data:`CROSSVAL_QUANTITIES` it has, the ratio of its replica scatter to the mean stated
    error before any floor, with the floor in force (calibrated on every scene, in sample),
    and with the floor calibrated on the other scenes only (lib.study.replicas.calibrate).
    None with fewer than two scenes."""
    own = {}
    for name, members in scenes(runs):
        raw = _raw(members)
        own[name] = {q: (np.array([x[q] for x in raw]), np.array([x[q + "_err"] for x in raw]))
                     for q in replicas.QUANTITIES}
    if len(own) < 2:
        return None
    rows = []
    for name, mine in own.items():
        left_out = replicas.calibrate({q: [sc[q] for n, sc in own.items() if n != name]
                                       for q in replicas.QUANTITIES})
        for q in CROSSVAL_QUANTITIES:
            x, e = mine[q]
            if np.isfinite(x).sum() < 2:           # no large grains in the mono layer
                continue
            ratio = lambda f: replicas.scatter(x, np.hypot(e, f * np.abs(x))).ratio  # noqa: E731
            f_in, f_out = errors.FLOOR.get(q, 0.0), left_out.get(q, 0.0)
            rows.append((name, q, ratio(0.0), f_in, ratio(f_in), f_out, ratio(f_out)))
    return Table((C("scene"), C("quantity"), C("ratio_no_floor", ".2f"), C("floor_in_force", ".2g"),
                  C("ratio", ".2f"), C("floor_left_out", ".2g"), C("ratio_out_of_sample", ".2f")),
                 rows)


def blocking_growth(run, s, counts=(20, 4)):
    """Plain block error (lib.physics.stats) of <v_x> over the run's window (flow summary
    ``s``: t_from, t_to in t0) with counts[1] blocks over that with counts[0]: about 1 when
    the flow forgets faster than the longer blocks, larger when slow drifts outlast the
    blocks (then no error from this window can see them); NaN for a window too short."""
    t = np.asarray(run.timeseries["t"])
    w = np.asarray(run.timeseries["vx_mean"])[(t >= s["t_from"] - 1e-9) & (t <= s["t_to"] + 1e-9)]
    if len(w) < 2 * counts[0]:
        return math.nan
    err = [stats.block_error(stats.block_means(w, n)) for n in counts]
    return float(err[1] / err[0])


def diagnostics(runs):
    """Per replica of each scene (by seed): its averaging window (t0), the correlation time of
    v_x (t0) and the widening it gives the errors, the blocking growth of <v_x>'s error
    (:func:`blocking_growth`), <I_D>, <v_x> and the basal slip with their stated errors, and
    its bed's roughness (mean height, d_s, of a unit disk resting in the bed's gaps,
    lib.physics.scene.bed_dips; NaN without a final state). Returns (per replica,
    correlations): across each scene's replicas, the Pearson r of <v_x> with the bed's dip and
    with the slip, and of <I_D> with the slip and with the dip (NaN with two replicas)."""
    rows, corr = [], []
    for name, members in scenes(runs):
        vals = []
        for r in sorted(members, key=lambda r: r.attrs["seed"]):
            s = summary.flow_summary(r, honest=False)
            dip = float(np.mean(scene_lib.bed_dips(r.final.bed))) if r.final is not None else math.nan
            vals.append((s["vx_mean"], s["I_D"], s["vx_slip"], dip))
            rows.append((name, int(r.attrs["seed"]), float(s["t_from"]), float(s["t_to"]),
                         float(s["tau_vx"]), float(s["err_factor"]), blocking_growth(r, s),
                         Measured(s["I_D"], s["I_D_err"]), Measured(s["vx_mean"], s["vx_mean_err"]),
                         Measured(s["vx_slip"], s["vx_slip_err"]), dip))
        v = np.array(vals)
        r_of = lambda i, j: float(np.corrcoef(v[:, i], v[:, j])[0, 1]) if len(v) > 2 else math.nan  # noqa: E731
        corr.append((name, len(v), r_of(0, 3), r_of(0, 2), r_of(1, 2), r_of(1, 3)))
    per_replica = Table((C("scene"), C("seed"), C("t_from", ".0f"), C("t_to", ".0f"),
                         C("tau_vx", ".0f"), C("widening", ".2f"), C("blocking_growth", ".2f"),
                         C("I_D"), C("vx_mean"), C("vx_slip"), C("bed_dip", ".4f")), rows)
    return per_replica, Table((C("scene"), C("R"), C("r_vx_dip", "+.2f"), C("r_vx_slip", "+.2f"),
                               C("r_I_D_slip", "+.2f"), C("r_I_D_dip", "+.2f")), corr)
