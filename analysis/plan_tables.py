"""The plan blocks of docs/cluster.md: a friction law's first round as a chain or from
independent starts (lib.study.startplans), and the study's plan on many cores as
campaigns/estimate --study gives it (lib.campaigns.estimate.study_lines), both from the
committed results, each folder's catalogue read once by analysis/study_docs.py; and the
extensions of the laws short of their targets, every point by one factor against each point
its own length (lib.study.laws.extension_designs)."""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from analysis.markdown import pm  # noqa: E402
from lib.campaigns import estimate  # noqa: E402
from lib.physics import params  # noqa: E402
from lib.campaigns import batch  # noqa: E402
from lib.study import frictionmethods, laws, startplans  # noqa: E402

__all__ = ["comparisons", "starts_table", "split_comparisons", "split_table",
           "study_estimate_block", "extension_table"]


def comparisons(paper, independent):
    """[lib.study.startplans.Comparison] of every mixture of the catalogue ``independent``
    that both plans measured (catalogue ``paper`` holds the chain)."""
    got = (startplans.compare(paper, independent, m) for m in independent.mixtures())
    return [c for c in got if c is not None]


def starts_table(comps):
    """Markdown: per mixture the law of each plan (the 17 deg profile row and the law points at
    the higher slopes), its critical path in simulated time and in work at the unloaded rate,
    its work in all, and the difference of the two laws in their errors."""
    if not comps:
        return ("No mixture has its law points from the deposit yet (`campaigns/run "
                "campaigns/independent.table --out campaigns/results/independent`).")
    lines = ["| mixture | plan | slopes (°) | φ | b | critical path (t0) | critical path "
             "(core-min) | work (core-min) |", "|---|---|---|---|---|---|---|---|"]
    for c in comps:
        for label, p in (("chain: after the 17° row", c.chain),
                         ("independent: from the deposit", c.independent)):
            f = p.fit
            lines.append(f"| {params.mixture_name(*c.mixture)} | {label} | "
                         f"{', '.join(f'{t:g}' for t in p.thetas)} | {pm(f['phi'], f['phi_err'])} | "
                         f"{pm(f['b'], f['b_err'])} | {p.path_t0:.0f} | {p.path_work / 60:.0f} | "
                         f"{p.work / 60:.0f} |")
        lines.append(f"| | difference | | z {c.z_phi:+.1f} | z {c.z_b:+.1f} | "
                     f"{c.chain.path_t0 / c.independent.path_t0:.2f}x shorter | "
                     f"{c.path_ratio:.2f}x shorter | "
                     f"{c.independent.work / c.chain.work:.2f}x |")
    ok = [c for c in comps if c.within_targets]
    target = frictionmethods.TARGET
    lines += ["", f"Within the targets of each other (|Δφ| ≤ {target['phi_err']:g}, |Δb| ≤ "
                  f"{target['b_err']:g}): {len(ok)} of {len(comps)} mixtures."]
    return "\n".join(lines)


def split_comparisons(paper, split):
    """[lib.study.startplans.SplitComparison] of every mixture of the catalogue ``split``
    whose extensions (catalogue ``paper``) have parts there."""
    got = (startplans.compare_split(paper, split, m) for m in split.mixtures())
    return [c for c in got if c is not None]


def split_table(comps):
    """Markdown: per extension that has parts, its simulated time and work against its parts'
    (the longest part on its own core, all parts' work), and the parts' mean point against the
    extension's; then per mixture its law with the extensions and with the parts."""
    if not comps:
        return ("No extension has its parts yet (`campaigns/run campaigns/split.table --out "
                "campaigns/results/split`).")
    lines = ["| mixture | slope (°) | extension (t0) | parts (steady) | longest part (t0) | shorter "
             "| work of the parts | z of ⟨I_𝒟⟩ | z of ⟨μ*⟩ |", "|---|---|---|---|---|---|---|---|---|"]
    for c in comps:
        name = params.mixture_name(*c.mixture)
        for p in c.points:
            lines.append(f"| {name} | {p.theta:g} | {p.serial_t0:.0f} | {p.n_parts} ({p.n_steady}) | "
                         f"{p.part_t0:.0f} | {p.serial_t0 / p.part_t0:.2f}x | "
                         f"{p.works[1] / p.works[0]:.2f}x | {p.z_I_D:+.1f} | {p.z_mu:+.1f} |")
    lines += ["", "| mixture | law | φ | b | slowest extension or part (t0) |",
              "|---|---|---|---|---|"]
    for c in comps:
        name = params.mixture_name(*c.mixture)
        for label, plan in (("with the extensions", c.serial), ("with their parts", c.split)):
            f = plan.fit
            lines.append(f"| {name} | {label} | {pm(f['phi'], f['phi_err'])} | "
                         f"{pm(f['b'], f['b_err'])} | {plan.path_t0:.0f} |")
        lines.append(f"| | difference | z {c.z_phi:+.1f} | z {c.z_b:+.1f} | "
                     f"{c.serial.path_t0 / c.split.path_t0:.2f}x shorter |")
    ok = sum(c.within_targets for c in comps)
    target = frictionmethods.TARGET
    lines += ["", f"Within the targets of each other (|Δφ| ≤ {target['phi_err']:g}, |Δb| ≤ "
                  f"{target['b_err']:g}): {ok} of {len(comps)} mixtures."]
    return "\n".join(lines)


def study_estimate_block(cat, comps, folder):
    """Markdown: campaigns/estimate --study on the catalogue ``cat`` of the results ``folder``,
    with the plan of independent starts at the work factor the comparisons ``comps`` measured
    (lib.study.startplans.work_factor), as an indented listing."""
    factor = startplans.work_factor(comps) if comps else math.nan
    factor = factor if math.isfinite(factor) else None
    lines = estimate.study_lines(folder, cat=cat, from_deposit=factor)
    return "\n".join(["    campaigns/estimate --study"] + [f"    {line}" for line in lines])


def extension_table(cat):
    """Markdown: per law of the catalogue ``cat`` that needed or needs extensions
    (lib.study.laws.extension_designs), each point's slope and averaging time and the
    extension length of the uniform rule, of the design and of the committed extension (t0;
    '–' none), the total t0 and core-hours at the unloaded rate of each rule; then the totals
    of all the laws."""
    designs = laws.extension_designs(cat, batch.result_name)
    if not designs:
        return "No law of the committed results needs extensions."
    lines = ["| mixture | points: slope (°), averaged (t0) | uniform (t0) | design (t0) | "
             "committed (t0) | uniform: t0, core-h | design: t0, core-h | design / uniform |",
             "|---|---|---|---|---|---|---|---|"]

    def spans(v):
        return ", ".join(f"{x:.0f}" if x > 0 else "–" for x in v)

    tot = {"uniform": [0.0, 0.0], "optimal": [0.0, 0.0]}
    for d in designs:
        order = sorted(range(len(d["thetas"])), key=lambda i: (d["thetas"][i], d["t_avg"][i]))
        pick = {k: [d[k][i] for i in order] for k in ("thetas", "t_avg", "uniform", "optimal",
                                                       "committed")}
        cost = {k: (float(d[k].sum()), float(d[k] @ d["cost"]) / 3600) for k in tot}
        for k in tot:
            tot[k][0] += cost[k][0]
            tot[k][1] += cost[k][1]
        lines.append(
            f"| {params.mixture_name(*d['key'])} | "
            f"{', '.join(f'{t:g}: {a:.0f}' for t, a in zip(pick['thetas'], pick['t_avg']))} | "
            f"{spans(pick['uniform'])} | {spans(pick['optimal'])} | {spans(pick['committed'])} | "
            f"{cost['uniform'][0]:.0f}, {cost['uniform'][1]:.2f} | "
            f"{cost['optimal'][0]:.0f}, {cost['optimal'][1]:.2f} | "
            f"{cost['optimal'][1] / cost['uniform'][1]:.2f} |")
    lines.append(f"| all {len(designs)} | | | | | {tot['uniform'][0]:.0f}, {tot['uniform'][1]:.2f} | "
                 f"{tot['optimal'][0]:.0f}, {tot['optimal'][1]:.2f} | "
                 f"{tot['optimal'][1] / tot['uniform'][1]:.2f} |")
    return "\n".join(lines)
