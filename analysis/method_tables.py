"""The friction-law methods compared (docs/study.md): per mixture and
method its fit, marginal cost, agreement with the slow ramp and with the steady runs, and
the campaign's choice (lib.study.frictionmethods.choose): the markdown of
lib.reports.lawreports' data, and which ramps stayed quasi-steady (:func:`steadiness_of_ramps`)."""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from analysis import ramp_vs_steady  # noqa: E402
from analysis.markdown import cells  # noqa: E402
from lib.study import frictionmethods  # noqa: E402
from lib.reports import lawreports  # noqa: E402

__all__ = ["steadiness_of_ramps", "method_rows", "to_target", "methods_table", "laws_table"]


def steadiness_of_ramps(cat):
    """{(mixture key, method): largest |z| of the method's ramp windows against the steady runs
    of the mixture inside the ramp's range} (analysis/ramp_vs_steady.compare_entries, of <I_D>
    and <mu*>, the replicas at one slope as one measurement: per_slope); NaN where no steady
    run lies inside a ramp's range. ``cat``: the study's catalogue (lib.study.catalogue), its
    ramps and chute runs."""
    by_method, steady = {}, {}
    for e in cat.ramps():
        method = frictionmethods.method_of("ramp", e.attrs)
        if method:
            by_method.setdefault((e.mixture, method), []).append(e)
    for e in cat.runs():            # compare_entries() keeps those inside each ramp's range
        steady.setdefault(e.mixture, []).append(e)
    out = {}
    for (key, method), ramps in by_method.items():
        zs = [abs(r[q]) for p in ramps
              for r in ramp_vs_steady.per_slope(
                  ramp_vs_steady.compare_entries(p, steady.get(key, []))[1])
              for q in ("z_I_D", "z_mu_star")]
        out[(key, method)] = max(zs) if zs else math.nan
    return out


method_rows, to_target = lawreports.method_rows, lawreports.to_target


def _slopes(slopes):
    """Slopes (deg) as a list, or as their range when there are more than three."""
    return (f"{min(slopes):g}–{max(slopes):g}" if len(slopes) > 3
            else ", ".join(f"{t:g}" for t in slopes))


def methods_table(pts, fits, costs, z_steady):
    """Markdown of lib.reports.lawreports.methods: the friction-law methods compared and the
    choice."""
    t = lawreports.methods(pts, fits, costs, z_steady)
    if not len(t):
        return "No mixture has a ramp-measured law yet: the comparison is not measured."
    lines = ["| mixture | method | points | slopes (deg) | cost (core-min): work, wall | φ | b "
             "| χ²/dof | φ − φ_a (σ) | b − b_a (σ) | ramp windows against the steady runs: largest abs(z) "
             "| b with I_D taken as exact | work to reach the targets (core-min) |",
             "|" + "---|" * 13]
    for r in t.records():
        c, m = cells(t, r), r["method"]
        zs = ["ref." if m == "a" and math.isfinite(r[q]) else c[q] for q in ("z_phi", "z_b")]
        lines.append(f"| {c['mixture']} | {m}: {frictionmethods.METHODS[m]} | {c['points']} | "
                     f"{_slopes(r['slopes'])} | {c['work_min']}, {c['wall_min']} | {c['phi']} | "
                     f"{c['b']} | {c['chi2_dof']} | {zs[0]} | {zs[1]} | "
                     f"{'ref.' if m == 'c' else c['z_steady']} | {c['b_exact']} | "
                     f"{c['to_targets_min']} |")
    best, why = t.summary["choice"], t.summary["why"]
    lines += ["", f"Targets: φ to ±{frictionmethods.TARGET['phi_err']:g} and b to "
              f"±{frictionmethods.TARGET['b_err']:g} (one standard error). The top slope is "
              f"{frictionmethods.THETA_TOP:g}° or, for a mixture that does not flow steadily "
              f"there, the highest slope where it does (`lib.study.frictionmethods.law_slopes`; "
              f"the slopes column). Choice: "
              + (f"**method {best}** ({why})." if best else f"none yet ({why}).")
              + f" The campaign measures every mixture's law by method "
              f"{frictionmethods.CAMPAIGN} (`lib.study.frictionmethods.CAMPAIGN`)."]
    return "\n".join(lines)


def laws_table(pts, fits, costs, left=None):
    """Markdown of lib.reports.lawreports.campaign_laws: every mixture's law by the campaign's
    method against the targets, the work it took and the jobs left that would bring it there
    (``left``), with a summary line."""
    t = lawreports.campaign_laws(pts, fits, costs, left)
    if not len(t):
        return "No law measured yet."
    target = frictionmethods.TARGET
    lines = ["| mixture | points | slopes (deg) | φ | b | χ²/dof | meets φ ± "
             f"{target['phi_err']:g}, b ± {target['b_err']:g} | work (core-min) | to the targets, "
             "left: jobs, core-min |", "|" + "---|" * 9]
    for r in t.records():
        c = cells(t, r)
        meets = ("yes" if r["phi_meets"] and r["b_meets"] else "b no" if r["phi_meets"]
                 else "φ no" if r["b_meets"] else "no")
        ext = ("–" if r["jobs_left"] is None else f"{c['jobs_left']}, {c['left_min']}"
               if r["jobs_left"] else "none (all run)")
        lines.append(f"| {c['mixture']} | {c['points']} | {', '.join(f'{x:g}' for x in r['slopes'])} "
                     f"| {c['phi']} | {c['b']} | {c['chi2_dof']} | {meets} | {c['work_min']} | "
                     f"{ext} |")
    s = t.summary
    plan = ("`campaigns/friction --table campaigns/paper.table --to-targets`; a law's "
            "extensions are known once its run below has ended")
    if s["missing"] and not s["todo_jobs"]:
        summary = (f"{s['missing']} of {len(t)} laws miss the targets, with nothing left to "
                   f"run in the plan that brings laws there ({plan}): \"none (all run)\".")
    else:
        summary = (f"{s['missing']} of {len(t)} laws miss the targets; the jobs that would "
                   f"bring them there not run yet: {s['todo_jobs']}, at most "
                   f"{s['todo_hours']:.1f} core-hours at the unloaded rate ({plan}).")
    lines += ["", summary]
    return "\n".join(lines)
