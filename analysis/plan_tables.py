"""The plan blocks of docs/cluster.md: a friction law's first round as a chain or from
independent starts (lib.study.startplans), and the study's plan on many cores as
campaigns/estimate --study gives it (lib.campaigns.estimate.study_lines), both from the
committed results, each folder's catalogue read once by analysis/study_docs.py."""
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from analysis.markdown import pm  # noqa: E402
from lib.campaigns import estimate  # noqa: E402
from lib.physics import params  # noqa: E402
from lib.study import frictionmethods, startplans  # noqa: E402

__all__ = ["comparisons", "starts_table", "study_estimate_block"]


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


def study_estimate_block(cat, comps, folder):
    """Markdown: campaigns/estimate --study on the catalogue ``cat`` of the results ``folder``,
    with the plan of independent starts at the work factor the comparisons ``comps`` measured
    (lib.study.startplans.work_factor), as an indented listing."""
    factor = startplans.work_factor(comps) if comps else math.nan
    factor = factor if math.isfinite(factor) else None
    lines = estimate.study_lines(folder, cat=cat, from_deposit=factor)
    return "\n".join(["    campaigns/estimate --study"] + [f"    {line}" for line in lines])
