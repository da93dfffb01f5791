"""The "Is the law local?" blocks of docs/study.md: the weight balance of the consistent fields
bin by bin, their dependence on the kernel width, and the friction law across heights (lib.physics.cg,
lib.physics.locality). Each function takes the chute runs' entries of the study's catalogue
(lib.study.catalogue, analysis/study_docs.load) and returns markdown; :func:`figure` draws mu*(I_D) coloured by H and b against H."""
import dataclasses
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from analysis.markdown import pm  # noqa: E402
from lib.physics import cg, claims, locality, params, rheology  # noqa: E402
from lib.run import summary  # noqa: E402

__all__ = ["WIDTHS", "consistent_runs", "points", "balance_table", "width_table",
           "locality_table", "figure", "claims_rows"]

#: kernel widths (d_s) at which the fields are compared: half a small grain to half the largest
WIDTHS = (0.5, 1.0, 2.0, 4.0)


def consistent_runs(runs, steady=True):
    """The runs of ``runs`` whose profiles carry the coarse-graining sums: the usable steady
    ones, or with ``steady`` False every complete one (the balance holds in a slowly changing
    flow too: a drift of v_x by 0.5 over 500 t0 moves P by less than 0.1 %)."""
    return [e for e in runs if e.run.profiles is not None and e.run.profiles.cg is not None
            and (e.steady if steady else e.status == "complete")]


def _label(r):
    a = r.attrs
    return (f"{params.mixture_name(a['Dr'], a['Sr'])}, H {a['H']:g}, {a['theta']:g}°"
            + ("" if a.get("steady") == "steady" else f" ({a.get('steady')})"))


def balance(pr, theta):
    """Over the central bins where the balance is checked (lib.physics.rheology.balance_bins):
    (largest |P/P_w - 1|, median block error of
    P/P_w - 1, largest |P - P_w| in its block errors, bins left out) of profiles ``pr``
    (lib.physics.rheology.momentum_balance, weight_load's P_w)."""
    _, _, central = rheology.central_part(pr)
    c = rheology.balance_bins(pr)
    if not c.any():
        return math.nan, math.nan, math.nan, int(central.sum())
    b = rheology.momentum_balance(pr, theta, c)
    return (b.rel_max, float(np.median(b.rel_err)),
            float(np.max(np.abs(b.rel / b.rel_err))), int((central & ~c).sum()))


def balance_table(runs):
    """Markdown: per consistent result, the weight balance over the central part with the
    consistent fields (kernel of :data:`lib.physics.cg.WIDTH`) and with the mixed ones of the same run
    (branch stress on slabs against the integral of nu), the statistical error, and how many
    samples were averaged."""
    rows = ["| flow | samples | consistent: max \\|P/P_w − 1\\| | its error (median) | max z "
            "| mixed on the same run: max \\|P/P_w − 1\\| |", "|---|---|---|---|---|---|"]
    for r in (e.run for e in consistent_runs(runs, steady=False)):
        pr, th = r.profiles, r.attrs["theta"]
        dev, err, z, _ = balance(pr, th)
        _, _, c = rheology.central_part(pr)
        p, _ = rheology.pressure_shear(pr.sigma)
        mixed_w, _ = rheology.weight_above(pr.edges, pr.nu, th)
        mixed = float(np.max(np.abs(p[c] / mixed_w[c] - 1))) if c.any() else math.nan
        rows.append(f"| {_label(r)} | {pr.n_samples} | {dev:.4f} | {err:.4f} | {z:.1f} | "
                    f"{mixed:.3f} |")
    if len(rows) == 2:
        return "No result with the consistent fields yet."
    return "\n".join(rows)


def width_table(runs, widths=WIDTHS):
    """Markdown: <I_D> (with its error) and the largest |P/P_w - 1| of each consistent result
    with the kernel of each width in ``widths`` (d_s): a plateau is where they do not move."""
    head = " | ".join(f"w = {w:g}" for w in widths)
    rows = [f"| flow | quantity | {head} |", "|---|---|" + "---|" * len(widths)]
    for r in (e.run for e in consistent_runs(runs, steady=False)):
        fp, dev = [], []
        for w in widths:
            pr = cg.consistent(r.profiles, w)
            s = summary.flow_summary(dataclasses.replace(r, profiles=pr, summary=None))
            fp.append(pm(s["I_D"], s["I_D_err"]))
            b = balance(pr, r.attrs["theta"])
            dev.append(f"{b[0]:.3f}" + (f" ({b[3]} bins reach the bed)" if b[3] else ""))
        rows.append(f"| {_label(r)} | ⟨I_𝒟⟩ | {' | '.join(fp)} |")
        rows.append(f"| | max \\|P/P_w − 1\\| | {' | '.join(dev)} |")
    if len(rows) == 2:
        return "No result with the consistent fields yet."
    return "\n".join(rows)


def points(runs):
    """lib.physics.locality.Point of every usable steady run of ``runs`` (the flow summary, lib.run.summary)."""
    out = []
    for e in runs:
        r, a = e.run, e.attrs
        if not e.steady:
            continue
        s = summary.of(r)
        out.append(locality.Point(key=params.mixture_key(a["Dr"], a["Sr"]), H=float(a["H"]),
                                  theta=float(a["theta"]),
                                  I_D=s["I_D"], I_D_err=s["I_D_err"], mu=s["mu_star"],
                                  mu_err=s["mu_star_err"],
                                  consistent=r.profiles.weight is not None))
    return out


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


def claims_rows(runs, theta=params.THETA0, height=30.0):
    """Markdown: claims (iii), (iv) and (vii) of the paper re-stated with the consistent fields,
    from the consistent results of ``runs`` at ``theta`` (deg) and ``height`` (d_s), per
    mixture the one averaged over the most samples:

    (iii) the solid fraction of the centres on a kernel of half the largest grain (w = D_r / 2,
    at least 1 d_s), which averages out the grain-scale layering of nu, stays within 0.05 of
    0.8 over the central part; (iv) P follows the weight of the centres within 1 % in every
    central bin, and sum tau / sum P is tan theta within 2 %; (vii) I_D / I_mono at equal
    pressure (lib.physics.rheology.collapse) with both flows on the consistent fields."""
    at = {}
    for r in (e.run for e in consistent_runs(runs)):      # per mixture its most precise average: most samples
        k = params.mixture_key(r.attrs["Dr"], r.attrs["Sr"])
        if (float(r.attrs["theta"]) == theta and float(r.attrs["H"]) == height
                and (k not in at or r.profiles.n_samples > at[k].profiles.n_samples)):
            at[k] = r
    if not at:
        return "No result with the consistent fields at this slope and height yet."
    lines = ["| claim | measure | per flow (consistent fields) | verdict |", "|---|---|---|---|"]

    def row(claim, measure, cells, verdicts):
        ok = [v for v in verdicts.values()]
        verdict = ("not measured" if not ok else "confirmed" if all(ok) else
                   "refuted" if not any(ok) else "partly: fails for " + ", ".join(
                       params.mixture_name(*k) for k, v in verdicts.items() if not v))
        lines.append(f"| {claim} | {measure} | {'; '.join(cells) or '–'} | {verdict} |")

    dens = {}
    for k, r in at.items():
        w = max(1.0, k[0] / 2)
        pr = cg.consistent(r.profiles, w)
        rho = cg.fields({q: getattr(pr.cg, q) for q in cg.SUMS},
                        cg.kernel_weights(pr.cg.edges, pr.y, w))["rho"]
        _, _, c = rheology.central_part(pr)
        dens[k] = (w, float(rho[c].min()), float(rho[c].max()))
    row("(iii) ν ≈ 0.8 across the layer", "solid fraction of the centres on a kernel of half "
        "the largest grain: least and largest over the central part",
        [f"{params.mixture_name(*k)} (w = {w:g}): {lo:.3f}–{hi:.3f}" for k, (w, lo, hi) in dens.items()],
        {k: abs(lo - 0.8) <= 0.05 and abs(hi - 0.8) <= 0.05 for k, (_, lo, hi) in dens.items()})
    wb = {k: claims.weight_balance(r.profiles, r.attrs["theta"]) for k, r in at.items()}
    row("(iv) P and τ follow the weight (eq. 3)", "largest \\|P/P_w − 1\\| over the central part, "
        "P_w the centres' weight on the same kernel; Στ/ΣP against tan θ",
        [f"{params.mixture_name(*k)}: {v[0]:.4f}; {v[1]:.4f} vs {v[2]:.4f}" for k, v in wb.items()],
        {k: v[0] <= 0.01 and abs(v[1] / v[2] - 1) < 0.02 for k, v in wb.items()})
    mono = at.get((1.0, 0.0))
    if mono is None:
        row("(vii) I_𝒟 collapses on the quasi-monodisperse I where I does not",
            "needs the quasi-monodisperse layer with the consistent fields at this slope", [], {})
    else:
        col = {k: rheology.collapse(r.profiles, k[0], mono.profiles) for k, r in at.items()
               if k != (1.0, 0.0)}
        row("(vii) I_𝒟 collapses on the quasi-monodisperse I where I does not",
            "I_𝒟/I_mono and I/I_mono at equal pressure (central part), both consistent",
            [f"{params.mixture_name(*k)}: {pm(c.I_D_ratio, c.I_D_ratio_err)}, "
             f"{pm(c.I_ratio, c.I_ratio_err)}" for k, c in col.items()],
            {k: abs(c.I_D_ratio - 1) <= max(2 * c.I_D_ratio_err, 0.15)
             and abs(c.I_D_ratio - 1) < abs(c.I_ratio - 1) for k, c in col.items()})
    return "\n".join(lines)
