"""The tables of docs/study.md's own sections in markdown: each renders the data
lib.reports.sections computes (numbers at the precision they carry, analysis/markdown.py) with
the prose around it. analysis/study_docs.py fills the page's blocks with them."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from analysis.markdown import cell, cells, claim_row  # noqa: E402
from lib.physics import claims, params  # noqa: E402
from lib.study import cost, frictionmethods  # noqa: E402
from lib.reports import sections  # noqa: E402

__all__ = ["mixtures_table", "claims_table", "halves_table", "extensions_table",
           "relaxation_table", "unsteady_table", "cell_table", "cost_table"]

THETA = sections.THETA        #: deg, the slope of the profiles and Figs. 2b, 3a
PAPER_TARGET_CORE_HOURS = sections.PAPER_TARGET_CORE_HOURS
#: rows of a long per-run list kept on the page; the whole list is its CSV in docs/study/
WORST = 3


def _row(*cells):
    return "| " + " | ".join(cells) + " |"


def _head(*labels):
    return [_row(*labels), "|" + "---|" * len(labels)]


def mixtures_table(cat, fits):
    """Markdown of lib.reports.sections.mixtures: per mixture of the paper at THETA (and the
    quasi-monodisperse layer) its row; missing ones say so."""
    t = sections.mixtures(cat, fits)
    lines = _head("Dr", "Sr", "start", "state", "steady from / end (t0)", "⟨I_𝒟⟩", "⟨I⟩", "⟨μ*⟩",
                  "central 𝒟", "ν", "H", "surface v_x", "basal slip", "large grains' y", "φ", "b",
                  "cost (core-min)")
    for r in t.records():
        c = cells(t, r)
        if r["state"] == "not yet run":
            lines.append(f"| {c['Dr']} | {c['Sr']} | – | not yet run |" + " – |" * 13)
            continue
        lines.append(_row(c["Dr"], c["Sr"], c["start"], c["state"],
                          f"{c['t_steady']} / {c['t_end']}",
                          *(c[q] for q in ("I_D", "I", "mu_star", "D_central", "nu", "H",
                                           "vx_surface", "vx_slip", "y_large", "phi", "b",
                                           "cost_min"))))
    s = t.summary
    lines += ["", f"{s['have']} of the paper's 15 mixtures and "
              f"{'the' if s['mono'] else 'no'} quasi-monodisperse layer at θ = "
              f"{THETA:g}° are in the results; their runs cost {s['core_hours']:.2f} core-hours "
              f"(wall time of single-threaded jobs, `wall_time`, two jobs on two cores)."]
    return "\n".join(lines)


def claims_table(by_key, fits=None, all_runs=None):
    """Markdown of lib.reports.sections.claims_of: the paper's claims (section 4), each with its
    measure per mixture and its verdict."""
    name = lambda k: params.mixture_name(*k)  # noqa: E731
    got = {c.name: c for c in sections.claims_of(by_key, fits, all_runs)}

    def row(key, claim, measure, cell_of):
        c = got[key]
        return claim_row(claim, measure, [cell_of(k, v) for k, v in c.values.items()],
                          c.verdict, [name(k) for k in c.failed])

    viii, trend = got["viii"], got["viii-trend"]
    rows = [
        row("i", "(i) three layers: small at the bed, mixed, large at the surface",
            f"layer thickness (d_s) small / mixed / large, large share c = ν_l/ν < "
            f"{claims.PURE:g} or > {1 - claims.PURE:g}",
            lambda k, v: f"{name(k)}: {v[0]:.0f} / {v[1]:.0f} / {v[2]:.0f}"),
        row("ii", "(ii) 𝒟 rises from 1 at the bed to D_r at the top",
            "𝒟 of the lowest and highest dense bins",
            lambda k, v: f"{name(k)}: {v[0]:.2f} → {v[1]:.2f}"),
        row("iii", "(iii) ν ≈ 0.8, nearly independent of composition", "ν over the central part",
            lambda k, v: f"{name(k)}: {cell(v[0])}"),
        row("iv", "(iv) P and τ follow the weight (eq. 3)", "largest |P/P_weight − 1| over the "
            "central part; Στ/ΣP against tan θ",
            lambda k, v: f"{name(k)}: {v[0]:.3f}; {v[1]:.4f} vs {v[2]:.4f}"),
        row("v", "(v) the shear rate is lower in the large-grain layer, by about D_r (Bagnold)",
            "(γ̇/√P) small layer over large layer; D_r; the layers' 𝒟 ratio",
            lambda k, v: f"{name(k)}: {v[0]:.2f}; {v[1]:g}; {v[2]:.2f}"),
        row("vi", "(vi) S_r ≥ ¾ and D_r ≥ 4: strong rise of γ̇ near the bed (sliding)",
            "γ̇ in the lowest 3 d_s over γ̇ of the central part, and over the same ratio of the "
            "quasi-monodisperse layer (strong: more than twice)",
            lambda k, v: f"{name(k)}: {v[0]:.2f}" + (f", {v[1]:.2f}" if v[1] is not None else "")),
        row("vii", "(vii) I_𝒟 collapses on the quasi-monodisperse I where I does not",
            "I_𝒟/I_mono and I/I_mono at equal pressure (central part), β of d_s 𝒟^β"
            if got["vii"].extra["mono"] else "needs the quasi-monodisperse layer at the same slope",
            lambda k, v: f"{name(k)}: {cell(v[0])}, {cell(v[1])}, β = {cell(v[2])}"),
        row("viii", "(viii) φ and b depend on the mixture",
            f"φ, b of eq. (7) per mixture (method {frictionmethods.CAMPAIGN}) against the "
            f"quasi-monodisperse φ = {cell(viii.extra['mono'][0])}, b = "
            f"{cell(viii.extra['mono'][1])}: differences in combined σ (differs: either beyond "
            f"2σ)" if viii.extra["mono"] else "needs the quasi-monodisperse law",
            lambda k, v: f"{name(k)}: φ {cell(v[0])} ({v[2]:+.1f}σ), b {cell(v[1])} "
                         f"({v[3]:+.1f}σ)")]
    plane = "plane b = c0 + c_Dr D_r + c_Sr S_r through the mixtures' b"
    n = trend.extra["laws"]
    rows.append(claim_row("(viii) b decreases for large D_r and S_r", plane,
                           [f"{n} mixture law(s): need 4 over two D_r and two S_r"], trend.verdict)
                if trend.extra["c_Dr"] is None else
                claim_row("(viii) b decreases for large D_r and S_r", plane + " (weighted)",
                           [f"{n} mixtures: c_Dr = {cell(trend.extra['c_Dr'])}, c_Sr = "
                            f"{cell(trend.extra['c_Sr'])}"], trend.verdict))
    rows.append(row(
        "ix", "(ix) the segregated state does not depend on the initial configuration",
        f"each other start of a mixture (same seed, θ = {THETA:g}°) against the campaign's graded "
        "start: differences in combined honest σ of ⟨I_𝒟⟩, central 𝒟, the large grains' y "
        "(the same state: all within 2σ)",
        lambda k, v: f"{name(k[0])} {k[1]}: " + ", ".join(f"{z:+.1f}σ" for z in v)))
    return "\n".join(_head("claim", "measure", "per mixture", "verdict") + rows)


def halves_table(per_run, pooled, csv_name="few_large.csv"):
    """Markdown of lib.reports.sections.halves (``per_run``, ``pooled``): the runs whose halves
    differ most (the whole list is the CSV ``csv_name`` of docs/study/), then the pooled
    Σz²/n per group."""
    if not len(pooled):
        return f"No steady mixture run at {THETA:g}° yet."
    zs = [f"z_{q}" for q in sections.HALVES]
    worst = sorted(per_run.records(), key=lambda r: -max(abs(r[z]) for z in zs))[:WORST]
    lines = _head("mixture", "large grains", "window (t0)", *(f"z({q})" for q in sections.HALVES))
    for r in worst:
        c = cells(per_run, r)
        lines.append(_row(f"{c['mixture']} seed {c['seed']}", c["large_grains"],
                          f"{c['t_from']}–{c['t_to']}", *(c[z] for z in zs)))
    beyond = sum(1 for r in per_run.records() if max(abs(r[z]) for z in zs) > 2)
    lines += ["", f"The {WORST} runs whose halves differ most, of {len(per_run)} "
              f"([{csv_name}](study/{csv_name}) has them all); {beyond} have a |z| above 2 "
              f"in some quantity.", ""]
    lines += _head("group", "quantity", "runs", "Σz²/n", "95 % upper bound")
    for r in pooled.records():
        c = cells(pooled, r)
        lines.append(_row(c["group"], c["quantity"], c["runs"], c["chi2_per_n"], c["bound_95"]))
    return "\n".join(lines)


def extensions_table(runs):
    """Markdown of lib.reports.sections.extensions: each law point and its extension, their
    difference in combined errors, pooled."""
    pairs, pooled = sections.extensions(runs)
    if not len(pairs):
        return "No law point extended yet."
    lines = _head("mixture", "slope (deg)", "windows (t0): point, extension",
                  "⟨I_𝒟⟩: point, extension", "z(I_D)", "⟨μ*⟩: point, extension", "z(μ*)")
    for r in pairs.records():
        c = cells(pairs, r)
        if r["I_D_point"] is None:
            lines.append(_row(c["mixture"], c["theta"], "–", f"extension {c['state']}", "–", "–",
                              "–"))
            continue
        lines.append(_row(c["mixture"], c["theta"],
                          f"{c['window_point']}, {c['window_extension']}",
                          f"{c['I_D_point']}, {c['I_D_extension']}", c["z_I_D"],
                          f"{c['mu_star_point']}, {c['mu_star_extension']}", c["z_mu_star"]))
    lines += [""] + _head("quantity", "pairs", "Σz²/n", "95 % upper bound",
                          "mean z (a drift between the windows)")
    for r in pooled.records():
        c = cells(pooled, r)
        lines.append(_row(*(c[k] for k in pooled.names)))
    return "\n".join(lines)


def relaxation_table(runs):
    """Markdown of lib.reports.sections.relaxation: per group of law runs from a steady
    neighbour, the first averaging block against the others."""
    t = sections.relaxation(runs)
    if not len(t):
        return "No law run from a steady neighbour yet."
    lines = _head("law runs", "runs", "steady from (t0 after the start, median)",
                  "block (t0, median)", "first block's ⟨I_𝒟⟩ against the others (%)",
                  "the point's mean moved by it (%)", "points' error (%, median)",
                  "the move in points' errors")
    lines += [_row(*cells(t, r).values()) for r in t.records()]
    return "\n".join(lines)


def unsteady_table(runs):
    """Markdown of lib.reports.sections.unsteady: each complete run not steady by its cap, its
    windows and what its continuation at its slope found."""
    t = sections.unsteady(runs)
    if not len(t):
        return "Every complete run is steady."
    lines = _head("run", f"windows of {t.summary['window']:g} t0 from t = 0", "mean v_x (√(g d_s))",
                  "large grains' y (d_s)", "continued at its slope: state, steady from / end (t0), "
                  "⟨I_𝒟⟩")
    for r in t.records():
        c = cells(t, r)
        then = ("–" if r["then_status"] is None else
                f"{c['then_state']}, {c['then_t_steady']} / {c['then_t_end']}, {c['then_I_D']}"
                if r["then_status"] == "complete" else c["then_status"])
        at = f", L = {c['L']}" if r["L"] != sections.PAPER_L else ""
        lines.append(_row(f"{c['mixture']} seed {c['seed']} at {c['theta']}° ({c['start']}{at}, "
                          f"{c['t_end']} t0)", c["windows"], c["vx_mean"], c["y_large"], then))
    return "\n".join(lines)


def cell_table(cell_runs, steady):
    """Markdown of lib.reports.sections.cell: each run in a longer cell beside its mixture's
    profile run of the paper's cell."""
    if not cell_runs:
        return "No run in a longer cell yet."
    t = sections.cell(cell_runs, steady)
    lines = _head("mixture", "L (d_s)", "large grains", "state", "steady from / end (t0)",
                  "layers small / mixed / large (d_s)", "three layers", "𝒟 bed → top", "⟨I_𝒟⟩",
                  "central 𝒟", "large grains' y", "z against L = 50")
    for r in t.records():
        c = cells(t, r)
        layers = ([f"{c['small']} / {c['mixed']} / {c['large']}", c["three_layers"],
                   f"{c['D_bed']} → {c['D_top']}"] if r["small"] is not None else ["–"] * 3)
        z = "–" if r["z"] is None else ", ".join(f"{x:+.1f}σ" for x in r["z"])
        length = c["L"] + ("" if r["run"] in ("profile", "") else f", {r['run']}")
        lines.append(_row(c["mixture"], length, c["large_grains"], c["state"],
                          f"{c['t_steady']} / {c['t_end']}", *layers, c["I_D"], c["D_central"],
                          c["y_large"], z))
    return "\n".join(lines)


def cost_table(cat, cell_runs=()):
    """Markdown of lib.reports.sections.costs: the measured cost of the results by part, the
    paper's against its budget, and the jobs' wall time against the cost model."""
    t = sections.costs(cat, cell_runs)
    if not len(t):
        return "No results yet."
    s = t.summary
    lines = _head("part", "results", "core-hours")
    lines += [_row(*cells(t, r).values()) for r in t.records()]
    lines.append(f"| **all** | {s['results']} | **{s['core_hours']:.2f}** |")
    if s["paper_results"] is not None:
        names = " and ".join(f"*{p}*" for p in sections.PAPER_PARTS)
        done = s["paper_work_hours"]
        lines += ["", f"The paper itself (the parts {names}: "
                      f"{s['paper_results']} results) cost {s['paper_wall_hours']:.2f} core-hours "
                      f"of wall time, {done:.2f} core-hours of work (each run's particle-steps at "
                      f"the unloaded rate, as `lib.study.cost.job_cost` counts them to the time it "
                      f"reached): {done / PAPER_TARGET_CORE_HOURS:.1f} times the budget of "
                      f"{PAPER_TARGET_CORE_HOURS:g} core-hours."]
    if s["ratio_quartiles"] is not None:
        q1, q2, q3 = s["ratio_quartiles"]
        lines += ["", f"Against the cost model (`lib.study.cost.job_cost`: the tEnd cap at the unloaded "
                      f"{cost.RATE / 1e6:.1f}e6 particle-steps per second of `lib.study.cost.RATE`, "
                      f"which `--until` uses; `campaigns/estimate` and the SLURM time limits use "
                      f"the median the committed runs reached, "
                      f"{cost.calibrated_rate() / 1e6:.2f}e6, `lib.study.cost.calibrated_rate`), "
                      f"the {s['ratio_runs']} chute "
                      f"runs took {q2:.2f} times their estimate (median; quartiles {q1:.2f}–"
                      f"{q3:.2f}): most stop before the cap, but the machine ran slower than "
                      f"unloaded. For three jobs in four to end before an `--until` deadline "
                      f"on a machine as loaded, give the drivers `--rate "
                      f"{cost.RATE / q3 / 1e6:.1f}e6`."]
    return "\n".join(lines)
