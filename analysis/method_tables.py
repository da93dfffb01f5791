"""The friction-law methods compared (docs/study.md): per mixture and
method its fit, marginal cost, agreement with the slow ramp and with the steady runs, and
the campaign's choice (lib.study.frictionmethods.choose). Markdown from the fitted points."""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from analysis import friction_law, ramp_vs_steady  # noqa: E402
from analysis.markdown import pm  # noqa: E402
from lib.study import frictionmethods  # noqa: E402
from lib.physics import params  # noqa: E402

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


def method_rows(pts, fits, costs, z_steady=None):
    """[{key, method, fit, cost, wall, z_phi, z_b, z_steady, b_exact}] for every mixture with a
    ramp method fitted: its fits by each method (lib/study/frictionmethods.py), the marginal cost in
    core-seconds (work at the unloaded rate, and wall time), the differences from the slow
    ramp (method a) in combined standard errors, and ``z_steady`` {(key, method): largest |z|
    of a ramp method's windows against the steady runs} (0 for method c, the reference);
    ``b_exact`` the b of the same points fitted with I_D taken as exact."""
    z_steady = z_steady or {}
    fit_of = {((r["Dr"], r["Sr"]), r["kind"]): r for r in fits}
    # the same points fitted as if I_D were exact: what regression dilution does to b
    exact = {((r["Dr"], r["Sr"]), r["kind"]): r
             for r in friction_law.fit_groups([p[:4] + (0.0,) + p[5:] for p in pts])}
    keys = sorted({k for k, m in fit_of if m in ("a", "b")})
    rows = []
    for key in keys:
        spent = {m: v for (k, m), v in costs.items() if k == key}
        ref = fit_of.get((key, "a"))
        for method in frictionmethods.METHODS:
            f = fit_of.get((key, method))
            if f is None:
                continue
            z = {q: ((f[q] - ref[q]) / math.hypot(f[q + "_err"], ref[q + "_err"])
                     if ref is not None and method != "a" else (0.0 if method == "a" else math.nan))
                 for q in ("phi", "b")}
            wall, work = frictionmethods.marginal_cost(method, spent)
            rows.append(dict(key=key, method=method, fit=f, phi_err=f["phi_err"],
                             b_err=f["b_err"], cost=work, wall=wall,
                             z_phi=z["phi"], z_b=z["b"], b_exact=exact[(key, method)]["b"],
                             z_steady=0.0 if method == "c" else z_steady.get((key, method), math.nan),
                             slopes=sorted({round(p[2], 1) for p in pts
                                            if p[0] == key and p[1] == method})))
    return rows


def to_target(row):
    """Factor on a method's work that brings its phi and b errors to the targets
    (lib.study.frictionmethods.target_factor: errors falling as 1/sqrt(averaging time))."""
    return frictionmethods.target_factor(row["phi_err"], row["b_err"])


def methods_table(pts, fits, costs, z_steady):
    """Markdown: the friction-law methods compared and the choice."""
    rows = method_rows(pts, fits, costs, z_steady)
    if not rows:
        return "No mixture has a ramp-measured law yet: the comparison is not measured."
    lines = ["| mixture | method | points | slopes (deg) | cost (core-min): work, wall | φ | b "
             "| χ²/dof | φ − φ_a (σ) | b − b_a (σ) | ramp windows against the steady runs: largest abs(z) "
             "| b with I_D taken as exact | work to reach the targets (core-min) |",
             "|" + "---|" * 13]
    for r in rows:
        f, key = r["fit"], r["key"]
        name = params.mixture_name(*key)
        span = f"{min(r['slopes']):g}–{max(r['slopes']):g}" if len(r["slopes"]) > 3 else \
            ", ".join(f"{t:g}" for t in r["slopes"])
        chi = f"{f['chi2'] / f['dof']:.2f}" if f["dof"] > 0 else "–"
        zs = ["–" if not math.isfinite(r[q]) else ("ref." if r["method"] == "a" else f"{r[q]:+.1f}")
              for q in ("z_phi", "z_b")]
        quasi = "ref." if r["method"] == "c" else f"{r['z_steady']:.1f}"
        lines.append(f"| {name} | {r['method']}: {frictionmethods.METHODS[r['method']]} | "
                     f"{f['n']} | {span} | {r['cost'] / 60:.0f}, {r['wall'] / 60:.0f} | "
                     f"{pm(f['phi'], f['phi_err'])} | "
                     f"{pm(f['b'], f['b_err'])} | {chi} | {zs[0]} | {zs[1]} | {quasi} | "
                     f"{r['b_exact']:.3f} | {r['cost'] * to_target(r) / 60:.0f} |")
    best, why = frictionmethods.choose(rows)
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
    """Markdown: every mixture's law by the campaign's method (lib.study.frictionmethods.CAMPAIGN):
    points and slopes, φ, b, χ²/dof, whether it meets the targets, the work its law runs took
    (lib.study.frictionmethods.marginal_cost, core-minutes at the unloaded rate) and, for a law that
    misses them, the jobs that would bring it there not run yet (``left``: {mixture key: [work
    in core-seconds of each, at most]}, lib.study.laws.target_plan; none left: all
    have run), with a summary line."""
    method = frictionmethods.CAMPAIGN
    t = frictionmethods.TARGET
    left = left or {}
    lines = ["| mixture | points | slopes (deg) | φ | b | χ²/dof | meets φ ± "
             f"{t['phi_err']:g}, b ± {t['b_err']:g} | work (core-min) | to the targets, left: "
             "jobs, core-min |", "|" + "---|" * 9]
    missing, todo = 0, []
    for f in (r for r in fits if r["kind"] == method):
        key = (f["Dr"], f["Sr"])
        spent = {m: v for (k, m), v in costs.items() if k == key}
        work = frictionmethods.marginal_cost(method, spent)[1] / 60
        ok = (f["phi_err"] <= t["phi_err"], f["b_err"] <= t["b_err"])
        meets = "yes" if all(ok) else ("b no" if ok[0] else "φ no" if ok[1] else "no")
        ext = "–"
        if not all(ok):
            missing += 1
            mine = left.get(key, [])
            todo += mine
            ext = f"{len(mine)}, {sum(mine) / 60:.0f}" if mine else "none (all run)"
        slopes = sorted({round(p[2], 1) for p in pts if p[0] == key and p[1] == method})
        lines.append(f"| {params.mixture_name(*key)} | {f['n']} | "
                     f"{', '.join(f'{x:g}' for x in slopes)} | {pm(f['phi'], f['phi_err'])} | "
                     f"{pm(f['b'], f['b_err'])} | "
                     f"{f['chi2'] / f['dof'] if f['dof'] > 0 else math.nan:.2f} | {meets} | "
                     f"{work:.0f} | {ext} |")
    if len(lines) == 2:
        return "No law measured yet."
    plan = ("`campaigns/friction --table campaigns/paper.table --to-targets`; a law's "
            "extensions are known once its run below has ended")
    if missing and not todo:
        summary = (f"{missing} of {len(lines) - 2} laws miss the targets, with nothing left to "
                   f"run in the plan that brings laws there ({plan}): \"none (all run)\".")
    else:
        summary = (f"{missing} of {len(lines) - 2} laws miss the targets; the jobs that would "
                   f"bring them there not run yet: {len(todo)}, at most "
                   f"{sum(todo) / 3600:.1f} core-hours at the unloaded rate ({plan}).")
    lines += ["", summary]
    return "\n".join(lines)
