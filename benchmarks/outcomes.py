#!/usr/bin/python3
"""The outcome of every row of a campaign table (stress tests): ran, stopped, or refused, and why.

    benchmarks/outcomes.py TABLE DIR [--out FILE.md]

A row's result DIR/<name>.h5 gives its status ('complete' or 'failed: <reason>'), steadiness,
largest overlap and final mean velocity; a row without a result was refused before it started,
and the reason is the 'refused:' line of its log DIR/logs/<name>.log. Prints a Markdown table.
"""
import argparse
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from lib.campaigns import batch  # noqa: E402
from lib.run import h5schema  # noqa: E402


def outcome(directory, name):
    """dict(outcome, detail) of one job."""
    path = os.path.join(directory, name + ".h5")
    if os.path.exists(path):
        run = h5schema.read_run(path)
        a, ts = run.attrs, run.timeseries
        vx = ts["vx_mean"][-1] if len(ts["t"]) else float("nan")
        status = str(a["status"])
        kind = "ran" if status == "complete" else "stopped"
        return dict(outcome=kind, detail=(
            f"{status}; {a.get('steady', '?')}; t = {a.get('t_reached', float('nan')):.4g} t0; "
            f"final <v_x> {vx:.3g}; max overlap {a.get('overlap_max', float('nan')):.2g} d_s, "
            f"mean {a.get('overlap_mean', float('nan')):.2g}; {a.get('N_s', '?')} small + "
            f"{a.get('N_l', '?')} large grains"))
    log = os.path.join(directory, "logs", name + ".log")
    if os.path.exists(log):
        with open(log, errors="replace") as f:
            for line in f:
                if "refused:" in line:
                    return dict(outcome="refused", detail=line.split("refused:", 1)[1].strip())
        return dict(outcome="no result", detail=f"see {log}")
    return dict(outcome="not run", detail="")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("table")
    ap.add_argument("dir")
    ap.add_argument("--out")
    a = ap.parse_args(argv)
    lines = ["| row | outcome | detail |", "|---|---|---|"]
    for _, row in batch.read_table(a.table):
        name = batch.job_name(row, batch.job_params(row))
        o = outcome(a.dir, name)
        lines.append(f"| {name} | {o['outcome']} | {o['detail']} |")
    text = "\n".join(lines) + "\n"
    print(text)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
