"""The stopping staircases of campaigns/stopping: which steady flows they start from (a table
of ``init`` paths), what is left to run (lib.study.stopping.plan, made again after every step)
and the command itself, run on this machine through the friction laws' job queue
(lib.campaigns.lawrounds.run_queue: a step starts when the one above it has ended, two
staircases side by side on two cores).

Times are epoch seconds, costs core-seconds, rates particle-steps per second of one core.
"""
from __future__ import annotations

import os
import time

from lib.campaigns import batch, driver, lawrounds
from lib.study import cost, results, stopping

__all__ = ["TOOL", "origins", "plan_all", "drive"]

TOOL = "campaigns/stopping"


def origins(table):
    """[(path, root attributes)] of the steady flows the staircases of ``table`` start from:
    its rows' ``init`` (a path from the package's root), in table order. ValueError in one
    line naming the row and what is wrong with it."""
    from lib.run import h5schema
    out = []
    for number, row in batch.read_table(table):
        path = row.get("init", "*").strip("'\"")
        if path == "*":
            raise ValueError(f"{table}:{number}: every row needs an init= steady flow")
        full = os.path.join(driver.ROOT, path)
        if not os.path.exists(full):
            raise ValueError(f"{table}:{number}: init={path}: no such file")
        if not results.complete(full):
            _, status, attrs = results.state(full)
            why = results.why_unusable(attrs or {"status": status})
            raise ValueError(f"{table}:{number}: init={path} is not a steady chute result ({why})")
        out.append((path, h5schema.read_run(full).attrs))
    if not out:
        raise ValueError(f"{table}: no rows")
    return out


def plan_all(starts, directory):
    """Every step of every staircase from ``starts`` [(path, attrs)] as far as the results
    in ``directory`` go, then each one's next step: [Job]."""
    return [job for path, attrs in starts for job in stopping.plan(path, attrs, directory)]


def drive(table, directory=None, *, jobs=2, until=None, rate=cost.RATE, dry_run=False):
    """campaigns/stopping (its docstring): check the table and options (a bad one is refused
    in one line before any work), plan, list, and run the steps here, ``jobs`` at once, within
    the sitting ``until`` (HH:MM, +MINUTES). Exit status: 0, 1 a step failed, 2 refused, 4
    interrupted."""
    try:
        if jobs < 1:
            raise ValueError(f"--jobs must be at least 1, got {jobs}")
        deadline = driver.deadline(until, time.time(), announce=False)
        starts = origins(table)
    except (ValueError, OSError) as err:
        return driver.refuse(TOOL, err)
    os.chdir(driver.ROOT)
    if directory is None:
        directory = os.path.join("campaigns", "results",
                                 os.path.splitext(os.path.basename(table))[0])
    directory = os.path.relpath(os.path.abspath(directory), driver.ROOT)
    planned = plan_all(starts, directory)
    todo, kept_failed = lawrounds.pending(planned, directory)
    print("\n".join(lawrounds.plan_lines(planned, todo, kept_failed)), flush=True)
    if dry_run:
        return driver.DONE
    os.makedirs(directory, exist_ok=True)
    return lawrounds.run_queue(
        todo, kept_failed,
        lambda started: lawrounds.pending(plan_all(starts, directory), directory, started),
        directory, jobs, deadline, rate, tool=TOOL)
