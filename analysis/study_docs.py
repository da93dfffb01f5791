"""Every number and figure of docs/study.md (and the replica table of docs/benchmark.md), made
from the committed results by one command. The tables are computed as data in lib/reports
(sections, consistent, lawreports, replicareports) and rendered by analysis/
(study_tables: this page's own sections, method_tables: the friction-law methods,
locality_tables: the consistent fields and the law across heights, replica_tables:
docs/benchmark.md; markdown: the helpers); here each block is filled and checked.

    python3 analysis/study_docs.py [RESULTS ...] [--check]

RESULTS: folders of committed results (default campaigns/results/paper). Writes the figures,
friction_law.csv and paper_table.md of analysis/paper_figures.py into docs/study/, and
replaces the generated blocks of docs/study.md and docs/benchmark.md, each between
``<!-- generated:NAME -->`` and ``<!-- /generated:NAME -->``. The long per-run lists the
page links to go to docs/study/ as CSV (lib.reports.datatable). With --check nothing is written:
it exits 1 naming every block and generated table of docs/study/ that differs from what the
results give, or any decimal number written by hand outside a generated block of
docs/study.md, so that no number in the study can drift from its data.
"""
import argparse
import os
import re
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from analysis import (friction_law, locality_tables, method_tables, paper_figures,  # noqa: E402
                      plan_tables, replica_tables, study_tables)
from analysis.markdown import fill, hand_numbers  # noqa: E402

from lib.study import catalogue, cost, csvtable  # noqa: E402
from lib.reports import consistent, datatable, lawreports, sections, stoppingslopes  # noqa: E402

STUDY = os.path.join(ROOT, "docs", "study.md")
BENCHMARK = os.path.join(ROOT, "docs", "benchmark.md")
CLUSTER = os.path.join(ROOT, "docs", "cluster.md")
PAPER_TABLE = os.path.join(ROOT, "campaigns", "paper.table")
FIGDIR = os.path.join(ROOT, "docs", "study")
DEFAULT_RESULTS = [os.path.join(ROOT, "campaigns", "results", "paper")]
#: the runs in a longer cell (campaigns/cell.table): compared with the paper's, not mixed in
CELL_RESULTS = os.path.join(ROOT, "campaigns", "results", "cell")
#: the law across heights, with the consistent fields (campaigns/heights.table)
HEIGHTS_RESULTS = os.path.join(ROOT, "campaigns", "results", "heights")
#: law points started from the deposit (campaigns/independent.table): the plan with independent starts
INDEPENDENT_RESULTS = os.path.join(ROOT, "campaigns", "results", "independent")
#: extensions again as parts side by side (campaigns/split.table)
SPLIT_RESULTS = os.path.join(ROOT, "campaigns", "results", "split")
#: the staircases down from the flows of the law across heights (campaigns/stopping.table)
STOPPING_RESULTS = os.path.join(ROOT, "campaigns", "results", "stopping")
THETA = sections.THETA        #: deg, the slope of the profiles and Figs. 2b, 3a
def load(dirs):
    """The chute runs' entries (lib.study.catalogue.Entry) of the results folders ``dirs``, in
    file-name order, each file read once."""
    return catalogue.read(*dirs).runs()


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


def _sizes(cat, folder):
    """{path relative to ``folder``: bytes} of the results in its catalogue ``cat``: those
    lib.study.results.sizes counts (the finished results of the folder and its ramps/)."""
    return {os.path.relpath(e.path, folder): os.path.getsize(e.path) for e in cat}


def blocks(dirs, cell=CELL_RESULTS, heights=HEIGHTS_RESULTS, figure_data=None, csv_tables=None,
           independent=INDEPENDENT_RESULTS, stops=STOPPING_RESULTS, split=SPLIT_RESULTS):
    """{(file, block name): markdown} of every generated block, from the results folders
    ``dirs``, the folder of runs in a longer cell ``cell``, that of the law across heights
    ``heights``, that of the law points from the deposit ``independent``, that of the
    stopping staircases ``stops`` and that of the split extensions ``split`` (if they exist), each folder read once into the study's catalogue
    (lib.study.catalogue) that every table takes. ``figure_data``, a dict if given, gets what
    the figures made beside the blocks need: the catalogue of ``dirs`` ('catalogue') and the
    points of the law across heights ('locality'). ``csv_tables``, a dict if given, gets
    {file name in docs/study/: lib.reports.datatable.Table} of the long lists the blocks link to."""
    cats = [catalogue.read(d) for d in dirs]
    cat = catalogue.Catalogue([e for c in cats for e in c])
    cell_cat = catalogue.read(cell) if os.path.isdir(cell) else catalogue.Catalogue([])
    height_cat = catalogue.read(heights) if os.path.isdir(heights) else catalogue.Catalogue([])
    ind_cat = (catalogue.read(independent) if os.path.isdir(independent)
               else catalogue.Catalogue([]))
    stop_cat = catalogue.read(stops) if os.path.isdir(stops) else catalogue.Catalogue([])
    split_cat = catalogue.read(split) if os.path.isdir(split) else catalogue.Catalogue([])
    starts = plan_tables.comparisons(cats[0], ind_cat)
    runs, cell_runs, height_runs = cat.runs(), cell_cat.runs(), height_cat.runs()
    height_keys = {e.mixture for e in height_runs}
    height_layers = height_runs + [e for e in runs if e.mixture in height_keys]
    height_pts = locality_tables.points(height_layers)
    if figure_data is not None:
        figure_data.update(catalogue=cat, locality=height_pts)
    costs = {}
    pts = friction_law.points_of(cat, costs=costs)
    fits = friction_law.fit_groups(pts)
    steady = paper_figures.steady_runs(cat, THETA)
    folders = ([(dirs[0], cats[0])] + ([(cell, cell_cat)] if cell_runs else [])
               + ([(heights, height_cat)] if height_runs else [])
               + ([(stops, stop_cat)] if stop_cat.runs() else [])
               + ([(split, split_cat)] if split_cat.runs() else []))
    halves = sections.halves(runs)
    csvs = {"few_large.csv": halves[0], "balance.csv": consistent.balances(height_runs),
            "widths.csv": consistent.widths(height_runs)}
    if csv_tables is not None:
        csv_tables.update(csvs)
    size_text = []
    for d, c in folders:
        sizes = _sizes(c, d)
        size_text.append(f"`{os.path.relpath(d, ROOT)}`: " + (
            f"{len(sizes)} result files, {sum(sizes.values()) / 1e6:.1f} MB in all, "
            f"{max(sizes.values()) / 1e3:.0f} kB the largest" if sizes else "no result files"))
    return {
        (STUDY, "mixtures"): study_tables.mixtures_table(cat, fits),
        (STUDY, "claims"): study_tables.claims_table(steady, fits, runs),
        (STUDY, "friction-methods"): method_tables.methods_table(
            pts, fits, costs, method_tables.steadiness_of_ramps(cat)),
        (STUDY, "laws"): method_tables.laws_table(pts, fits, costs,
                                                  lawreports.targets_left(cats[0], dirs[0], PAPER_TABLE)),
        (STUDY, "cost"): study_tables.cost_table(cat, cell_runs),
        (STUDY, "extensions"): study_tables.extensions_table(runs),
        (STUDY, "relaxation"): study_tables.relaxation_table(runs),
        (STUDY, "few-large"): study_tables.halves_table(*halves, "few_large.csv"),
        (STUDY, "cell"): study_tables.cell_table(cell_runs, steady),
        (STUDY, "unsteady"): study_tables.unsteady_table(runs + cell_runs),
        (STUDY, "data"): "; ".join(size_text) + ".",
        (STUDY, "balance"): locality_tables.balance_table(csvs["balance.csv"], "balance.csv"),
        (STUDY, "widths"): locality_tables.width_table(csvs["widths.csv"], "widths.csv"),
        (STUDY, "locality"): locality_tables.locality_table(height_pts),
        (STUDY, "stopping"): locality_tables.stopping_table(stoppingslopes.stopping_slopes(
            stop_cat.runs() + height_layers, height_pts)),
        (STUDY, "consistent-claims"): locality_tables.claims_rows(height_runs, THETA),
        (CLUSTER, "paper-estimate"): estimate_block(),
        (CLUSTER, "study-estimate"): plan_tables.study_estimate_block(cats[0], starts, dirs[0]),
        (CLUSTER, "independent-starts"): plan_tables.starts_table(starts),
        (CLUSTER, "split-extensions"): plan_tables.split_table(
            plan_tables.split_comparisons(cats[0], split_cat)),
        (CLUSTER, "extension-designs"): plan_tables.extension_table(cats[0]),
        (BENCHMARK, "replicas"): replica_tables.replica_table(runs),
        (BENCHMARK, "replica-diagnostics"): replica_tables.replica_diagnostics(runs),
        (BENCHMARK, "error-model"): replica_tables.error_model_table(runs),
        (BENCHMARK, "error-model-crossval"): replica_tables.crossval_table(runs),
    }


#: the tables analysis/paper_figures.py writes beside the figures
FIGURE_TABLES = ("friction_law.csv", "friction_methods.csv", "paper_table.md")


def generated_tables_stale(new_dir, committed_dir, names=FIGURE_TABLES):
    """The generated tables ``names`` of ``committed_dir`` that differ from those just made in
    ``new_dir`` (paths relative to the checkout). CSVs are compared cell by cell at the
    precision they are written at (lib.study.csvtable: the last digits of a fit differ between
    machines); the markdown table as text."""
    stale = []
    for name in names:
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
    figure_data, csvs = {}, {}
    gen = blocks(a.results, figure_data=figure_data, csv_tables=csvs)   # each folder read once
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
        for name, table in csvs.items():
            datatable.write_csv(table, os.path.join(out, name))
        if a.check:
            stale += generated_tables_stale(out, FIGDIR, FIGURE_TABLES + tuple(csvs))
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
