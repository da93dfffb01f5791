"""The "Is the law local?" blocks of docs/study.md: the weight balance of the consistent fields
bin by bin, their dependence on the kernel width, and the friction law across heights (lib.cg,
lib.locality). Each function takes [(path, Run)] (analysis/study_docs.load) and returns
markdown; :func:`figure` draws mu*(I_D) coloured by H and b against H."""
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
from lib import aggregate, cg, locality, params, rheology, stats, summary  # noqa: E402

__all__ = ["WIDTHS", "consistent_runs", "points", "balance_table", "width_table",
           "locality_table", "figure"]

#: kernel widths (d_s) at which the fields are compared: half a small grain to half the largest
WIDTHS = (0.5, 1.0, 2.0, 4.0)


def consistent_runs(runs):
    """The usable steady runs of ``runs`` whose profiles carry the coarse-graining sums."""
    return [(f, r) for f, r in runs if r.profiles is not None and r.profiles.cg is not None
            and not aggregate.why_unusable(r.attrs, True)]


def _label(r):
    a = r.attrs
    return f"{params.mixture_name(a['Dr'], a['Sr'])}, H {a['H']:g}, {a['theta']:g}°"


def balance(pr, theta):
    """Over the central part: (largest |P/P_w - 1|, median block error of P/P_w - 1, largest
    |P - P_w| in its block errors) of profiles ``pr`` (lib.rheology.weight_load's P_w)."""
    _, _, c = rheology.central_part(pr)
    p, _ = rheology.pressure_shear(pr.sigma)
    pw, _ = rheology.weight_load(pr, theta)
    if not c.any():
        return math.nan, math.nan, math.nan
    n_b = len(pr.blocks["nu"])
    d = np.array([rheology.pressure_shear(pr.blocks["sigma"][i])[0]
                  - rheology.weight_load(pr, theta, i)[0] for i in range(n_b)])
    err = stats.block_error(list(d)) * pr.err_factor
    rel = p[c] / pw[c] - 1
    return (float(np.max(np.abs(rel))), float(np.median(err[c] / pw[c])),
            float(np.max(np.abs((p - pw)[c] / err[c]))))


def balance_table(runs):
    """Markdown: per consistent result, the weight balance over the central part with the
    consistent fields (kernel of :data:`lib.cg.WIDTH`) and with the mixed ones of the same run
    (branch stress on slabs against the integral of nu), the statistical error, and how many
    samples were averaged."""
    rows = ["| flow | samples | consistent: max \\|P/P_w − 1\\| | its error (median) | max z "
            "| mixed on the same run: max \\|P/P_w − 1\\| |", "|---|---|---|---|---|---|"]
    for _, r in consistent_runs(runs):
        pr, th = r.profiles, r.attrs["theta"]
        dev, err, z = balance(pr, th)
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
    for _, r in consistent_runs(runs):
        fp, dev = [], []
        for w in widths:
            pr = cg.consistent(r.profiles, w)
            s = summary.flow_summary(dataclasses.replace(r, profiles=pr, summary=None))
            fp.append(pm(s["I_D"], s["I_D_err"]))
            dev.append(f"{balance(pr, r.attrs['theta'])[0]:.3f}")
        rows.append(f"| {_label(r)} | ⟨I_𝒟⟩ | {' | '.join(fp)} |")
        rows.append(f"| | max \\|P/P_w − 1\\| | {' | '.join(dev)} |")
    if len(rows) == 2:
        return "No result with the consistent fields yet."
    return "\n".join(rows)


def points(runs):
    """lib.locality.Point of every usable steady run of ``runs`` (the flow summary, lib.summary)."""
    out = []
    for _, r in runs:
        a = r.attrs
        if aggregate.why_unusable(a, r.profiles is not None):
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
    chi^2 drop under one local law (lib.locality) and the verdict."""
    rows = ["| mixture | H (d_s) | large layers | slopes (°) | points (consistent) | φ | b |",
            "|---|---|---|---|---|---|---|"]
    verdicts = ["", "| mixture | heights | points | φ (all heights) | b (all heights) | χ²/dof "
                "| χ²/dof per height (sum) | p of one law | single-slope heights (z) | local? |",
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
        alone = ", ".join(f"H {h:g}: {z:+.1f}" for h, z in loc.alone.items()) or "–"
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
