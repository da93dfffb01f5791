"""Every number and figure of docs/study.md (and the replica table of docs/benchmark.md), made
from the committed results by one command: this page's tables here, the replica tables in
analysis/replica_tables.py, the friction-law methods in analysis/method_tables.py, the
markdown helpers in analysis/markdown.py.

    python3 analysis/study_docs.py [RESULTS ...] [--check]

RESULTS: folders of committed results (default campaigns/results/paper). Writes the figures,
friction_law.csv and paper_table.md of analysis/paper_figures.py into docs/study/, and
replaces the generated blocks of docs/study.md and docs/benchmark.md, each between
``<!-- generated:NAME -->`` and ``<!-- /generated:NAME -->``. With --check nothing is
written: it exits 1 naming every block (and docs/study/friction_law.csv) that differs from what
the results give, or any decimal number written by hand outside a generated block of
docs/study.md, so that no number in the study can drift from its data.
"""
import argparse
import dataclasses
import math
import os
import re
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from analysis import friction_law, locality_tables, method_tables, paper_figures, replica_tables  # noqa: E402
from analysis.markdown import fill, hand_numbers, pm  # noqa: E402
import numpy as np  # noqa: E402

from lib.physics import claims, errors, params, rheology  # noqa: E402
from lib.run import runfiles, summary  # noqa: E402
from lib.study import catalogue, cost, csvtable, frictionmethods, laws, replicas  # noqa: E402
from lib.campaigns import batch  # noqa: E402

STUDY = os.path.join(ROOT, "docs", "study.md")
BENCHMARK = os.path.join(ROOT, "docs", "benchmark.md")
CLUSTER = os.path.join(ROOT, "docs", "cluster.md")
PAPER_TABLE = os.path.join(ROOT, "campaigns", "paper.table")
FIGDIR = os.path.join(ROOT, "docs", "study")
DEFAULT_RESULTS = [os.path.join(ROOT, "campaigns", "results", "paper")]
PAPER_L = params.defaults()["L"]        #: d_s, the paper's cell length (period 50 d_s)
#: the runs in a longer cell (campaigns/cell.table): compared with the paper's, not mixed in
CELL_RESULTS = os.path.join(ROOT, "campaigns", "results", "cell")
#: the law across heights, with the consistent fields (campaigns/heights.table)
HEIGHTS_RESULTS = os.path.join(ROOT, "campaigns", "results", "heights")
#: the paper's mixtures (section 2): D_r x S_r
PAPER_DR, PAPER_SR = (2, 3, 4, 6, 8), (0.25, 0.5, 0.75)
THETA = params.THETA0        #: deg, the slope of the profiles and Figs. 2b, 3a
#: the budget for the whole paper (the mixtures' profiles and every law), core-hours
PAPER_TARGET_CORE_HOURS = 6.0
#: the cost table's parts that are the paper itself (not comparisons, replicas, other starts)
PAPER_PARTS = ("profiles", "friction laws")


def load(dirs):
    """The chute runs' entries (lib.study.catalogue.Entry) of the results folders ``dirs``, in
    file-name order, each file read once."""
    return catalogue.read(*dirs).runs()


def _start(e):
    """How the run of the catalogue entry ``e`` started, by its role (lib.study.catalogue): its
    deposit, 'continued' (a profile run continued), 'extended' (a point averaged longer), or
    the steady state of another slope it was started from (a friction-law run; 'continued,
    from 17°' for one continued at its slope, lib.study.frictionmethods.continuation)."""
    a = e.attrs
    if not a.get("init"):
        return "graded" if a.get("graded") else ("layered" if a.get("layered") else "random")
    if e.role == "extension":
        return "extended"
    if e.role == "continued":
        return "continued"
    if e.role == "law-continued":
        return f"continued, from {runfiles.deposit_theta(a):g}°"
    th = float(a.get("init_theta", math.nan))
    return f"from {th:g}°" if math.isfinite(th) else "from a steady state"


def mixtures_table(cat, fits):
    """Markdown: per mixture of the paper at THETA (and the quasi-monodisperse layer) of the
    catalogue ``cat``, its row (lib.study.catalogue.Catalogue.profile_row): state, flow
    summary, fit and cost; missing ones say so."""
    by_key = {k: row for k in cat.mixtures() for row in [cat.profile_row(k, THETA)]
              if row is not None}
    fit_of = {(r["Dr"], r["Sr"]): r for r in fits if r["kind"] == frictionmethods.CAMPAIGN}
    lines = ["| Dr | Sr | start | state | steady from / end (t0) | ⟨I_𝒟⟩ | ⟨I⟩ | ⟨μ*⟩ | central 𝒟 "
             "| ν | H | surface v_x | basal slip | large grains' y | φ | b | cost (core-min) |",
             "|" + "---|" * 17]
    keys = [(1.0, 0.0)] + [(float(d), s) for d in PAPER_DR for s in PAPER_SR]
    total = 0.0
    for key in keys:
        row = by_key.get(key)
        label = ("1", "0") if key == (1.0, 0.0) else (f"{key[0]:g}", f"{key[1]:g}")
        if row is None:
            lines.append(f"| {label[0]} | {label[1]} | – | not yet run |" + " – |" * 13)
            continue
        a, s = row.attrs, summary.of(row.run)
        fit = fit_of.get(key)
        minutes = a["wall_time"] / 60
        total += minutes
        ts = a.get("t_steady", math.nan)
        slope = "" if abs(a["theta"] - THETA) < 1e-6 else f", at {a['theta']:g}°"
        lines.append(
            f"| {label[0]} | {label[1]} | {_start(row)}{slope} | {a['steady']} | "
            f"{'–' if not math.isfinite(ts) else f'{ts:.0f}'} / {a['t_reached']:.0f} | "
            f"{pm(s['I_D'], s['I_D_err'])} | {pm(s['I'], s['I_err'])} | "
            f"{pm(s['mu_star'], s['mu_star_err'])} | {pm(s['D_central'], s['D_central_err'])} | "
            f"{pm(s['nu_bulk'], s['nu_bulk_err'])} | {s['H_measured']:.1f} | "
            f"{pm(s['vx_surface'], s['vx_surface_err'])} | {pm(s['vx_slip'], s['vx_slip_err'])} | "
            f"{pm(s['y_large'], s['y_large_err'])} | "
            f"{pm(fit['phi'], fit['phi_err']) if fit else '–'} | "
            f"{pm(fit['b'], fit['b_err']) if fit else '–'} | {minutes:.0f} |")
    have = sum(1 for k in keys[1:] if k in by_key)
    lines += ["", f"{have} of the paper's 15 mixtures and "
              f"{'the' if (1.0, 0.0) in by_key else 'no'} quasi-monodisperse layer at θ = "
              f"{THETA:g}° are in the results; their runs cost {total / 60:.2f} core-hours "
              f"(wall time of single-threaded jobs, `wall_time`, two jobs on two cores)."]
    return "\n".join(lines)


def _steady_mixture_from_deposit(e):
    """True for the catalogue entry ``e`` of a measured steady flow of a bidisperse mixture at
    THETA from a deposit (role profile or replica, not a run from another's state): what the
    starts and the halves checks compare."""
    return (e.mixture[1] > 0 and e.role in ("profile", "replica")
            and abs(e.theta - THETA) < 1e-6 and e.steady)


def two_starts(runs):
    """{(mixture key, other start): (z of <I_D>, of central D, of y_large)}: every steady run
    (catalogue entries ``runs``) at THETA from another deposit than the campaign's
    (lib.study.catalogue.Entry.own_start) against the campaign's run of the same mixture and
    seed, in combined honest errors."""
    own, other = {}, []
    for e in runs:
        if not _steady_mixture_from_deposit(e):
            continue
        key = (e.mixture, e.seed)
        if not e.own_start:
            other.append((key, _start(e), e.run))
        else:
            own[key] = e.run
    out = {}
    for key, start, run in other:
        if key in own:
            s1, s2 = summary.of(run), summary.of(own[key])
            out[(key[0], start)] = tuple((s1[q] - s2[q]) / math.hypot(s1[q + "_err"], s2[q + "_err"])
                                         for q in ("I_D", "D_central", "y_large"))
    return out


def claims_table(by_key, fits=None, all_runs=None):
    """Markdown: the paper's claims (section 4), each with its measure per mixture; ``fits``:
    the friction-law fits (lib.study.laws.fit_groups) for claim (viii), ``all_runs`` the
    chute runs' catalogue entries for claim (ix) (other starts)."""
    mono = by_key.get((1.0, 0.0))
    bi = {k: r for k, r in sorted(by_key.items()) if k != (1.0, 0.0)}
    name = lambda k: params.mixture_name(*k)  # noqa: E731
    rows = []

    def row(claim, measure, cells, verdicts):
        held = [name(k) for k, v in verdicts.items() if v]
        failed = [name(k) for k, v in verdicts.items() if not v]
        verdict = ("confirmed" if held and not failed else "refuted" if failed and not held
                   else "partly" if held else "not measured")
        rows.append(f"| {claim} | {measure} | {'; '.join(cells) or '–'} | {verdict}"
                    f"{': fails for ' + ', '.join(failed) if failed and held else ''} |")

    lay = {k: claims.layers(r.profiles, k[0]) for k, r in bi.items()}
    row("(i) three layers: small at the bed, mixed, large at the surface",
        f"layer thickness (d_s) small / mixed / large, large share c = ν_l/ν < {claims.PURE:g} "
        f"or > {1 - claims.PURE:g}",
        [f"{name(k)}: {v.small:.0f} / {v.mixed:.0f} / {v.large:.0f}" for k, v in lay.items()],
        {k: v.three_layers for k, v in lay.items()})
    row("(ii) 𝒟 rises from 1 at the bed to D_r at the top", "𝒟 of the lowest and highest dense bins",
        [f"{name(k)}: {v.D_bed:.2f} → {v.D_top:.2f}" for k, v in lay.items()],
        {k: abs(v.D_bed - 1) < 0.25 and v.D_top > 0.75 * k[0] for k, v in lay.items()})
    nus = {k: summary.of(r) for k, r in by_key.items()}
    row("(iii) ν ≈ 0.8, nearly independent of composition", "ν over the central part",
        [f"{'mono' if k == (1.0, 0.0) else name(k)}: {pm(s['nu_bulk'], s['nu_bulk_err'])}"
         for k, s in nus.items()],
        {k: abs(s["nu_bulk"] - 0.8) < 0.03 for k, s in nus.items() if k != (1.0, 0.0)})
    wb = {k: claims.weight_balance(r.profiles, r.attrs["theta"]) for k, r in by_key.items()}
    row("(iv) P and τ follow the weight (eq. 3)", "largest |P/P_weight − 1| over the central "
        "part; Στ/ΣP against tan θ",
        [f"{'mono' if k == (1.0, 0.0) else name(k)}: {v[0]:.3f}; {v[1]:.4f} vs {v[2]:.4f}"
         for k, v in wb.items()],
        {k: v[0] < 0.05 and abs(v[1] / v[2] - 1) < 0.02 for k, v in wb.items() if k != (1.0, 0.0)})
    sh = {k: claims.shear_ratio(r.profiles, k[0]) for k, r in bi.items()}
    row("(v) the shear rate is lower in the large-grain layer, by about D_r (Bagnold)",
        "(γ̇/√P) small layer over large layer; D_r; the layers' 𝒟 ratio",
        [f"{name(k)}: {v[0]:.2f}; {k[0]:g}; {v[1]:.2f}" for k, v in sh.items() if math.isfinite(v[0])],
        {k: abs(v[0] / k[0] - 1) < 0.3 for k, v in sh.items() if math.isfinite(v[0])})
    bs = {k: claims.basal_shear(r.profiles) for k, r in by_key.items()}
    mono_bs = bs.get((1.0, 0.0))
    row("(vi) S_r ≥ ¾ and D_r ≥ 4: strong rise of γ̇ near the bed (sliding)",
        "γ̇ in the lowest 3 d_s over γ̇ of the central part, and over the same ratio of the "
        "quasi-monodisperse layer (strong: more than twice)",
        [f"{'mono' if k == (1.0, 0.0) else name(k)}: {v:.2f}"
         + (f", {v / mono_bs:.2f}" if mono_bs and k != (1.0, 0.0) else "") for k, v in bs.items()],
        {k: (v / mono_bs > 2) == (k[1] >= 0.75 and k[0] >= 4) for k, v in bs.items()
         if k != (1.0, 0.0) and mono_bs})
    if mono is not None:
        col = {}
        for k in paper_figures.comparable(list(bi), bi, mono.attrs["theta"]):
            r = bi[k]                       # ratio errors through the error model (lib.physics.errors)
            c = rheology.collapse(r.profiles, k[0], mono.profiles)
            col[k] = dataclasses.replace(
                c, I_D_ratio_err=errors.honest_ratio_error(c.I_D_ratio, c.I_D_ratio_err, "I_D", "I"),
                I_ratio_err=errors.honest_ratio_error(c.I_ratio, c.I_ratio_err, "I", "I"))
        row("(vii) I_𝒟 collapses on the quasi-monodisperse I where I does not",
            "I_𝒟/I_mono and I/I_mono at equal pressure (central part), β of d_s 𝒟^β",
            [f"{name(k)}: {pm(c.I_D_ratio, c.I_D_ratio_err, 2)}, {pm(c.I_ratio, c.I_ratio_err, 2)}, "
             f"β = {pm(c.beta, c.beta_err, 2)}" for k, c in col.items()],
            {k: abs(c.I_D_ratio - 1) <= max(2 * c.I_D_ratio_err, 0.15) and
             abs(c.I_D_ratio - 1) < abs(c.I_ratio - 1) for k, c in col.items()})
    else:
        row("(vii) I_𝒟 collapses on the quasi-monodisperse I where I does not",
            "needs the quasi-monodisperse layer at the same slope", [], {})
    laws = {(f["Dr"], f["Sr"]): f for f in (fits or []) if f["kind"] == frictionmethods.CAMPAIGN}
    mono_law = laws.pop((1.0, 0.0), None)
    if mono_law is not None:
        zs = {k: claims.law_difference(f, mono_law) for k, f in sorted(laws.items())}
        row("(viii) φ and b depend on the mixture",
            f"φ, b of eq. (7) per mixture (method {frictionmethods.CAMPAIGN}) against the "
            f"quasi-monodisperse φ = {pm(mono_law['phi'], mono_law['phi_err'])}, b = "
            f"{pm(mono_law['b'], mono_law['b_err'])}: differences in combined σ (differs: "
            f"either beyond 2σ)",
            [f"{name(k)}: φ {pm(laws[k]['phi'], laws[k]['phi_err'])} ({z[0]:+.1f}σ), "
             f"b {pm(laws[k]['b'], laws[k]['b_err'])} ({z[1]:+.1f}σ)" for k, z in zs.items()],
            {k: max(abs(z[0]), abs(z[1])) > 2 for k, z in zs.items()})
    else:
        row("(viii) φ and b depend on the mixture", "needs the quasi-monodisperse law", [], {})
    trend = claims.b_trend(list(laws.values()))
    if trend is None:
        rows.append(f"| (viii) b decreases for large D_r and S_r | plane b = c0 + c_Dr D_r + "
                    f"c_Sr S_r through the mixtures' b | {len(laws)} mixture law(s): need 4 "
                    f"over two D_r and two S_r | not measured |")
    else:
        (c_dr, e_dr), (c_sr, e_sr) = trend
        signs = [c / e for c, e in trend]
        verdict = ("confirmed" if all(z < -2 for z in signs) else
                   "refuted" if any(z > 2 for z in signs) else
                   "partly" if any(z < -2 for z in signs) else "not significant")
        rows.append(f"| (viii) b decreases for large D_r and S_r | plane b = c0 + c_Dr D_r + "
                    f"c_Sr S_r through the mixtures' b (weighted) | {len(laws)} mixtures: c_Dr = "
                    f"{pm(c_dr, e_dr)}, c_Sr = {pm(c_sr, e_sr)} | {verdict} |")
    starts = two_starts(all_runs or [])
    row("(ix) the segregated state does not depend on the initial configuration",
        f"each other start of a mixture (same seed, θ = {THETA:g}°) against the campaign's graded "
        "start: differences in combined honest σ of ⟨I_𝒟⟩, central 𝒟, the large grains' y "
        "(the same state: all within 2σ)",
        [f"{name(k)} {st}: " + ", ".join(f"{z:+.1f}σ" for z in zs) for (k, st), zs in starts.items()],
        {k: bool(np.nanmax(np.abs(zs)) < 2) for (k, st), zs in starts.items()})
    return "\n".join(["| claim | measure | per mixture | verdict |", "|---|---|---|---|"] + rows)


#: quantities of the halves check (few large grains): the flow's level, the large grains'
#: height (the slowest to settle with few of them) and the mean velocity
HALVES = ("I_D", "y_large", "vx_mean")


def halves_table(runs):
    """Markdown: are a single run's errors honest with few large grains? Each steady mixture
    run at THETA (every seed) cut into the two halves of its averaging window (lib.study.benchmark.sub_window,
    as benchmarks/averaging.py does), the halves' difference in their combined stated errors
    (the within-run errors, before the seed-to-seed floor): z ~ N(0, 1) if the errors hold.
    Pooled chi2/dof per group: D_r >= 6 (the paper's new ground: 6 to 31 large grains) and
    the others."""
    from lib.study import benchmark
    lines = ["| mixture | large grains | window (t0) | " + " | ".join(
        f"z({q})" for q in HALVES) + " |", "|" + "---|" * (3 + len(HALVES))]
    pooled = {}
    for e in runs:
        run, a = e.run, e.attrs
        if not _steady_mixture_from_deposit(e):
            continue
        n = len(run.profiles.blocks["nu"])
        half = n // 2
        if half < 2:
            continue
        s1, s2 = (summary.flow_summary(benchmark.sub_window(run, first, half), honest=False)
                  for first in (0, n - half))
        z = {q: (s1[q] - s2[q]) / math.hypot(s1[q + "_err"], s2[q + "_err"]) for q in HALVES}
        group = "D_r ≥ 6" if a["Dr"] >= 6 else "D_r ≤ 4"
        for q in HALVES:
            if math.isfinite(z[q]):
                pooled.setdefault((group, q), []).append(z[q])
        n_l = a.get("N_l", math.nan)
        lines.append(f"| {params.mixture_name(a['Dr'], a['Sr'])} seed {a['seed']} | "
                     f"{'–' if not math.isfinite(n_l) else int(n_l)} | "
                     f"{s1['t_from']:.0f}–{s2['t_to']:.0f} | "
                     + " | ".join(f"{z[q]:+.1f}" for q in HALVES) + " |")
    if not pooled:
        return f"No steady mixture run at {THETA:g}° yet."
    lines += ["", "| group | quantity | runs | Σz²/n | 95 % upper bound |", "|---|---|---|---|---|"]
    for (group, q), zs in sorted(pooled.items()):
        n = len(zs)
        lines.append(f"| {group} | {q} | {n} | {np.mean(np.square(zs)):.2f} | "
                     f"{replicas.sps.chi2.ppf(0.975, n) / n:.2f} |")
    return "\n".join(lines)


#: the flow-summary quantities a law's points are made of (lib.study.laws.points)
POINT_QUANTITIES = ("I_D", "mu_star")


def extensions_table(runs):
    """Markdown: each law point and its extension (role 'extension' of the catalogue entries
    ``runs``, lib.study.catalogue: the same flow
    averaged longer, a window after the point's), their ⟨I_𝒟⟩ and ⟨μ*⟩ with the errors the
    fit takes (lib.run.summary.of) and their difference in those combined errors: z ~ N(0, 1) if
    the error bars hold from one window of a flow to the next; pooled Σz²/n with its 95 %
    upper bound."""
    by_name = {os.path.basename(e.path): e for e in runs}
    lines = ["| mixture | slope (deg) | windows (t0): point, extension | ⟨I_𝒟⟩: point, extension "
             "| z(I_D) | ⟨μ*⟩: point, extension | z(μ*) |", "|" + "---|" * 7]
    pooled = {q: [] for q in POINT_QUANTITIES}
    for e in runs:
        run, a = e.run, e.attrs
        point = by_name.get(e.start)
        if e.role != "extension" or point is None:
            continue
        if not (e.steady and point.steady):
            lines.append(f"| {params.mixture_name(a['Dr'], a['Sr'])} | {a['theta']:g} | – | "
                         f"extension {a['steady']} | – | – | – |")
            continue
        s0, s1 = summary.of(point.run), summary.of(run)
        z = {q: (s1[q] - s0[q]) / math.hypot(s0[q + "_err"], s1[q + "_err"])
             for q in POINT_QUANTITIES}
        for q in POINT_QUANTITIES:
            if math.isfinite(z[q]):
                pooled[q].append(z[q])
        p0 = point.attrs
        lines.append(f"| {params.mixture_name(a['Dr'], a['Sr'])} | {a['theta']:g} | "
                     f"{p0['t_reached'] - p0['t_avg_from']:.0f}, "
                     f"{a['t_reached'] - a['t_avg_from']:.0f} | "
                     f"{pm(s0['I_D'], s0['I_D_err'])}, {pm(s1['I_D'], s1['I_D_err'])} | "
                     f"{z['I_D']:+.1f} | {pm(s0['mu_star'], s0['mu_star_err'])}, "
                     f"{pm(s1['mu_star'], s1['mu_star_err'])} | {z['mu_star']:+.1f} |")
    if len(lines) == 2:
        return "No law point extended yet."
    lines += ["", "| quantity | pairs | Σz²/n | 95 % upper bound | mean z (a drift between the "
              "windows) |", "|---|---|---|---|---|"]
    for q, zs in pooled.items():
        if zs:
            n = len(zs)
            drift = (pm(float(np.mean(zs)), float(np.std(zs, ddof=1) / math.sqrt(n)))
                     if n > 1 else "–")
            lines.append(f"| {q} | {n} | {np.mean(np.square(zs)):.2f} | "
                         f"{replicas.sps.chi2.ppf(0.975, n) / n:.2f} | {drift} |")
    return "\n".join(lines)


def relaxation_table(runs):
    """Markdown: does a law run's average hold the end of its relaxation? Every steady law run
    that the detector started from a steady neighbour (the roles 'law' and 'below' of the
    catalogue entries ``runs``, lib.study.catalogue: up from a gentler slope or down from a
    steeper one; not extensions, which average whole), its first averaging block's <I_D> against the mean of its other blocks
    (lib.physics.rheology.block_points), and what that block moves the point's mean by (the first
    block's share, 1 / nBlocks, of that difference), pooled over the runs as mean ± standard
    error, beside the points' median relative error (lib.run.summary.of, what the fit takes).
    A run written before ``init_theta`` was recorded takes the slope of its start result."""
    by_name = {os.path.basename(e.path): e for e in runs}
    groups = {"up from a gentler slope": [], "down from a steeper slope": []}
    for e in runs:
        run, a = e.run, e.attrs
        start = by_name.get(e.start)
        from_theta = float(a.get("init_theta", start.theta if start is not None else math.nan))
        if not e.steady or e.role not in ("law", "below") or not int(a.get("detectSteady", 1)):
            continue
        group = ("up from a gentler slope" if from_theta < e.theta - 1e-6 else
                 "down from a steeper slope" if from_theta > e.theta + 1e-6 else None)
        per = rheology.block_points(run.profiles, a["Dr"]) if group else None
        if per is None or len(per["I_D"]) < 4:
            continue
        i_d = per["I_D"]
        first = i_d[0] / np.mean(i_d[1:]) - 1
        s = summary.of(run)
        groups[group].append((first, first / len(i_d), s["I_D_err"] / s["I_D"],
                              a["t_steady"], (a["t_reached"] - a["t_avg_from"]) / len(i_d)))
    lines = ["| law runs | runs | steady from (t0 after the start, median) | block (t0, median) "
             "| first block's ⟨I_𝒟⟩ against the others (%) | the point's mean moved by it (%) "
             "| points' error (%, median) | the move in points' errors |", "|" + "---|" * 8]
    for name, rows in groups.items():
        if not rows:
            continue
        g = np.array(rows, float)
        m, se = g.mean(axis=0), (g.std(axis=0, ddof=1) / np.sqrt(len(g)) if len(g) > 1
                                 else np.full(g.shape[1], np.nan))
        lines.append(f"| {name} | {len(g)} | {np.median(g[:, 3]):.0f} | {np.median(g[:, 4]):.0f} "
                     f"| {pm(100 * m[0], 100 * se[0])} | {pm(100 * m[1], 100 * se[1])} "
                     f"| {100 * np.median(g[:, 2]):.1f} | {m[1] / np.median(g[:, 2]):+.2f} |")
    return "\n".join(lines) if len(lines) > 2 else "No law run from a steady neighbour yet."


UNSTEADY_WINDOW = 200.0     #: t0, the windows of unsteady_table (the detector's default window)


def unsteady_table(runs):
    """Markdown: each complete run that is not steady by its cap (a profile run, its
    continuation, a friction-law run, a run in a longer cell), with the mean velocity and the
    large grains' height (lib.run.h5schema.TIMESERIES vx_mean, y_large) over successive windows
    of UNSTEADY_WINDOW t0: what the detector saw; and what its continuation at its slope
    (``init=`` it: the roles 'continued', 'law-continued' and 'extension' of the catalogue
    entries ``runs``, lib.study.catalogue) found: its state, steady from / end (t0) and ⟨I_𝒟⟩,
    or '–' if it has none."""
    continued = {e.start: e.run for e in runs
                 if e.role in ("continued", "law-continued", "extension")}
    lines = []
    for e in runs:
        run, path = e.run, e.path
        a, ts = run.attrs, run.timeseries
        if a["status"] != "complete" or a["steady"] != "not steady":
            continue
        t = ts["t"]
        edges = UNSTEADY_WINDOW * np.arange(int(round(a["t_reached"] / UNSTEADY_WINDOW)) + 1)
        cells = {"v_x": [], "y_large": []}
        for t0, t1 in zip(edges[:-1], edges[1:]):
            sel = (t >= t0) & (t < t1)
            for name, q, fmt in (("v_x", "vx_mean", ".2f"), ("y_large", "y_large", ".1f")):
                cells[name].append(f"{np.mean(ts[q][sel]):{fmt}}" if sel.any() else "–")
        cont = continued.get(os.path.basename(path))
        then = "–"
        if cont is not None:
            c, fs = cont.attrs, summary.of(cont)
            then = (f"{c['steady']}, {c.get('t_steady', math.nan):.0f} / {c['t_reached']:.0f}, "
                    f"{pm(fs['I_D'], fs['I_D_err'])}" if c["status"] == "complete" else c["status"])
        if not lines:
            lines = [f"| run | windows of {UNSTEADY_WINDOW:g} t0 from t = 0 | mean v_x (√(g d_s)) "
                     f"| large grains' y (d_s) | continued at its slope: state, steady from / "
                     f"end (t0), ⟨I_𝒟⟩ |", "|---|---|---|---|---|"]
        cell = f", L = {a['L']:g}" if a["L"] != PAPER_L else ""
        lines.append(f"| {params.mixture_name(a['Dr'], a['Sr'])} seed {a['seed']} at "
                     f"{a['theta']:g}° ({_start(e)}{cell}, {a['t_reached']:.0f} t0) | "
                     f"{len(edges) - 1} | {', '.join(cells['v_x'])} | "
                     f"{', '.join(cells['y_large'])} | {then} |")
    return "\n".join(lines) if lines else "Every complete run is steady."


def cell_table(cell_runs, steady):
    """Markdown: each run in a longer cell (``cell_runs``: catalogue entries, campaigns/cell.table)
    beside its mixture's profile run of the paper's cell (``steady`` {mixture key: Run},
    paper_figures.steady_runs): large grains, state, the layers of claims (i) and (ii)
    (lib.physics.claims.layers) and the flow summary; the last column is the longer cell's difference
    from the paper's in combined honest σ (⟨I_𝒟⟩, central 𝒟, large grains' y)."""
    if not cell_runs:
        return "No run in a longer cell yet."
    lines = ["| mixture | L (d_s) | large grains | state | steady from / end (t0) | layers small "
             "/ mixed / large (d_s) | three layers | 𝒟 bed → top | ⟨I_𝒟⟩ | central 𝒟 | "
             "large grains' y | z against L = 50 |", "|" + "---|" * 12]
    for e in sorted(cell_runs, key=lambda e: (e.mixture, e.L)):
        run, key = e.run, e.mixture
        ref = steady.get(key)               # a profile run, a measured steady flow
        for r, usable in ([(ref, True)] if ref is not None else []) + [(run, e.steady)]:
            a, s = r.attrs, summary.of(r)
            lay = claims.layers(r.profiles, key[0]) if r.profiles is not None else None
            ts = a.get("t_steady", math.nan)
            z = "–"
            if r is run and ref is not None and usable:
                s0 = summary.of(ref)
                z = ", ".join(f"{(s[q] - s0[q]) / math.hypot(s[q + '_err'], s0[q + '_err']):+.1f}σ"
                              for q in ("I_D", "D_central", "y_large"))
            n_l = a.get("N_l", math.nan)
            lines.append(
                f"| {params.mixture_name(*key)} | {a['L']:g} | "
                f"{'–' if not math.isfinite(n_l) else int(n_l)} | {a['steady']} | "
                f"{'–' if not math.isfinite(ts) else f'{ts:.0f}'} / {a['t_reached']:.0f} | "
                + (f"{lay.small:.0f} / {lay.mixed:.0f} / {lay.large:.0f} | "
                   f"{'yes' if lay.three_layers else 'no'} | {lay.D_bed:.2f} → {lay.D_top:.2f} | "
                   if lay else "– | – | – | ")
                + f"{pm(s['I_D'], s['I_D_err'])} | {pm(s['D_central'], s['D_central_err'])} | "
                f"{pm(s['y_large'], s['y_large_err'])} | {z} |")
    return "\n".join(lines)


def cost_table(cat, cell_runs=()):
    """Markdown: the measured cost of the committed results of the catalogue ``cat`` and of the
    runs in a longer cell ``cell_runs`` (catalogue entries), by what they are for (their role,
    lib.study.catalogue): the wall time (``wall_time``, s) of each single-threaded job, summed
    in core-hours. A scene's campaign run is its row (Catalogue.profile_row) with the runs
    that row continues; the other runs from a deposit are replicas or other starts."""
    parts, work = {}, {}
    for e in cat.ramps():
        part = f"friction-law comparison: method {frictionmethods.method_of('ramp', e.attrs) or '?'} ramps"
        parts.setdefault(part, []).append(float(e.attrs.get("wall_time", math.nan)))
    runs = cat.runs() + list(cell_runs)
    campaign = {c.name for e in runs if e.role in ("profile", "replica", "continued")
                and e.own_start for row in [cat.profile_row(e.mixture, e.theta)]
                if row is not None for c in cat.chain(row)}
    for e in runs:
        a = e.attrs
        if e.L != PAPER_L:
            part = f"cell length: the mixtures with fewest large grains in L = {e.L:g}"
        elif e.role in ("extension", "below"):
            part = ("friction laws: to the targets, runs below the start and extensions "
                    "(campaigns/friction --to-targets)")
        elif e.role in ("law", "law-continued"):
            part = f"friction laws: method c steady runs from a {THETA:g}° state"
        elif e.role in ("profile", "replica") and not e.own_start:
            part = "claim (ix): other starts of a mixture (campaigns/starts.table)"
        elif e.name in campaign:
            part = "profiles: each scene's campaign run"
        else:
            part = "replicas: further seeds of a scene (docs/benchmark.md)"
        parts.setdefault(part, []).append(float(a.get("wall_time", math.nan)))
        if math.isfinite(e.t_reached):      # machine-independent work, at the unloaded rate
            work.setdefault(part, []).append(cost.work_seconds(a, cost.RATE))
    if not parts:
        return "No results yet."
    lines = ["| part | results | core-hours |", "|---|---|---|"]
    for part in sorted(parts):
        lines.append(f"| {part} | {len(parts[part])} | {np.nansum(parts[part]) / 3600:.2f} |")
    total = sum(np.nansum(v) for v in parts.values()) / 3600
    lines.append(f"| **all** | {sum(len(v) for v in parts.values())} | **{total:.2f}** |")
    paper = [p for p in parts if p.startswith(PAPER_PARTS)]
    if paper:
        wall = sum(np.nansum(parts[p]) for p in paper) / 3600
        done = sum(np.sum(work.get(p, [])) for p in paper) / 3600
        names = " and ".join(f"*{p}*" for p in PAPER_PARTS)
        lines += ["", f"The paper itself (the parts {names}: "
                      f"{sum(len(parts[p]) for p in paper)} results) cost {wall:.2f} core-hours of "
                      f"wall time, {done:.2f} core-hours of work (each run's particle-steps at the "
                      f"unloaded rate, as `lib.study.cost.job_cost` counts them to the time it reached): "
                      f"{done / PAPER_TARGET_CORE_HOURS:.1f} times the budget of "
                      f"{PAPER_TARGET_CORE_HOURS:g} core-hours."]
    # how far the cost model of --until and campaigns/estimate is from these jobs' wall time
    ratio = [float(e.attrs["wall_time"]) / cost.job_cost(params.defaults(e.attrs))[2]
             for e in runs if np.isfinite(float(e.attrs.get("wall_time", math.nan)))]
    if ratio:
        q1, q2, q3 = np.percentile(ratio, [25, 50, 75])
        lines += ["", f"Against the cost model (`lib.study.cost.job_cost`: the tEnd cap at the unloaded "
                      f"{cost.RATE / 1e6:.1f}e6 particle-steps per second of `lib.study.cost.RATE`, "
                      f"which `--until` uses; `campaigns/estimate` and the SLURM time limits use "
                      f"the median the committed runs reached, "
                      f"{cost.calibrated_rate() / 1e6:.2f}e6, `lib.study.cost.calibrated_rate`), "
                      f"the {len(ratio)} chute "
                      f"runs took {q2:.2f} times their estimate (median; quartiles {q1:.2f}–"
                      f"{q3:.2f}): most stop before the cap, but the machine ran slower than "
                      f"unloaded. For three jobs in four to end before an `--until` deadline "
                      f"on a machine as loaded, give the drivers `--rate "
                      f"{cost.RATE / q3 / 1e6:.1f}e6`."]
    return "\n".join(lines)


def estimate_block(table=PAPER_TABLE):
    """Markdown: what campaigns/estimate says of the paper's campaign from scratch (its rows
    with their laws, then with the slow ramps too) on 2 cores and on the cores that reach its
    critical path, at the rate the committed runs reached (lib.study.cost.calibrated_rate), and
    which chain the critical path is: the numbers follow the table and the results instead of
    being copied."""
    def estimate(*args):
        from lib.campaigns import estimate as plan_cost    # what campaigns/estimate prints
        cores = int(args[args.index("--cores") + 1])
        return plan_cost.table_lines(table, cores, laws="--laws" in args,
                                     ramps="--ramps" in args)[-3:]

    lines = []
    for extra in (["--laws"], ["--laws", "--ramps"]):
        _, total, on_two = estimate(*extra, "--cores", "2")
        cores = re.search(r"--array-limit (\d+)", on_two).group(1)
        chain, wide, slurm_line = estimate(*extra, "--cores", cores)
        name = "`campaigns/estimate campaigns/paper.table " + " ".join(extra)
        lines += [f"- {name} --cores 2`: {total}", f"- {name} --cores {cores}`: {wide}; "
                  f"{slurm_line}", f"  ({chain})"]
    return "\n".join(lines)


def targets_left(cat, folder, table=PAPER_TABLE):
    """{mixture key: [work in core-seconds, at most, of each job not run yet]} of what brings
    each law of ``table``'s sources in the results ``folder`` (its catalogue ``cat``,
    lib.study.catalogue) to the targets (lib.study.laws.target_plan; a job has run when its
    result is in the folder)."""
    sources = []
    for path in batch.table_sources(table, folder):
        try:
            e = cat.by_name(os.path.basename(path))
        except KeyError:
            continue                    # not finished
        if e.steady:
            sources.append((path, e.attrs))
    plan = laws.target_plan(sources, cat, batch.result_name)
    return {key: [cost.job_cost(batch.job_params(batch.table_row(j.params)))[2] for j in jobs
                  if not os.path.exists(os.path.join(folder, j.out))]
            for key, jobs in plan.items()}


def _sizes(cat, folder):
    """{path relative to ``folder``: bytes} of the results in its catalogue ``cat``: those
    lib.study.results.sizes counts (the finished results of the folder and its ramps/)."""
    return {os.path.relpath(e.path, folder): os.path.getsize(e.path) for e in cat}


def blocks(dirs, cell=CELL_RESULTS, heights=HEIGHTS_RESULTS, figure_data=None):
    """{(file, block name): markdown} of every generated block, from the results folders
    ``dirs``, the folder of runs in a longer cell ``cell`` and that of the law across heights
    ``heights`` (if they exist), each folder read once into the study's catalogue
    (lib.study.catalogue) that every table takes. ``figure_data``, a dict if given, gets what
    the figures made beside the blocks need: the catalogue of ``dirs`` ('catalogue') and the
    points of the law across heights ('locality')."""
    cats = [catalogue.read(d) for d in dirs]
    cat = catalogue.Catalogue([e for c in cats for e in c])
    cell_cat = catalogue.read(cell) if os.path.isdir(cell) else catalogue.Catalogue([])
    height_cat = catalogue.read(heights) if os.path.isdir(heights) else catalogue.Catalogue([])
    runs, cell_runs, height_runs = cat.runs(), cell_cat.runs(), height_cat.runs()
    height_keys = {e.mixture for e in height_runs}
    height_pts = locality_tables.points(height_runs + [e for e in runs
                                                       if e.mixture in height_keys])
    if figure_data is not None:
        figure_data.update(catalogue=cat, locality=height_pts)
    costs = {}
    pts = friction_law.points_of(cat, costs=costs)
    fits = friction_law.fit_groups(pts)
    steady = paper_figures.steady_runs(cat, THETA)
    folders = ([(dirs[0], cats[0])] + ([(cell, cell_cat)] if cell_runs else [])
               + ([(heights, height_cat)] if height_runs else []))
    size_text = []
    for d, c in folders:
        sizes = _sizes(c, d)
        size_text.append(f"`{os.path.relpath(d, ROOT)}`: " + (
            f"{len(sizes)} result files, {sum(sizes.values()) / 1e6:.1f} MB in all, "
            f"{max(sizes.values()) / 1e3:.0f} kB the largest" if sizes else "no result files"))
    return {
        (STUDY, "mixtures"): mixtures_table(cat, fits),
        (STUDY, "claims"): claims_table(steady, fits, runs),
        (STUDY, "friction-methods"): method_tables.methods_table(
            pts, fits, costs, method_tables.steadiness_of_ramps(cat)),
        (STUDY, "laws"): method_tables.laws_table(pts, fits, costs,
                                                  targets_left(cats[0], dirs[0])),
        (STUDY, "cost"): cost_table(cat, cell_runs),
        (STUDY, "extensions"): extensions_table(runs),
        (STUDY, "relaxation"): relaxation_table(runs),
        (STUDY, "few-large"): halves_table(runs),
        (STUDY, "cell"): cell_table(cell_runs, steady),
        (STUDY, "unsteady"): unsteady_table(runs + cell_runs),
        (STUDY, "data"): "; ".join(size_text) + ".",
        (STUDY, "balance"): locality_tables.balance_table(height_runs),
        (STUDY, "widths"): locality_tables.width_table(height_runs),
        (STUDY, "locality"): locality_tables.locality_table(height_pts),
        (STUDY, "consistent-claims"): locality_tables.claims_rows(height_runs, THETA),
        (CLUSTER, "paper-estimate"): estimate_block(),
        (BENCHMARK, "replicas"): replica_tables.replica_table(runs),
        (BENCHMARK, "replica-diagnostics"): replica_tables.replica_diagnostics(runs),
        (BENCHMARK, "error-model"): replica_tables.error_model_table(runs),
        (BENCHMARK, "error-model-crossval"): replica_tables.crossval_table(runs),
    }


def generated_tables_stale(new_dir, committed_dir):
    """The generated tables of ``committed_dir`` that differ from those just made in
    ``new_dir`` (paths relative to the checkout). CSVs are compared cell by cell at the
    precision they are written at (lib.study.csvtable: the last digits of a fit differ between
    machines); the markdown table as text."""
    stale = []
    for name in ("friction_law.csv", "friction_methods.csv", "paper_table.md"):
        mine, theirs = os.path.join(new_dir, name), os.path.join(committed_dir, name)
        if name.endswith(".csv"):
            differ = bool(csvtable.differences(mine, theirs))
        else:
            differ = not os.path.exists(theirs) or open(mine).read() != open(theirs).read()
        if differ:
            stale.append(os.path.relpath(theirs, ROOT))
    return stale


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("results", nargs="*", default=DEFAULT_RESULTS)
    ap.add_argument("--check", action="store_true", help="write nothing; exit 1 if stale")
    a = ap.parse_args(argv)
    for d in a.results:
        if not os.path.isdir(d) and a.results is not DEFAULT_RESULTS:
            print(f"study_docs: results folder {d!r} does not exist", file=sys.stderr)
            return 2
    figure_data = {}
    gen = blocks(a.results, figure_data=figure_data)     # every results folder read once
    stale = []
    for path in sorted({p for p, _ in gen}):
        text = open(path).read()
        new = text
        for (p, name), body in gen.items():
            if p == path:
                new = fill(new, name, body)
        if new != text:
            stale.append(os.path.relpath(path, ROOT))
            if not a.check:
                with open(path, "w") as f:
                    f.write(new)
    bad = hand_numbers(open(STUDY).read())
    with tempfile.TemporaryDirectory() as tmp:
        out = tmp if a.check else FIGDIR
        paper_figures.figures(figure_data["catalogue"], out, THETA)
        locality_tables.figure(figure_data["locality"], os.path.join(out, "locality.png"))
        if a.check:
            stale += generated_tables_stale(out, FIGDIR)
    if a.check:
        for ln in bad:
            print(f"study_docs: a number written by hand in docs/study.md: {ln.strip()[:120]}",
                  file=sys.stderr)
        for s in stale:
            print(f"study_docs: {s} is not what the results give: run "
                  f"`python3 analysis/study_docs.py`", file=sys.stderr)
        return 1 if stale or bad else 0
    print("docs regenerated: " + (", ".join(stale) if stale else "no block changed"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
