"""What a campaign folder holds, read back: the status of its rows (campaigns/status) and the
summary table of its runs (campaigns/aggregate); their module docstrings say why.

The rows' status is lib.campaigns.slurmstatus.campaign_status (it reads no HDF5: the result
files' status comes from here); the summary rows are lib.study.aggregate's.
"""
from __future__ import annotations

import csv
import glob
import os
import sys

from lib.campaigns import batch, driver, slurm
from lib.run import h5schema, inputs, runcontrol
from lib.study import aggregate, results

__all__ = ["here", "status_lines", "print_status", "collect", "write_summary"]


def here(path):
    """(a run of ``path`` going on on this machine, the time its checkpoint reached or None)."""
    return runcontrol.lock_held(path), h5schema.checkpoint_time(path)


def status_lines(directory, table=None):
    """([(row name, status line)], whether a row failed or was killed, whether the scheduler
    was reached) of the campaign folder ``directory``: its rows are ``table``'s, else its
    submission record's, else its result files (lib.campaigns.slurm.campaign_status).
    ValueError or OSError (a bad table, a bad record) in one line."""
    out = os.path.abspath(directory)
    names = None
    if table:
        names = [batch.job_name(row, batch.job_params(row)) for _, row in batch.read_table(table)]
    jobs = slurm.queue() if slurm.read_record(out)["submissions"] else {}
    lines, failed = slurm.campaign_status(out, names, jobs, results.run_status, here=here)
    return lines, failed, jobs is not None


def print_status(directory, table=None, tool="campaigns/status"):
    """campaigns/status: one aligned line per row, then the SLURM ramp and figures jobs. Exit
    status 1 while a row has failed or been killed, 2 if ``directory`` is no folder or its
    table or record cannot be read, else 0."""
    if not os.path.isdir(os.path.abspath(directory)):
        print(f"{tool}: DIR {directory!r} is not a directory", file=sys.stderr)
        return driver.REFUSED
    try:
        lines, failed, reached = status_lines(directory, table)
    except (ValueError, OSError) as err:           # ParamError and SlurmError are ValueErrors
        print(f"{tool}: {err}", file=sys.stderr)
        return driver.REFUSED
    if not reached:
        print(f"{tool}: squeue cannot reach the SLURM controller: from the files only",
              file=sys.stderr)
    width = max((len(n) for n, _ in lines), default=0)
    for name, line in lines:
        print(f"{name:<{width}}  {line}")
    return driver.FAILED if failed else driver.DONE


def collect(directory):
    """The summary rows (lib.study.aggregate.summarise) of the chute runs directly in
    ``directory``, in file-name order."""
    rows = []
    for path in sorted(glob.glob(os.path.join(directory, "*.h5"))):
        if results.kind_of(path) != "run":
            continue
        run = h5schema.read_run(path)
        rows.append(aggregate.summarise(run, os.path.basename(path)[:-3]))
    return rows


def write_summary(directory, prefix=None, tool="campaigns/aggregate"):
    """campaigns/aggregate: PREFIX.csv and PREFIX.h5 (default DIR/summary) of every run of
    ``directory``, and PREFIX-replicas.csv where runs differ only in their seed. An unreadable
    file is named, one line each, and nothing is written (exit 2); exit 1 without runs."""
    bad = results.unreadable(directory)
    for err in bad:
        print(inputs.report(tool, err), file=sys.stderr)
    if bad:
        print(f"{tool}: refused: {len(bad)} unreadable file(s) in {directory}; nothing written",
              file=sys.stderr)
        return inputs.EXIT_BAD_INPUT
    rows = collect(directory)
    if not rows:
        print(f"{tool}: no run files in {directory}", file=sys.stderr)
        return driver.FAILED
    prefix = prefix or os.path.join(directory, "summary")
    aggregate.write_csv(prefix + ".csv", rows)
    h5schema.write_table(prefix + ".h5", rows, aggregate.COLUMNS)
    combined = aggregate.combine_replicas(rows)
    if any(r["R"] > 1 for r in combined):
        with open(prefix + "-replicas.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(combined[0]))
            w.writeheader()
            w.writerows(combined)
        print(f"{len(combined)} scenes, replicas combined -> {prefix}-replicas.csv")
    n_ok = sum(r["status"] == "complete" and r["steady"] == "steady" for r in rows)
    print(f"{len(rows)} runs ({n_ok} complete and steady) -> {prefix}.csv, {prefix}.h5")
    return driver.DONE
