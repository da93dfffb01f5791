"""The study from its committed results, step by step: what campaigns/reproduce runs (its module
docstring says why each rule is there).

Decisions: which results folders the study has (:func:`folders`), which committed results are
damaged (:func:`damaged_committed`), the steps' command lines on this machine (:func:`steps`)
and on SLURM (:func:`slurm_steps`). The processes: :func:`run_step` (the step running now gets
a SIGTERM passed on), :func:`run_steps` (with the campaigns/keep watchers); :func:`drive` is the
command itself. Every step runs from the package's root, its paths relative to it.

Times are epoch seconds, rates particle-steps per second of one core.
"""
from __future__ import annotations

import os
import subprocess
import sys
import time

from lib.campaigns import driver
from lib.run import inputs
from lib.study import cost, results

__all__ = ["TOOL", "PY", "PAPER_TABLE", "CELL_TABLE", "CELL_DIR", "folders", "damaged_committed",
           "steps", "slurm_steps", "run_step", "run_steps", "drive"]

TOOL = "campaigns/reproduce"
PY = "/usr/bin/python3"
PAPER_TABLE = "campaigns/paper.table"
#: the longer-cell runs of the paper's table and their folder
CELL_TABLE, CELL_DIR = "campaigns/cell.table", "campaigns/results/cell"


def folders(table, directory):
    """The results folders of the study of ``table``: ``directory``, and for the paper's table
    the longer-cell runs' too."""
    return [directory] + ([CELL_DIR] if table == PAPER_TABLE else [])


def damaged_committed(dirs, tracked=results.tracked):
    """One line per committed result of the folders ``dirs`` that cannot be read
    (lib.study.results.unreadable; committed: ``tracked``, lib.study.results.tracked)."""
    lines = []
    for folder in dirs:
        if os.path.isdir(folder):
            lines += driver.committed_refusals(
                [(err.path, f"failed: unreadable result ({err.reason})")
                 for err in results.unreadable(folder)], tracked)
    return lines


def _campaign(name, *args):
    return driver.script(name, *args, python=PY, root="")


def steps(table, directory, until, rate, dry_run, to_targets=False):
    """[(name, command)] of the campaign, in order: the table's runs, the friction laws, for
    the paper's table the longer-cell runs; each within the sitting ``until`` (epoch s, or
    None) at ``rate``."""
    sit = driver.until_args(until, rate)
    dry = ["--dry-run"] if dry_run else []
    out = [("runs", _campaign("run", table, "--out", directory, *sit, *dry)),
           ("friction laws", _campaign("friction", "--table", table, "--dir", directory,
                                       *sit, *dry) + (["--to-targets"] if to_targets else []))]
    if table == PAPER_TABLE:
        out.append(("longer-cell runs", _campaign("run", CELL_TABLE, "--out", CELL_DIR,
                                                  *sit, *dry)))
    return out


def slurm_steps(table, directory, site, dry_run=False, no_docs=False, law_settings=None):
    """The commands of --slurm, in order: the longer-cell runs (the paper's table), then the
    study's first round with its planning job (campaigns/friction --slurm --to-targets
    --docs) on the ``site`` (lib.campaigns.driver.Site)."""
    dry = ["--dry-run"] if dry_run else []
    out = []
    if table == PAPER_TABLE:
        out.append(_campaign("run", CELL_TABLE, "--out", CELL_DIR, "--slurm", *site.args(),
                             *dry))
    out.append(_campaign("friction", "--table", table, "--dir", directory, "--slurm",
                         "--to-targets", "--docs", "aggregate" if no_docs else "study",
                         *site.args())
               + (["--law-settings", law_settings] if law_settings else []) + dry)
    return out


class _Child:
    """The step running now, to pass a SIGTERM on to (it checkpoints its jobs)."""

    proc = None


def run_step(cmd):
    """Run one step from the package's root; its exit status."""
    _Child.proc = subprocess.Popen(cmd, cwd=driver.ROOT)
    try:
        return _Child.proc.wait()
    finally:
        _Child.proc = None


def run_steps(named_steps, dirs, commit=False):
    """Run ``named_steps`` [(name, command)] in order, with (``commit``) a campaigns/keep
    watcher on each folder of ``dirs`` that commits each finished result within a minute.
    Exit status: 2 if a step refused, 4 if interrupted (the running step gets SIGTERM and
    checkpoints its jobs), else the first failure's (after a failed 'runs' step nothing
    else runs: what follows starts from them), 0 if none."""
    watchers, status = [], 0
    # the watchers follow a placeholder process that ends with the campaign's steps
    campaign = subprocess.Popen(["sleep", "2147483647"]) if commit else None
    for folder in dirs if commit else []:
        os.makedirs(folder, exist_ok=True)
        watchers.append(subprocess.Popen(_campaign("keep", folder, "--commit", "--watch", "60",
                                                   "--while-pid", str(campaign.pid)),
                                         cwd=driver.ROOT))
    try:
        with driver.sigterm_as_interrupt():
            for name, cmd in named_steps:
                code = run_step(cmd)
                if code == driver.REFUSED:
                    print(f"{TOOL}: the {name} refused (above): nothing regenerated",
                          file=sys.stderr)
                    return driver.REFUSED
                if code == driver.INTERRUPTED:
                    return driver.INTERRUPTED
                if code and name == "runs":     # what follows starts from these runs
                    return code
                status = status or code
    except KeyboardInterrupt:
        if _Child.proc is not None:
            driver.stop(_Child.proc)            # its jobs checkpoint
            _Child.proc.wait()
        print(f"{TOOL}: interrupted: the running jobs checkpointed; nothing regenerated (the "
              f"command again resumes them)", file=sys.stderr)
        return driver.INTERRUPTED
    finally:
        if campaign is not None:    # the watchers make a last pass and end
            campaign.kill()
            campaign.wait()
            for w in watchers:
                w.wait()
    return status


def drive(table=PAPER_TABLE, directory="campaigns/results/paper", *, commit=False, until=None,
          rate=cost.RATE, dry_run=False, to_targets=False, slurm=False, site=driver.Site(),
          no_docs=False, law_settings=None):
    """campaigns/reproduce (its docstring): refuse a missing table, a bad deadline ``until``
    (HH:MM or +MINUTES) or a damaged committed result, in one line each, before anything runs;
    then submit the study to SLURM (``slurm``), or say each step's plan (``dry_run``), or run
    the steps and regenerate the docs. ``rate``: particle-steps/s of one core, for the
    sitting. Exit status: 0, 1 a job failed (the docs regenerated), 2 refused, 4 interrupted.
    Works from the package's root."""
    os.chdir(driver.ROOT)
    if not os.path.isfile(table):
        return driver.refuse(TOOL, f"TABLE={table!r} is not a file")
    try:
        deadline = driver.deadline(until, time.time())
    except ValueError as err:
        return driver.refuse(TOOL, err)
    dirs = folders(table, directory)
    problems = damaged_committed(dirs)
    for line in problems:
        driver.refuse(TOOL, line)
    if problems:
        print(f"{TOOL}: nothing run, nothing regenerated", file=sys.stderr)
        return driver.REFUSED

    if slurm:
        if until or commit:
            return driver.refuse(TOOL, "--until and --commit are for this machine; on SLURM "
                                       "the jobs' time limits come from their costs")
        for cmd in slurm_steps(table, directory, site, dry_run, no_docs, law_settings):
            code = run_step(cmd)
            if code:
                return code
        return driver.DONE
    if dry_run:
        for name, cmd in steps(table, directory, deadline, rate, True, to_targets):
            print(f"== {name}: {' '.join(cmd[1:])}", flush=True)
            if run_step(cmd) == driver.REFUSED:
                return driver.REFUSED
        print(f"== then: campaigns/aggregate {directory}; analysis/study_docs.py "
              f"{directory} (docs/study.md, docs/study/, docs/benchmark.md's replica table)")
        return driver.DONE

    if subprocess.run([os.path.join(driver.ROOT, "tools", "ensure-deps")]).returncode:
        return driver.FAILED
    status = run_steps(steps(table, directory, deadline, rate, False, to_targets), dirs, commit)
    if status in (driver.REFUSED, driver.INTERRUPTED):
        return status
    code = run_step(_campaign("aggregate", directory))
    if code:
        print(f"{TOOL}: campaigns/aggregate {directory} failed: nothing regenerated",
              file=sys.stderr)
        return inputs.EXIT_BAD_INPUT if code == 2 else driver.FAILED
    code = run_step([PY, "analysis/study_docs.py", directory])
    if code:
        return code
    print(f"docs/study.md and docs/study/ regenerated from {directory} (exit status {status}: "
          f"non-zero if a job failed)")
    return status
