"""The paper's figures and table from a campaign's results.

    python3 analysis/paper_figures.py DIR [DIR ...] --out FIGDIR [--theta 17]

DIRs hold chute results and theta-ramp results (.h5). Writes to FIGDIR:

- fig2a.png: the final configurations of the paper's 15 mixtures in a grid (D_r by S_r), disks
  to scale by species, those crossing the periodic edge drawn whole (Figs. 1, 2a);
- fig2b.png: v_x(y) of each mixture (line, with error band) against the quasi-monodisperse
  flow at the same slope (circles), and D(y) (grey, top axis), one panel per mixture (Fig. 2b);
- fig3a.png: I_D(y) of each mixture against the quasi-monodisperse I(y) (Fig. 3a), with the
  central part (lib.physics.rheology.central_part) shaded;
- fig3b.png, friction_law.csv: mu*(I_D) and the fits of eq. (7), one law per mixture by the
  campaign's method (lib.study.frictionmethods.CAMPAIGN; analysis/friction_law.py), one panel per
  S_r against the quasi-monodisperse law;
- methods.png, friction_methods.csv: every method's points and fit, one panel per mixture
  measured by ramps as well (docs/study.md, section 2);
- collapse.png: I_D(y) / I_mono and I(y) / I_mono against D(y) over the central part of
  each mixture at --theta, the quasi-monodisperse I taken at the same pressure
  (lib.physics.rheology.collapse): the paper's claim is I_D / I_mono = 1 whatever D;
- phi_b.png: phi and b of eq. (7) against D_r, one curve per S_r;
- paper_table.md: phi, b per mixture and, at --theta, <I_D> and <I> against the
  quasi-monodisperse value, the ratios and the exponent beta of the length d_s D^beta that
  makes the inertial number collapse (paper: beta = 1), how far <mu*> lies from the
  quasi-monodisperse law at the mixture's <I_D>, with a verdict column saying where this
  agrees with the paper's claims and where not.

Only complete, steady flows enter (the others are listed as skipped).
"""
import argparse
import dataclasses
import glob
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402

from analysis import friction_law  # noqa: E402
from lib.study import catalogue, csvtable, frictionmethods  # noqa: E402
from lib.reports.sections import comparable  # noqa: E402
from lib.physics import errors, lawfit, params, rheology  # noqa: E402
from lib.run import inputs, summary  # noqa: E402

def find_files(dirs):
    files = []
    for d in dirs:
        files += [d] if d.endswith(".h5") else sorted(glob.glob(os.path.join(d, "*.h5")))
    return [f for f in files if not os.path.basename(f).startswith(("summary", ".tmp"))]


def steady_runs(cat, theta, skipped=None):
    """{mixture key: Run} of the mixtures' profile runs at ``theta`` in the catalogue ``cat``
    (lib.study.catalogue.Catalogue.profile_row: at ``theta`` or, for a mixture that stops
    there, at the lowest slope below the friction-law slopes where it flows; the campaign's own
    row, replicas with other seeds are compared in docs/benchmark.md, not mixed into the
    figures) that are measured steady flows. Mixtures whose row is unusable go to ``skipped``
    {key: reason} if given."""
    out = {}
    for key in cat.mixtures():
        row = cat.profile_row(key, theta)
        if row is None:
            continue
        if row.usable:
            print(f"skip {row.path}: {row.usable}", file=sys.stderr)
            if skipped is not None:
                skipped.setdefault(key, row.usable)
            continue
        out[key] = row.run
    return out


def _panels(runs):
    """(figure, [(axis, mixture key, run)]) with one panel per bidisperse mixture, rows Dr and
    columns Sr; (None, []) if there is none."""
    keys = [k for k in runs if k != (1.0, 0.0)]
    if not keys:
        return None, []
    drs = sorted({k[0] for k in keys})
    srs = sorted({k[1] for k in keys})
    fig, axes = plt.subplots(len(drs), len(srs), figsize=(3.2 * len(srs), 3.4 * len(drs)),
                             squeeze=False, sharey=True)
    return fig, [(axes[drs.index(k[0])][srs.index(k[1])], k, runs[k]) for k in keys]


def _panel_title(key, run, theta):
    """'Dr=.., Sr=..', with the slope when the mixture's run is not at ``theta`` (a mixture
    that stops there is shown at the lowest slope where it flows)."""
    th = run.attrs["theta"]
    return f"Dr={key[0]:g}, Sr={key[1]:g}" + ("" if abs(th - theta) < 1e-6 else f" (at {th:g} deg)")


def _finish(fig, panels, path, title):
    used = {id(ax) for ax, _, _ in panels}
    first = {}                  # the leftmost panel of each row carries the y label
    for ax, _, _ in panels:
        spec = ax.get_subplotspec()
        row, col = spec.rowspan.start, spec.colspan.start
        if row not in first or col < first[row][0]:
            first[row] = (col, ax)
    for _, ax in first.values():
        ax.set_ylabel(r"$y/d_s$")
        ax.tick_params(labelleft=True)
    for ax in fig.axes:
        if id(ax) not in used and not ax.lines and ax.get_subplotspec() is not None:
            ax.set_axis_off()       # a slot of the D_r x S_r grid without a steady result
            ax.text(0.5, 0.5, "no steady result yet", ha="center", va="center", color="0.5",
                    fontsize=8, transform=ax.transAxes)
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0, 1, 0.98))
    fig.savefig(path, dpi=110)
    plt.close(fig)


#: the paper's mixtures (Fig. 2a): rows D_r, columns S_r
FIG2A_DR = (2.0, 3.0, 4.0, 6.0, 8.0)
FIG2A_SR = (0.25, 0.5, 0.75)


def fig2a(runs, path, theta):
    """Pictures of the flowing layer (the paper's Figs. 1 and 2a): every disk of each mixture's
    final configuration (h5schema /final) drawn to scale, small grains grey, large orange, the
    bed black, in a grid of the paper's 15 mixtures (rows D_r, columns S_r); a disk crossing the
    periodic edge is drawn whole, split across both sides (lib.run.frames.periodic_images). A
    mixture without a result is a labelled empty panel. Returns the mixture keys drawn."""
    from matplotlib.collections import EllipseCollection
    from lib.run.frames import periodic_images
    drawn = [(dr, sr) for dr in FIG2A_DR for sr in FIG2A_SR
             if (dr, sr) in runs and runs[(dr, sr)].final is not None]
    if not drawn:
        return []
    tops = [float(np.max(runs[k].final.grains.pos[:, 1] + runs[k].final.grains.d / 2))
            for k in drawn]
    length = max(float(runs[k].attrs["L"]) for k in drawn)
    top = max(tops) + 0.5
    ratio = (top + 1.2) / length
    fig, axes = plt.subplots(len(FIG2A_DR), len(FIG2A_SR), squeeze=False,
                             figsize=(3.6 * len(FIG2A_SR), (3.6 * ratio + 0.45) * len(FIG2A_DR)))
    for i, dr in enumerate(FIG2A_DR):
        for j, sr in enumerate(FIG2A_SR):
            ax = axes[i, j]
            ax.set_xlim(0, length)
            ax.set_ylim(-1.2, top)
            ax.set_aspect("equal")
            ax.tick_params(labelsize=7)
            if (dr, sr) not in drawn:
                ax.set_title(f"Dr={dr:g}, Sr={sr:g}", fontsize=8)
                ax.text(0.5, 0.5, "no result", ha="center", va="center", color="0.5",
                        fontsize=8, transform=ax.transAxes)
                continue
            run = runs[(dr, sr)]
            fin, cell = run.final, float(run.attrs["L"])
            for x, y, d, face in ((fin.grains.pos[:, 0], fin.grains.pos[:, 1], fin.grains.d,
                                   np.where(fin.grains.large, "tab:orange", "0.65")),
                                  (fin.bed.x, np.full(len(fin.bed.x), -0.5), fin.bed.d,
                                   np.full(len(fin.bed.x), "k"))):
                idx, xs = periodic_images(x, d / 2, cell)
                ax.add_collection(EllipseCollection(
                    d[idx], d[idx], np.zeros(len(idx)), units="xy",
                    offsets=np.column_stack([xs, y[idx]]), offset_transform=ax.transData,
                    facecolors=face[idx], edgecolors="k", linewidths=0.2))
            ax.set_title(f"{_panel_title((dr, sr), run, theta)}, t = {run.attrs['t_reached']:.0f} t0",
                         fontsize=8)
            if j == 0:
                ax.set_ylabel(r"$y/d_s$", fontsize=8)
            if i == len(FIG2A_DR) - 1:
                ax.set_xlabel(r"$x/d_s$ (flow to the right)", fontsize=8)
    fig.suptitle(f"Fig. 2a: final configurations at theta={theta:g} deg (rows D_r, columns S_r)",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.99))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return drawn


def fig3b(pts, rows, path):
    """Fig. 3b: mu*(I_D) of every mixture with its fit of eq. (7), one panel per S_r (the
    mixtures coloured by D_r), each beside the quasi-monodisperse points and law (black).

    ``pts``: lib.study.laws.points' steady points [(key, kind, theta, I_D, I_D_err, mu,
    mu_err)]; ``rows``: their fits (lib.study.laws.fit_groups, the campaign's method)."""
    fits = {(r["Dr"], r["Sr"]): r for r in rows}
    mono = (1.0, 0.0)
    srs = sorted({p[0][1] for p in pts if p[0] != mono}) or [None]
    drs = sorted({p[0][0] for p in pts if p[0] != mono})
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    fig, axes = plt.subplots(1, len(srs), figsize=(3.6 * len(srs), 3.8), sharey=True,
                             squeeze=False)
    x_top = 1.1 * max(p[3] for p in pts)
    xs = np.linspace(0, x_top, 10)
    for ax, sr in zip(axes[0], srs):
        keys = [mono] + [(dr, sr) for dr in drs if sr is not None]
        for key in keys:
            sel = [p for p in pts if p[0] == key]
            if not sel:
                continue
            c = "k" if key == mono else colors[drs.index(key[0]) % len(colors)]
            x, xe, y, ye = (np.array([p[i] for p in sel], float) for i in (3, 4, 5, 6))
            name = "mono" if key == mono else f"Dr {key[0]:g}"
            fit = fits.get(key)
            label = name + (f": φ={fit['phi']:.3f}, b={fit['b']:.2f}" if fit else "")
            ax.errorbar(x, y, xerr=xe, yerr=ye, fmt="o" if key == mono else "s", ms=4,
                        color=c, mfc="none" if key == mono else c, label=label)
            if fit:
                ax.plot(xs, fit["phi"] + fit["b"] * xs, "-", color=c, lw=0.8)
        ax.set_xlim(0, x_top)
        ax.set_xlabel(r"$\langle I_\mathcal{D}\rangle$ (eq. 6)")
        ax.set_title(f"Sr = {sr:g}" if sr is not None else "quasi-monodisperse", fontsize=9)
        ax.legend(fontsize=6.5, loc="lower right")
    axes[0][0].set_ylabel(r"$\langle\mu^*\rangle=\langle\tau/P\rangle$")
    fig.suptitle(r"friction law $\mu^*=\phi+b\,I_\mathcal{D}$ (eq. 7), steady runs", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig_phi_b(fits, path):
    """phi and b of eq. (7) against D_r, one curve per S_r, with one-standard-error bars; the
    quasi-monodisperse law at D_r = 1 (dashed line)."""
    fig, (ax_phi, ax_b) = plt.subplots(1, 2, figsize=(8.0, 3.4))
    best = {(r["Dr"], r["Sr"]): r for r in fits if r["kind"] == frictionmethods.CAMPAIGN}
    mono = best.pop((1.0, 0.0), None)
    for sr in sorted({k[1] for k in best}):
        ks = sorted(k for k in best if k[1] == sr)
        dr = [k[0] for k in ks]
        for ax, q in ((ax_phi, "phi"), (ax_b, "b")):
            ax.errorbar(dr, [best[k][q] for k in ks], [best[k][q + "_err"] for k in ks],
                        marker="o", capsize=2, label=f"Sr={sr:g}")
    for ax, q in ((ax_phi, "phi"), (ax_b, "b")):
        if mono is not None:
            ax.axhline(mono[q], ls="--", color="k", lw=0.8, label="quasi-monodisperse")
        ax.set_xlabel(r"$D_r$")
        ax.set_ylabel(q)
        ax.set_xlim(0.5, 8.5)
    if best or mono is not None:
        ax_b.legend(fontsize=7)
    if not best:
        ax_phi.text(0.5, 0.5, "no mixture's law measured yet", transform=ax_phi.transAxes,
                    ha="center", fontsize=8)
    fig.suptitle("eq. (7): mu* = phi + b I_D per mixture", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig2b(runs, path, theta):
    mono = runs.get((1.0, 0.0))
    fig, panels = _panels(runs)
    for ax, key, run in panels:
        pr = run.profiles
        ax.plot(pr.vx, pr.y, "-", color="k")
        ax.fill_betweenx(pr.y, pr.vx - pr.vx_err, pr.vx + pr.vx_err, color="k", alpha=0.2)
        if mono is not None:
            ax.plot(mono.profiles.vx, mono.profiles.y, "o", mfc="none", color="k", ms=3)
        top = ax.twiny()
        top.plot(rheology.mean_diameter(pr.nu_s, pr.nu_l, key[0]), pr.y, color="0.6")
        top.set_xlim(0.5, key[0] + 0.5)
        top.set_xlabel(r"$\mathcal{D}$", color="0.5")
        top.set_title(_panel_title(key, run, theta), fontsize=9)   # above the twin's axis
        ax.set_xlabel(r"$V=v_x/\sqrt{gd_s}$")
    if panels:
        _finish(fig, panels, path, f"Fig. 2b: velocity profiles at theta={theta:g} deg "
                "(circles: quasi-monodisperse)")


def fig3a(runs, path, theta):
    mono = runs.get((1.0, 0.0))
    fig, panels = _panels(runs)
    def inside(pr, values):
        """``values`` per bin, NaN above the flow height (no pressure to divide by there)."""
        return np.where(pr.y <= rheology.flow_height(pr.edges, pr.nu)[0], values, np.nan)

    for ax, key, run in panels:
        pr = run.profiles
        loc = rheology.local_rheology(pr.y, pr.nu_s, pr.nu_l, pr.vx, pr.sigma, key[0])
        ax.plot(inside(pr, loc["I_D"]), pr.y, "-", color="k", label=r"$I_\mathcal{D}$")
        ax.plot(inside(pr, loc["I"]), pr.y, ":", color="tab:blue", label="$I$")
        if mono is not None:
            m = mono.profiles
            lm = rheology.local_rheology(m.y, m.nu_s, m.nu_l, m.vx, m.sigma, 1.0)
            ax.plot(inside(m, lm["I"]), m.y, "o", mfc="none", color="k", ms=3, label="mono")
        central = rheology.central_part(pr)[2]
        if central.any():
            ax.axhspan(pr.edges[:-1][central].min(), pr.edges[1:][central].max(),
                       color="tab:orange", alpha=0.1)
        ax.set_xlim(0, 0.3)
        ax.set_title(_panel_title(key, run, theta), fontsize=9)
        ax.set_xlabel("inertial number")
    if panels:
        panels[0][0].legend(fontsize=7)
        _finish(fig, panels, path, f"Fig. 3a: I_D(y) at theta={theta:g} deg "
                "(circles: quasi-monodisperse I)")


def fig_collapse(runs, path, theta):
    """Ratios to the quasi-monodisperse I at equal pressure against D, every central bin of
    every mixture at ``theta``; lines: I_D collapses (ratio 1) and I collapses (I_D ratio D)."""
    mono = runs.get((1.0, 0.0))
    keys = comparable([k for k in runs if k != (1.0, 0.0)], runs, theta)
    if mono is None or not keys:
        return
    m = mono.profiles
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    d_top = 1.0
    for n, key in enumerate(sorted(keys)):
        pr = runs[key].profiles
        d, r_id, r_i = rheology.ratios_to_mono(pr, key[0], m)
        c = rheology.collapse(pr, key[0], m)
        col = colors[n % len(colors)]
        ax.plot(d, r_id, "s", color=col, ms=4,
                label=f"Dr={key[0]:g}, Sr={key[1]:g}: " + r"$I_\mathcal{D}$" +
                f" (beta = {c.beta:.2f} ± {c.beta_err:.2f})")
        ax.plot(d, r_i, "o", mfc="none", color=col, ms=4, label="$I$")
        d_top = max(d_top, key[0])
    d = np.linspace(1, d_top, 50)
    ax.plot(d, np.ones_like(d), "k-", lw=0.8, label=r"$I_\mathcal{D}$ collapses (paper)")
    ax.plot(d, 1 / d, "k:", lw=0.8, label=r"then $I/I_{mono} = 1/\mathcal{D}$")
    ax.set_xscale("log")
    ax.set_yscale("log")
    for axis, ticks in ((ax.xaxis, [1, 1.5, 2, 3, 4, 6, 8]), (ax.yaxis, [0.1, 0.2, 0.3, 0.5, 0.7, 1, 1.5])):
        axis.set_major_locator(matplotlib.ticker.FixedLocator(ticks))
        axis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
        axis.set_minor_locator(matplotlib.ticker.NullLocator())
    ax.set_xlabel(r"$\mathcal{D}(y)$ (eq. 4), central part of each layer")
    ax.set_ylabel(r"ratio to the quasi-monodisperse $I$ at the same $P$")
    ax.set_title(f"Does I_D collapse? theta={theta:g} deg", fontsize=10)
    ax.legend(fontsize=6.5, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


class _Point:
    """A flow summary (lib.run.summary) read as I_D, I, mu with their ``_err``."""

    def __init__(self, s):
        self.I_D, self.I_D_err, self.I, self.I_err = s["I_D"], s["I_D_err"], s["I"], s["I_err"]
        self.mu, self.mu_err = s["mu_star"], s["mu_star_err"]


def table(runs, fits, path, theta, skipped=None):
    """Markdown: per mixture, phi and b, <I_D> at theta vs the monodisperse value, verdicts;
    mixtures without a steady flow at theta (``skipped``: {key: reason}) say so."""
    skipped = skipped or {}
    mono = runs.get((1.0, 0.0))
    # flow summaries with the honest errors of the error model (lib.run.summary, lib.physics.errors)
    fm = _Point(summary.of(mono)) if mono is not None else None
    lines = [f"# Paper comparison (theta = {theta:g} deg for the profiles)", "",
             "| Dr | Sr | phi | b | fit points | <I_D> at theta | <I> at theta | mono <I> "
             "| I_D / mono, I / mono (same P) | beta (D range) | mu* - mono law | "
             "D bottom -> top | verdict |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    mono_fit = next((r for r in fits if (r["Dr"], r["Sr"]) == (1.0, 0.0)
                     and r["kind"] == frictionmethods.CAMPAIGN), None)
    keys = sorted(set(runs) | {(r["Dr"], r["Sr"]) for r in fits} | set(skipped))
    for key in keys:
        # the campaign method's fit (lib.study.frictionmethods.CAMPAIGN)
        fit = next((r for r in fits if (r["Dr"], r["Sr"]) == key
                    and r["kind"] == frictionmethods.CAMPAIGN), None)
        phi = f"{fit['phi']:.3f} ± {fit['phi_err']:.3f}" if fit else "–"
        b = f"{fit['b']:.2f} ± {fit['b_err']:.2f}" if fit else "–"
        n = str(fit["n"]) if fit else "0"
        run = runs.get(key)
        verdict, idd, ii, ratios, beta, off, dd = [], "–", "–", "–", "–", "–", "–"
        if run is None and key in skipped:
            verdict.append(f"no steady flow at theta={theta:g} deg ({skipped[key]})")
        if run is not None:
            fp = _Point(summary.of(run))
            idd = f"{fp.I_D:.3f} ± {fp.I_D_err:.3f}"
            ii = f"{fp.I:.3f} ± {fp.I_err:.3f}"
            if mono is not None and key != (1.0, 0.0) and comparable([key], runs, theta):
                c = rheology.collapse(run.profiles, key[0], mono.profiles)
                c = dataclasses.replace(c, I_D_ratio_err=errors.honest_ratio_error(
                    c.I_D_ratio, c.I_D_ratio_err, "I_D", "I"), I_ratio_err=errors.honest_ratio_error(
                    c.I_ratio, c.I_ratio_err, "I", "I"))
                ratios = (f"{c.I_D_ratio:.2f} ± {c.I_D_ratio_err:.2f}, "
                          f"{c.I_ratio:.2f} ± {c.I_ratio_err:.2f}")
                beta = f"{c.beta:.2f} ± {c.beta_err:.2f} ({c.D_lo:.1f}-{c.D_hi:.1f})"
            if mono_fit is not None and key != (1.0, 0.0):
                d_mu, d_err = lawfit.offset(fp.mu, fp.mu_err, fp.I_D, fp.I_D_err, mono_fit)
                off = f"{d_mu:+.4f} ± {d_err:.4f}"
            pr = run.profiles
            d = rheology.mean_diameter(pr.nu_s, pr.nu_l, key[0])
            ok = np.isfinite(d) & (pr.nu > 0.4)
            if key != (1.0, 0.0) and ok.sum() > 2:
                dd = f"{d[ok][0]:.2f} -> {d[ok][-1]:.2f}"
                verdict.append("D rises" if d[ok][-1] > d[ok][0] + 0.5 * (key[0] - 1)
                               else "D does NOT rise from ~1 to ~Dr")
            if fm is not None and key != (1.0, 0.0) and comparable([key], runs, theta):
                z = (fp.I_D - fm.I) / np.hypot(fp.I_D_err, fm.I_err)
                verdict.append(f"I_D {'agrees with' if abs(z) < 2 else 'DIFFERS from'} mono "
                               f"({z:+.1f} sigma)")
                z = (fp.I - fm.I) / np.hypot(fp.I_err, fm.I_err)
                verdict.append(f"I {'agrees with' if abs(z) < 2 else 'differs from'} mono "
                               f"({z:+.1f} sigma)")
            mu_t = np.tan(np.radians(theta))
            verdict.append(f"mu*={fp.mu:.3f} vs tan(theta)={mu_t:.3f}")
        lines.append(f"| {key[0]:g} | {key[1]:g} | {phi} | {b} | {n} | {idd} | {ii} | "
                     f"{f'{fm.I:.3f} ± {fm.I_err:.3f}' if fm else '–'} | {ratios} | {beta} | "
                     f"{off} | {dd} | "
                     f"{'; '.join(verdict) or '–'} |")
    lines += ["", "Paper's claims checked: D(y) increases from ~1 near the bed to ~Dr at the top "
              "(Fig. 2b); I_D is flat in the mixed layer and equals the quasi-monodisperse I at the "
              "same slope (Fig. 3a); mu* ~ tan(theta) (eq. 3); mu* = phi + b I_D per mixture, with "
              "b decreasing for large Dr and Sr (Fig. 3b, eq. 7).", "",
              "Ratios: means over the central bins of I_D(y) and I(y) divided by the "
              "quasi-monodisperse I at the same pressure (lib.physics.rheology.collapse); beta: the "
              "length d_s D^beta whose inertial number collapses best (1: I_D, 0: d_s), fitted "
              "over the D range given; mu* - mono law: <mu*> minus phi + b <I_D> of the "
              "quasi-monodisperse steady fit (lib.physics.lawfit.offset) - at a fixed slope a "
              "mixture whose <I_D> is low by dI sits b dI above the law."]
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


def figures(cat, out, theta=params.THETA0):
    """Every figure and table of this module (the module's docstring) from the catalogue
    ``cat`` (lib.study.catalogue: each result read once) into the folder ``out``, the profiles'
    figures at ``theta`` (deg)."""
    os.makedirs(out, exist_ok=True)
    skipped = {}
    runs = steady_runs(cat, theta, skipped)
    fig2a(runs, os.path.join(out, "fig2a.png"), theta)
    fig2b(runs, os.path.join(out, "fig2b.png"), theta)
    fig3a(runs, os.path.join(out, "fig3a.png"), theta)
    fig_collapse(runs, os.path.join(out, "collapse.png"), theta)
    pts = friction_law.points_of(cat)
    fits = friction_law.fit_groups(pts)
    # friction_law.csv: one law per mixture, by the campaign's method; friction_methods.csv:
    # every method's fit (the comparison of docs/study.md)
    campaign = [r for r in fits if r["kind"] == frictionmethods.CAMPAIGN]
    for name, rows in (("friction_law.csv", campaign), ("friction_methods.csv", fits)):
        csvtable.write(os.path.join(out, name), rows, friction_law.FIELDS)
    law_pts = [p for p in pts if p[1] == frictionmethods.CAMPAIGN]
    if law_pts:                         # Fig. 3b: every mixture's law by the campaign's method
        fig3b(law_pts, campaign, os.path.join(out, "fig3b.png"))
    friction_law.plot_methods(pts, fits, os.path.join(out, "methods.png"))
    fig_phi_b(fits, os.path.join(out, "phi_b.png"))
    table(runs, fits, os.path.join(out, "paper_table.md"), theta, skipped)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dirs", nargs="+", help="directories (or files) with .h5 results")
    ap.add_argument("--out", required=True)
    ap.add_argument("--theta", type=float, default=params.THETA0, help="slope of Figs. 2b and 3a (deg)")
    a = ap.parse_args(argv)
    cat, skipped, bad = catalogue.of_files(find_files(a.dirs))
    for path, why in skipped:
        print(f"skip {path}: {why}", file=sys.stderr)
    for err in bad:
        print(inputs.report("paper_figures.py", err), file=sys.stderr)
    figures(cat, a.out, a.theta)
    print(f"figures and table in {a.out}")
    if bad:
        print(f"paper_figures.py: {len(bad)} file(s) could not be read: "
              f"{', '.join(err.path for err in bad)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
