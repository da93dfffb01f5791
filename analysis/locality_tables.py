"""The "Is the law local?" blocks of docs/study.md: the weight balance of the consistent fields
bin by bin, their dependence on the kernel width, and the friction law across heights (lib.physics.cg,
lib.physics.locality). The balance and width tables render lib.reports.consistent's data; the
others take the chute runs' entries of the study's catalogue (lib.study.catalogue,
analysis/study_docs.load) and return markdown; :func:`figure` draws mu*(I_D) coloured by H and
b against H."""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from analysis.markdown import cell, cells, claim_row, pm  # noqa: E402
from lib.physics import locality, params  # noqa: E402
from lib.reports import consistent, stoppingslopes  # noqa: E402

__all__ = ["WIDTHS", "consistent_runs", "points", "balance_table", "width_table",
           "locality_table", "stopping_table", "figure", "claims_rows"]

WIDTHS = consistent.WIDTHS
consistent_runs = consistent.consistent_runs
#: rows of a long per-run list kept on the page; the whole list is its CSV in docs/study/
WORST = 3


def _label(r):
    """A flow's name from a record of lib.reports.consistent's tables."""
    return (f"{r['mixture']}, H {r['H']:g}, {r['theta']:g}°"
            + ("" if r["state"] == "steady" else f" ({r['state']})"))


def balance_table(t, csv_name="balance.csv"):
    """Markdown of lib.reports.consistent.balances ``t``: the results that balance the weight
    least well with the consistent fields, and how far the whole list (the CSV ``csv_name`` of
    docs/study/) goes, for those and for the mixed fields of the same runs."""
    if not len(t):
        return "No result with the consistent fields yet."
    rows = ["| flow | samples | consistent: max \\|P/P_w − 1\\| | its error (median) | max z "
            "| mixed on the same run: max \\|P/P_w − 1\\| |", "|---|---|---|---|---|---|"]
    worst = sorted(t.records(), key=lambda r: -np.nan_to_num(r["deviation"], nan=-1))[:WORST]
    for r in worst:
        c = cells(t, r)
        rows.append(f"| {_label(r)} | {c['samples']} | {c['deviation']} | {c['deviation_err']} "
                    f"| {c['z_max']} | {c['mixed_deviation']} |")
    fmt = lambda q, x: cell(x, t.fmt(q))  # noqa: E731
    rows += ["", f"The {WORST} results that balance least well, of {len(t)} "
             f"([{csv_name}](study/{csv_name}) has them all): with the consistent fields every "
             f"result balances to {fmt('deviation', float(np.nanmax(t.column('deviation'))))} or better, "
             f"every bin within {fmt('z_max', float(np.nanmax(t.column('z_max'))))} of its errors; the mixed fields of "
             f"the same runs miss by up to {fmt('mixed_deviation', float(np.nanmax(t.column('mixed_deviation'))))}."]
    return "\n".join(rows)


def width_table(t, csv_name="widths.csv"):
    """Markdown of lib.reports.consistent.widths ``t``: the results whose <I_D> moves most with
    the kernel width (lib.reports.consistent.spread), each width's <I_D> and balance; the whole
    list is the CSV ``csv_name`` of docs/study/."""
    if not len(t):
        return "No result with the consistent fields yet."
    ws = sorted(set(t.column("w")))
    moves = consistent.spread(t)
    by_flow = {}
    for r in t.records():
        by_flow.setdefault(r["result"], []).append(r)
    rows = [f"| flow | quantity | {' | '.join(f'w = {w:g}' for w in ws)} | ⟨I_𝒟⟩ moves by "
            "(its errors) |",
            "|---|---|" + "---|" * (len(ws) + 1)]
    for name in sorted(moves, key=lambda n: -np.nan_to_num(moves[n], nan=-1))[:WORST]:
        at = by_flow[name]
        c = [cells(t, r) for r in at]
        dev = [x["deviation"] + (f" ({r['bins_at_bed']} bins reach the bed)" if r["bins_at_bed"]
                                 else "") for x, r in zip(c, at)]
        rows.append(f"| {_label(at[0])} | ⟨I_𝒟⟩ | {' | '.join(x['I_D'] for x in c)} "
                    f"| {cell(moves[name], '.1f')} |")
        rows.append(f"| | max \\|P/P_w − 1\\| | {' | '.join(dev)} | |")
    flat = sum(1 for m in moves.values() if m <= 1)
    rows += ["", f"The {WORST} results whose ⟨I_𝒟⟩ moves most with w, of {len(moves)} "
             f"([{csv_name}](study/{csv_name}) has every width of every result): max − min of "
             f"⟨I_𝒟⟩ over the widths whose kernel keeps clear of the bed, in the median of its "
             f"errors; {flat} results stay within one error there, a plateau."]
    return "\n".join(rows)


points = consistent.points


def locality_table(pts):
    """Markdown: per mixture and height the slopes, points (how many with the consistent
    fields), the number of large-grain layers H S_r / D_r, phi and b of that height; then per
    mixture the law over all heights, its chi^2/dof, the probability of the per-height laws'
    chi^2 drop under one local law (lib.physics.locality) and the verdict."""
    rows = ["| mixture | H (d_s) | large layers | slopes (°) | points (consistent) | φ | b |",
            "|---|---|---|---|---|---|---|"]
    verdicts = ["", "| mixture | heights | points | φ (all heights) | b (all heights) | χ²/dof "
                "| χ²/dof per height (sum) | p of one law | single-slope heights: z from the other heights' law, the b it implies | local? |",
                "|---|---|---|---|---|---|---|---|---|---|"]
    for loc in locality.locality(pts):
        name = params.mixture_name(*loc.key)
        mine = [p for p in pts if p.key == loc.key]
        for h in loc.heights:
            at = [p for p in mine if p.H == h]
            law = loc.per.get(h)
            slopes = ", ".join(f"{t:g}" for t in sorted({p.theta for p in at}))
            rows.append(f"| {name} | {h:g} | {locality.large_layers(h, loc.key[1], loc.key[0]):.1f} "
                        f"| {slopes} | {len(at)} ({sum(p.consistent for p in at)}) | "
                        + (f"{pm(law.phi, law.phi_err)} | {pm(law.b, law.b_err)} |" if law
                           else "– | – |"))
        one = loc.one
        per_chi = sum(law.chi2 for law in loc.per.values())
        per_dof = sum(law.dof for law in loc.per.values())
        alone = ", ".join(f"H {h:g}: z {z:+.1f}, b {pm(*loc.implied_b[h])} at the others' φ"
                          for h, z in loc.alone.items()) or "–"
        verdict = {True: "yes", False: "no", None: "not testable"}[loc.local]
        verdicts.append(
            f"| {name} | {', '.join(f'{h:g}' for h in loc.heights)} | {len(mine)} | "
            + (f"{pm(one.phi, one.phi_err)} | {pm(one.b, one.b_err)} | "
               f"{one.chi2:.1f}/{one.dof} | " if one else "– | – | – | ")
            + (f"{per_chi:.1f}/{per_dof} | " if len(loc.per) >= 2 else "– | ")
            + (f"{loc.p:.2f} | " if math.isfinite(loc.p) else "– | ")
            + f"{alone} | {verdict} |")
    if len(rows) == 2:
        return "No steady point yet."
    return "\n".join(rows + verdicts)


def figure(pts, path):
    """mu*(I_D) of every point coloured by H (filled: consistent fields, open: mixed), with each
    mixture's law over all heights; and b of each height's own law against H."""
    locs = locality.locality(pts)
    keys = [loc.key for loc in locs]
    fig, axes = plt.subplots(1, len(keys) + 1, figsize=(4.2 * (len(keys) + 1), 3.8),
                             squeeze=False)
    heights = sorted({p.H for p in pts})
    colour = {h: plt.cm.viridis(i / max(len(heights) - 1, 1)) for i, h in enumerate(heights)}
    for ax, loc in zip(axes[0], locs):
        for p in (p for p in pts if p.key == loc.key):
            ax.errorbar(p.I_D, p.mu, xerr=p.I_D_err, yerr=p.mu_err, fmt="o", ms=5,
                        color=colour[p.H], mfc=colour[p.H] if p.consistent else "none")
        if loc.one is not None:
            x = np.linspace(0, max(p.I_D for p in pts if p.key == loc.key) * 1.1, 2)
            ax.plot(x, loc.one.phi + loc.one.b * x, "k-", lw=1)
        ax.set_title(params.mixture_name(*loc.key))
        ax.set_xlabel(r"$\langle I_\mathcal{D}\rangle$")
        ax.set_ylabel(r"$\langle \mu^*\rangle$")
    for h in heights:
        axes[0][0].plot([], [], "o", color=colour[h], label=f"H = {h:g}")
    axes[0][0].legend(fontsize=8)
    ax = axes[0][-1]
    for loc in locs:
        hs = sorted(loc.per)
        if hs:
            ax.errorbar(hs, [loc.per[h].b for h in hs], yerr=[loc.per[h].b_err for h in hs],
                        fmt="o-", capsize=3, label=params.mixture_name(*loc.key))
    ax.set_xlabel("H (d_s)")
    ax.set_ylabel("b of the height's own law")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def claims_rows(runs, theta=params.THETA0):
    """Markdown of lib.reports.consistent.claims_of: claims (iii), (iv) and (vii) of the paper
    re-stated with the consistent fields, on the results of ``runs`` at ``theta`` (deg), one
    cell per flow (mixture and height)."""
    got = {c.name: c for c in consistent.claims_of(runs, theta)}
    if not got:
        return "No result with the consistent fields at this slope yet."
    name = lambda k: f"{params.mixture_name(*k[0])}, H {k[1]:g}"  # noqa: E731

    def row(key, claim, measure, cell_of):
        c = got[key]
        return claim_row(claim, measure, [cell_of(k, v) for k, v in c.values.items()],
                         c.verdict, [name(k) for k in c.failed])

    mono = got["vii"].extra["mono"]
    lines = ["| claim | measure | per flow (consistent fields) | verdict |", "|---|---|---|---|",
             row("iii", "(iii) ν ≈ 0.8 across the layer", "solid fraction of the centres on a "
                 "kernel of half the largest grain: least and largest over the central part",
                 lambda k, v: f"{name(k)} (w = {v[0]:g}): {v[1]:.3f}–{v[2]:.3f}"),
             row("iv", "(iv) P and τ follow the weight (eq. 3)", "largest \\|P/P_w − 1\\| over "
                 "the central part, P_w the centres' weight on the same kernel; Στ/ΣP against tan θ",
                 lambda k, v: f"{name(k)}: {v[0]:.4f}; {v[1]:.4f} vs {v[2]:.4f}"),
             row("vii", "(vii) I_𝒟 collapses on the quasi-monodisperse I where I does not",
                 "I_𝒟/I_mono and I/I_mono at equal pressure (central part), against the "
                 "quasi-monodisperse layer of the same height (H " + ", ".join(f"{h:g}" for h in mono)
                 + "), both consistent" if mono else
                 "needs the quasi-monodisperse layer with the consistent fields at this slope",
                 lambda k, v: f"{name(k)}: {cell(v[0])}, {cell(v[1])}")]
    return "\n".join(lines)


def stopping_table(t):
    """Markdown of lib.reports.stoppingslopes.stopping_slopes ``t``: per layer where it flows
    and where it stops, against its law's arctan(phi)."""
    if not len(t):
        return "No layer of the law across heights has flowed steadily yet."
    rows = ["| mixture | H (d_s) | L (d_s) | lowest steady flow (°) | stops at (°) "
            "| still flowing at its cap (°) | arctan φ of its law (°) | verdict |",
            "|---|---|---|---|---|---|---|---|"]
    for r in t.records():
        c = cells(t, r)
        law = c["arctan_phi"] + (" (all heights)" if r["law_of"] == "all" else "")
        rows.append(f"| {r['mixture']} | {c['H']} | {c['L']} | {c['flows_at']} | {c['stops_at']} "
                    f"| {c['slowing_at'] or '–'} | {law} | {r['verdict']} |")
    s = t.summary
    rows += ["", f"A stop seen on {s['layers']} of {len(t)} layers; {s['above']} of them stop where "
                 f"the law of their height still flows (tan θ above φ by more than "
                 f"{stoppingslopes.Z_ABOVE:g} of φ's errors)."]
    return "\n".join(rows)
