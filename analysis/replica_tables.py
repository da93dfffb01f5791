"""The replica blocks of docs/benchmark.md: seed-to-seed scatter of the committed replicas
against their stated errors, per replica its window and widening, the error model
(lib.physics.errors) fitted to them and tested out of sample. Each function takes the chute
runs' entries of the study's catalogue (lib.study.catalogue, analysis/study_docs.load) and
returns markdown."""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

from analysis.markdown import pm  # noqa: E402
from lib.physics import errors, params, stats  # noqa: E402
from lib.study import replicas  # noqa: E402
from lib.run import summary  # noqa: E402
from lib.physics import scene as scene_lib  # noqa: E402

__all__ = ["replica_table", "replica_scenes", "error_model_table", "crossval_table",
           "replica_diagnostics"]


def replica_table(runs):
    """Markdown: scene x quantity -> replicas, mean, scatter, mean stated error, their ratio with
    its 95 % range and chi2/dof against its expected range; stated errors before (the
    correlation-widened block errors) and after the error model (lib.physics.errors)."""
    groups = replicas.group((e.attrs, e.run) for e in runs)
    lines = ["| scene | quantity | R | mean | scatter | stated error before | ratio before (95 %) "
             "| χ²/dof before (expected 95 %) | stated error after | ratio after |",
             "|" + "---|" * 10]
    pooled = {q: [] for q in replicas.QUANTITIES}
    for key, members in sorted(groups.items(), key=lambda kv: str(kv[0])):
        if len(members) < 2:
            continue
        a = members[0].attrs
        scene = params.mixture_name(a["Dr"], a["Sr"]) + f" {a['theta']:g}°"
        raw = [summary.flow_summary(r, honest=False) for r in members]
        hon = [summary.flow_summary(r) for r in members]
        for q in replicas.QUANTITIES:
            before = replicas.scatter([s[q] for s in raw], [s[q + "_err"] for s in raw])
            after = replicas.scatter([s[q] for s in hon], [s[q + "_err"] for s in hon])
            if before.n < 2:
                continue
            pooled[q].append(before)
            lines.append(f"| {scene} | {q} | {before.n} | {before.mean:.4g} | {before.scatter:.2g} "
                         f"| {before.err_mean:.2g} | {before.ratio:.2f} ({before.ratio_lo:.2f}–"
                         f"{before.ratio_hi:.2f}) | {before.chi2 / before.dof:.2f} "
                         f"({before.chi2_lo:.2f}–{before.chi2_hi:.2f}) | {after.err_mean:.2g} | "
                         f"{after.ratio:.2f} |")
    lines += ["", "Pooled over the scenes (before the error model): the factor k = √(Σχ²/Σdof) "
              "by which the stated errors fall short, with its 95 % range:", "",
              "| quantity | scenes | k | 95 % range |", "|---|---|---|---|"]
    for q, sc in pooled.items():
        if sc:
            k, lo, hi = replicas.pooled_factor(sc)
            lines.append(f"| {q} | {len(sc)} | {k:.2f} | {lo:.2f}–{hi:.2f} |")
    return "\n".join(lines)


def _blocking_growth(run, s, counts=(20, 4)):
    """Plain block error of <v_x> over the run's window with counts[1] blocks over that with
    counts[0]: about 1 when the flow forgets faster than the longer blocks, larger when slow
    drifts outlast the blocks (then no error from this window can see them)."""
    t = np.asarray(run.timeseries["t"])
    w = np.asarray(run.timeseries["vx_mean"])[(t >= s["t_from"] - 1e-9) & (t <= s["t_to"] + 1e-9)]
    if len(w) < 2 * counts[0]:
        return math.nan
    err = [stats.block_error(stats.block_means(w, n)) for n in counts]
    return float(err[1] / err[0])


def replica_scenes(runs):
    """{quantity: [(values, stated errors before the error model), ...]}, one pair per scene
    with at least two replicas: what lib.study.replicas.calibrate takes."""
    out = {q: [] for q in replicas.QUANTITIES}
    for members in replicas.group((e.attrs, e.run) for e in runs).values():
        if len(members) < 2:
            continue
        raw = [summary.flow_summary(r, honest=False) for r in members]
        for q in replicas.QUANTITIES:
            out[q].append((np.array([x[q] for x in raw]), np.array([x[q + "_err"] for x in raw])))
    return out


def error_model_table(runs):
    """Markdown: per quantity, the pooled chi2/dof of the replicas against their stated errors,
    its 95 % upper bound, the floor the replicas call for and the one in force (lib.physics.errors)."""
    scenes = replica_scenes(runs)
    wanted = replicas.calibrate(scenes)
    lines = ["| quantity | scenes | pooled χ²/dof | 95 % upper bound | floor from the replicas "
             "| floor in force (lib/physics/errors.py) |", "|---|---|---|---|---|---|"]
    for q, sc in scenes.items():
        st = [replicas.scatter(x, e) for x, e in sc]
        st = [x for x in st if x.dof > 0 and math.isfinite(x.chi2)]
        if not st:
            continue
        chi2, dof = sum(x.chi2 for x in st), sum(x.dof for x in st)
        bound = float(replicas.sps.chi2.ppf(0.975, dof) / dof)
        lines.append(f"| {q} | {len(st)} | {chi2 / dof:.2f} | {bound:.2f} | "
                     f"{wanted.get(q, 0):.2g} | {errors.FLOOR.get(q, 0):.2g} |")
    return "\n".join(lines)


def crossval_table(runs):
    """Markdown: the error model tested out of sample. For each scene with replicas, the
    floors are calibrated on the other scenes only (lib.study.replicas.calibrate) and applied to this
    one; its replica scatter over the mean stated error is given before any floor, with the
    floor in force (calibrated on every scene, in sample) and with the left-out floor."""
    scenes = {}
    for key, members in sorted(replicas.group((e.attrs, e.run) for e in runs).items(),
                               key=lambda kv: str(kv[0])):
        if len(members) >= 2:
            a = members[0].attrs
            name = params.mixture_name(a["Dr"], a["Sr"]) + f" {a['theta']:g}°"
            raw = [summary.flow_summary(r, honest=False) for r in members]
            scenes[name] = {q: (np.array([x[q] for x in raw]), np.array([x[q + "_err"] for x in raw]))
                            for q in replicas.QUANTITIES}
    if len(scenes) < 2:
        return "Needs replicas of two scenes or more."
    lines = ["| scene left out | quantity | ratio, no floor | floor in force | ratio | floor from "
             "the other scenes | ratio out of sample |", "|---|---|---|---|---|---|---|"]
    for name, own in scenes.items():
        others = {q: [sc[q] for n, sc in scenes.items() if n != name] for q in replicas.QUANTITIES}
        left_out = replicas.calibrate(others)
        for q in ("I_D", "vx_mean", "y_large"):
            x, e = own[q]
            if np.isfinite(x).sum() < 2:           # no large grains in the mono layer
                continue
            ratio = lambda f: replicas.scatter(x, np.hypot(e, f * np.abs(x))).ratio  # noqa: E731
            f_in, f_out = errors.FLOOR.get(q, 0.0), left_out.get(q, 0.0)
            lines.append(f"| {name} | {q} | {ratio(0.0):.2f} | {f_in:.2g} | {ratio(f_in):.2f} | "
                         f"{f_out:.2g} | {ratio(f_out):.2f} |")
    return "\n".join(lines)


def replica_diagnostics(runs):
    """Markdown: per replica of each scene, its averaging window, the correlation widening,
    the blocking growth of <v_x>'s error, its basal slip and its bed's roughness (mean height
    of a unit disk resting in the bed's gaps, lib.physics.scene.bed_dips); then, across the replicas,
    how <v_x> and <I_D> go with the bed and the slip (Pearson r)."""
    groups = replicas.group((e.attrs, e.run) for e in runs)
    lines = ["| scene | seed | window (t0) | tau_vx (t0) | widening | blocking growth "
             "| ⟨I_𝒟⟩ | ⟨v_x⟩ | basal slip | bed dip (d_s) |", "|" + "---|" * 10]
    corr = []
    for key, members in sorted(groups.items(), key=lambda kv: str(kv[0])):
        if len(members) < 2:
            continue
        a = members[0].attrs
        scene = params.mixture_name(a["Dr"], a["Sr"]) + f" {a['theta']:g}°"
        vals = []
        for r in sorted(members, key=lambda r: r.attrs["seed"]):
            s = summary.flow_summary(r, honest=False)
            dip = float(np.mean(scene_lib.bed_dips(r.final.bed))) if r.final is not None else math.nan
            vals.append((s["vx_mean"], s["I_D"], s["vx_slip"], dip))
            lines.append(f"| {scene} | {r.attrs['seed']} | {s['t_from']:.0f}–{s['t_to']:.0f} | "
                         f"{s['tau_vx']:.0f} | {s['err_factor']:.2f} | {_blocking_growth(r, s):.2f} | "
                         f"{pm(s['I_D'], s['I_D_err'])} | {pm(s['vx_mean'], s['vx_mean_err'])} | "
                         f"{pm(s['vx_slip'], s['vx_slip_err'])} | {dip:.4f} |")
        v = np.array(vals)
        r_of = lambda i, j: float(np.corrcoef(v[:, i], v[:, j])[0, 1]) if len(v) > 2 else math.nan  # noqa: E731
        corr.append(f"| {scene} | {len(v)} | {r_of(0, 3):+.2f} | {r_of(0, 2):+.2f} | "
                    f"{r_of(1, 2):+.2f} | {r_of(1, 3):+.2f} |")
    lines += ["", "| scene | R | r(⟨v_x⟩, bed dip) | r(⟨v_x⟩, slip) | r(⟨I_𝒟⟩, slip) "
              "| r(⟨I_𝒟⟩, bed dip) |", "|---|---|---|---|---|---|"] + corr
    return "\n".join(lines)
