"""A campaign table run resumably into one results folder: what campaigns/run decides for each
row and how it runs them, by yade-batch on this machine or as a SLURM job array (its module
docstring says why each rule is there).

Decisions are functions of the table and the results folder: the rows and their names
(:func:`read_rows`), whether the folder can be given to yade-batch (:func:`check_out`), what
becomes of each row: run, skipped, left to another driver or to its queued task, its earlier
result moved aside (:func:`sort_rows`), which rows fit in a sitting (:func:`in_sitting`) and how
each ended (:func:`ending`). The processes are :func:`run_local` (yade-batch in its own process
group) and :func:`run_slurm`; :func:`drive` is the command itself.

Times are epoch seconds, costs core-seconds, rates particle-steps per second of one core.
"""
from __future__ import annotations

import dataclasses
import os
import shutil
import subprocess
import sys
import time

from lib.campaigns import batch, driver, sitting, slurm
from lib.physics import params
from lib.run import h5schema, runcontrol
from lib.study import cost, results

__all__ = ["TOOL", "Row", "Sorting", "SlurmRequest", "read_rows", "check_out", "sort_rows",
           "yade_job", "in_sitting", "ending", "claim_rows", "free_rows", "slurm_queued", "move_aside",
           "run_local", "run_slurm", "drive"]

TOOL = "campaigns/run"


@dataclasses.dataclass(frozen=True)
class Row:
    """One row of a table: its line ``number``, its cells ``row`` ({column: text}, a relative
    ``init`` made absolute), its validated parameters ``params`` and its result's ``name``
    (DIR/<name>.h5, lib.campaigns.batch.job_name)."""

    number: int
    row: dict
    params: dict
    name: str


def read_rows(table):
    """Every :class:`Row` of ``table``, each validated before any job starts: ValueError (or
    lib.physics.params.ParamError) in one line naming the table, the line and the parameter, a
    row that sets ``out`` (campaigns/run names results), or the names rows give twice."""
    rows = []
    for number, row in batch.read_table(table):
        if "out" in row:
            raise params.ParamError("tables must not set `out`: campaigns/run names results")
        try:
            p = batch.job_params(row)
        except params.ParamError as err:
            raise params.ParamError(f"{table}:{number}: {err}") from None
        if p["init"]:       # jobs run inside DIR: a start state is named from here
            p["init"] = os.path.abspath(p["init"])
            batch.table_path(p["init"])
            row = dict(row, init=repr(p["init"]))
        rows.append(Row(number, row, p, batch.job_name(row, p)))
    names = [r.name for r in rows]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"rows give the same run twice: {dup}")
    return rows


def check_out(out, local=True, root=driver.ROOT):
    """Refuse (ValueError, the whole one-line reason) a results folder ``out`` (absolute) that
    a table cannot hold, or, for yade-batch (``local``), a package ``root`` whose path a
    shell would split (yade-batch puts the script's path into a shell line unquoted)."""
    try:
        batch.table_path(out)
    except ValueError as err:
        raise ValueError(f"--out: {err}") from None
    if local and not batch.shell_word(root):
        raise ValueError(f"the package's path {root!r} may hold only letters, digits and "
                         f"_./+,:=@%- (yade-batch puts the script's path into a shell line "
                         f"unquoted)")


def yade_job(row, path):
    """The yade-batch row of ``row`` (a :class:`Row`) whose result is ``path``: explicit values
    (YADE's table reader evaluates the default it puts for ``*``, which fails for a number:
    "eval() arg 1 must be a string"), its name as ``description``, ``resume=1``."""
    p = row.params
    job = {k: (repr(p[k]) if k in p else v) for k, v in row.row.items() if k != "description"}
    job.update(description=row.name, out=repr(path), resume="1")
    return job


@dataclasses.dataclass
class Sorting:
    """What becomes of a table's rows: ``pending`` [(name, result path, yade-batch row,
    parameters)] to run, in table order; ``skipped`` names whose complete result exists with
    the same parameters; ``moves`` [(name, path, status)] earlier results to set aside before
    their row runs again (failed, unreadable or made with other parameters); ``lines`` what is
    said of the rows left to a queued task or another driver."""

    pending: list
    skipped: list
    moves: list
    lines: list


def sort_rows(rows, out, queued=None, elsewhere=(), status=results.run_status,
              differing=None):
    """The :class:`Sorting` of ``rows`` [:class:`Row`] in the results folder ``out``: a row
    whose SLURM task is ``queued`` ({name: (task, state)}) or that another campaigns/run holds
    (``elsewhere``, names) is left to it; one whose result is complete with the same
    parameters (``differing(path, params)``: lib.physics.params.differing_params of its
    attributes) is skipped; any other earlier result (``status(path)``,
    lib.study.results.run_status) is moved aside and its row runs again."""
    queued = queued or {}
    if differing is None:
        def differing(path, p):
            return params.differing_params(h5schema.read_run(path).attrs, p)
    s = Sorting([], [], [], [])
    for r in rows:
        if r.name in queued:
            task, state = queued[r.name][:2]
            s.lines.append(f"  queued {r.name}: task {task} {state.lower()}, left alone")
            continue
        if r.name in elsewhere:
            s.lines.append(f"  being run by another campaigns/run: {r.name} (left to it)")
            continue
        path = os.path.join(out, r.name + ".h5")
        st = status(path)
        if st == "complete":
            differs = differing(path, r.params)
            if not differs:
                s.skipped.append(r.name)
                continue
            # same name, other physics (a default changed since): keep it aside, run again
            st = f"complete but with other parameters {differs}"
        if st is not None:
            s.moves.append((r.name, path, st))
        s.pending.append((r.name, path, yade_job(r, path), r.params))
    return s


def in_sitting(pending, cores, seconds_left, cost_left=batch.cost_left, rate=cost.RATE):
    """(the ``pending`` jobs [(name, path, job, params)] that can end within ``seconds_left``
    on ``cores`` cores at ``rate`` particle-steps/s, the lines naming the others): each job's
    ``cost_left(params, path, rate)`` (core-seconds: lib.campaigns.batch.cost_left) scheduled in
    table order (lib.campaigns.sitting.fit_in_sitting)."""
    costs = [cost_left(p, path, rate) for _, path, _, p in pending]
    take = sitting.fit_in_sitting(costs, cores, seconds_left)
    lines = ["  " + sitting.left_line(job[0], left) for job, left, ok in zip(pending, costs, take)
             if not ok]
    return [job for job, ok in zip(pending, take) if ok], lines


def ending(pending, out, stopped, status=results.run_status):
    """How each of ``pending`` [(name, path, job)] ended once yade-batch returned: (failed
    [(name, why, log path)], paused [names]). A row without a complete result failed, unless
    the deadline ``stopped`` it with a checkpoint (paused: the table again resumes it); a
    checkpoint without a deadline is an interruption, said so."""
    failed, paused = [], []
    for name, path, _ in pending:
        st = status(path)
        if st == "complete":
            continue
        if st is None and os.path.exists(h5schema.checkpoint_sidecar(path)):
            if stopped:
                paused.append(name)
                continue
            st = "interrupted, checkpoint kept: running the table again resumes it"
        failed.append((name, st or "no result file", os.path.join(out, "logs", name + ".log")))
    return failed, paused


def claim_rows(out, names, look_only):
    """The rows of ``names`` that another campaigns/run on ``out`` is running: each driver
    holds the lock DIR/logs/<name>.lock (lib.run.runcontrol) of every row it takes, for its whole
    life (but those it will not run: :func:`free_rows`), so that two drivers on one folder (campaigns/friction runs several at once, each on
    its own rows) never run, log or judge the same row. ``look_only`` (a dry run, SLURM) takes
    no lock and only reports."""
    elsewhere = set()
    for name in names:
        lock = os.path.join(out, "logs", name)
        if look_only:
            if runcontrol.lock_held(lock):
                elsewhere.add(name)
            continue
        try:
            runcontrol.hold_lock(lock)
        except OSError:
            elsewhere.add(name)
    return elsewhere


def free_rows(out, names, running):
    """Release the locks this driver took (:func:`claim_rows`) on the rows of ``names`` it will
    not run (``running``: the names it will): complete rows, and those left for the next
    sitting, which another campaigns/run on ``out`` may then take while this one runs."""
    for name in set(names) - set(running):
        runcontrol.release_lock(os.path.join(out, "logs", name))


def slurm_queued(out, dry_run):
    """{row name: (task id, state)} of this directory's rows still queued or running."""
    record = slurm.read_record(out)
    if not record["submissions"]:
        return {}
    jobs = slurm.queue()
    if jobs is None:
        if dry_run:
            return {}
        raise slurm.SlurmError("squeue cannot reach a SLURM controller (is this a login node "
                               "of the cluster, SLURM_CONF set?)")
    return {n: (t, s) for n, (t, s, _) in slurm.queued_rows(record, jobs).items()}


def move_aside(moves, out, dry_run=False):
    """Move each earlier result of ``moves`` [(name, path, status)] to DIR/failed/ (never
    deleted), saying so; a dry run moves nothing."""
    for name, path, st in moves:
        if not dry_run:
            keep = os.path.join(out, "failed", f"{name}.{time.strftime('%Y%m%dT%H%M%S')}.h5")
            os.makedirs(os.path.dirname(keep), exist_ok=True)
            shutil.move(path, keep)
            print(f"earlier result of {name} ({st}) moved to {keep}")


def run_local(pending, out, cores, deadline=None, until=""):
    """Run ``pending`` [(name, path, yade-batch row)] by yade-batch on ``cores`` cores in
    ``out`` (logs in DIR/logs/), every listener on loopback; at ``deadline`` (epoch s; its
    option text ``until``) SIGTERM to the running jobs (they checkpoint). Exit status: 0, 1 if
    a job failed, 4 if interrupted (Ctrl-C or SIGTERM: the jobs checkpoint)."""
    # yade-batch runs each job through an unquoted `sh -c` line holding the table's and the
    # log's paths: both are given relative to DIR (its working directory), so that no
    # character of DIR reaches a shell (the script's path is checked by check_out)
    table = os.path.join(out, f"jobs-{os.getpid()}.table")
    batch.write_table(table, [job for _, _, job in pending])
    for name, _, _ in pending:      # yade-batch truncates a job's log: keep an earlier attempt's
        driver.keep_log(os.path.join(out, "logs", name + ".log"))
    env = dict(os.environ, PYTHONPATH=os.path.join(driver.ROOT, "tools", "loopback")
               + (":" + os.environ["PYTHONPATH"] if os.environ.get("PYTHONPATH") else ""))
    env.pop("YADE_BATCH", None)
    cmd = ["yade-batch", "-j", str(cores), "--job-threads", "1", "--disable-pynotify",
           "--log", os.path.join("logs", "@.log"), "--plot-update", "0",
           os.path.basename(table), os.path.join(driver.ROOT, "yade_scripts", "chute.py")]
    print(f"running in {out}: " + " ".join(cmd), flush=True)
    # its own process group: at the deadline yade-batch and its jobs get SIGTERM together
    proc = subprocess.Popen(cmd, cwd=out, env=env, stdin=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    broken = driver.watch_stderr(proc)
    stopped = False
    try:
        with driver.sigterm_as_interrupt():
            while proc.poll() is None:
                if deadline is not None and time.time() >= deadline:
                    print(f"{TOOL}: --until {until} reached: SIGTERM to the running jobs "
                          f"(they checkpoint)", flush=True)
                    driver.stop_group(proc)
                    stopped = True
                    break
                if broken:          # a job's thread died: yade-batch would wait for it forever
                    time.sleep(2)   # the rest of its traceback
                    print(f"{TOOL}: yade-batch failed ({broken[-1]}): SIGTERM to the running "
                          f"jobs (they checkpoint)", file=sys.stderr, flush=True)
                    driver.stop_group(proc)
                    break
                time.sleep(0.5)
    except KeyboardInterrupt:       # Ctrl-C or SIGTERM: the jobs are in their own group
        print(f"{TOOL}: interrupted: SIGTERM to the running jobs (they checkpoint; running the "
              f"table again resumes them)", file=sys.stderr, flush=True)
        driver.stop_group(proc)
        os.remove(table)
        return driver.INTERRUPTED
    os.remove(table)

    failed, paused = ending(pending, out, stopped)
    for name in paused:
        print(f"  stopped at the deadline with a checkpoint: {name} (running the table again "
              f"on this machine resumes it)")
    if failed:
        print(f"{len(failed)} of {len(pending)} jobs failed:", file=sys.stderr)
        for name, st, log in failed:
            print(f"  FAILED {name}: {st} (log {log})", file=sys.stderr)
        return driver.FAILED
    print(f"all {len(pending) - len(paused)} jobs complete in {out}"
          + (f", {len(paused)} checkpointed at the deadline" if paused else ""))
    return driver.DONE


@dataclasses.dataclass(frozen=True)
class SlurmRequest:
    """campaigns/run --slurm's options: the ``site`` (lib.campaigns.driver.Site); ``time``, a
    task's SLURM time limit (text, or None: from the longest row's cost); ``array_limit``
    tasks at once; ``pack`` rows per task; ``ramp`` the theta ramp after each row at its
    slope (dict theta, to, rate, window: deg, deg, deg/t0, t0; None: no ramps) and its
    ``ramp_time``; ``figures`` the aggregation and figures after everything; ``steady_start``
    a row runs only if its init= start is a steady flow by then."""

    site: driver.Site = driver.Site()
    time: str | None = None
    array_limit: int | None = None
    pack: int = 1
    ramp: dict | None = None
    ramp_time: str | None = None
    figures: bool = False
    steady_start: bool = False


def run_slurm(req, table, out, rows, pending, dry_run=False):
    """The --slurm path: plan, print or submit, record (lib/campaigns/slurm.py); ``rows`` every
    :class:`Row` of ``table``, ``pending`` [(name, path, yade-batch row)] those to submit.
    Exit status."""
    site = req.site
    try:
        if any(ch.isspace() for ch in driver.ROOT):
            raise slurm.SlurmError(f"the package's path {driver.ROOT!r} must not contain blanks")
        lim = slurm.limits([(r.name, r.params) for r in rows], {n for n, _, _ in pending},
                           req.time, req.ramp, ramp_time_text=req.ramp_time)
        time_s, lead = lim["time_s"], lim["lead_s"]
        stamp = slurm.stamp()
        names = [name for name, _, _ in pending]
        jobs_table, steps = slurm.plan(
            root=driver.ROOT, out=out, stamp=stamp, pending=names,
            all_names=[r.name for r in rows], time_s=time_s, lead_s=lead,
            array_limit=req.array_limit, partition=site.partition, extra=site.sbatch_args,
            setup=site.setup, python=sys.executable, ramps=lim["ramps"],
            ramp_time_s=lim["ramp_time_s"], figures=req.figures, pack=req.pack,
            steady_starts=[job.get("init", "").strip("'\"") or "" for _, _, job in pending]
            if req.steady_start else None)
    except (slurm.SlurmError, ValueError) as err:
        return driver.refuse(TOOL, err)
    print(f"SLURM: --time {slurm.format_time(time_s)}, SIGUSR1 {lead} s before it "
          f"(checkpoint, requeue, resume)"
          + (f"; {req.pack} rows per task" if req.pack > 1 else "")
          + (f"; ramps --time {slurm.format_time(max(lim['ramp_time_s'].values()))} at most "
             f"(each its own)" if lim["ramp_time_s"] else ""))
    print("jobs and dependencies:\n" + (slurm.graph_text(steps, names, req.pack) or "  none"))
    if dry_run:
        if pending:
            print(f"\n# {jobs_table}")
            for name, _, job in pending:
                print("#   " + " ".join(f"{k}={v}" for k, v in job.items()))
        for key, path, render, deps in steps:
            ids = {k: f"<{k}>" for k in ("array", *(s[0] for s in steps))}
            print(f"\n# {path}\n{render(ids)}")
        return driver.DONE
    if not steps:
        return driver.DONE
    os.makedirs(os.path.join(out, "slurm", "tasks"), exist_ok=True)
    after = next((x.split("=", 1)[1] for x in site.sbatch_args
                  if x.startswith("--dependency=")), None)
    if pending:
        batch.write_table(jobs_table, [job for _, _, job in pending])
        for name in names:          # a task appends to its log: keep an earlier attempt's
            driver.keep_log(os.path.join(out, "logs", name + ".log"))
    all_names = [r.name for r in rows]
    try:
        ids = slurm.submit_plan(steps)
    except slurm.SlurmError as err:
        ids = getattr(err, "submitted", {})
        slurm.record_submission(out, stamp, all_names, names if "array" in ids else [],
                                ids, os.path.abspath(table), req.pack, after)
        print(f"{TOOL}: {err} (submitted before it: {ids or 'nothing'})", file=sys.stderr)
        return driver.FAILED
    slurm.record_submission(out, stamp, all_names, names, ids, os.path.abspath(table),
                            req.pack, after)
    print("submitted: " + ", ".join(f"{k} {v}" for k, v in ids.items())
          + f"; follow with campaigns/status {out}")
    return driver.DONE


def drive(table, out, *, cores=2, until=None, rate=cost.RATE, dry_run=False, slurm_req=None):
    """campaigns/run (its docstring): validate every row and option (a bad one is refused in
    one line, exit 2, before anything is moved or run), sort the rows, refuse to move a
    committed result, move the others aside, then run the pending rows here (``cores`` at
    once, within the sitting ``until``: HH:MM, +MINUTES or a driver's @EPOCH) or submit them
    (``slurm_req``, a :class:`SlurmRequest`). ``rate``: particle-steps/s of one core, for the
    sitting. Exit status: 0, 1 a job failed, 2 refused, 4 interrupted. The rows' locks are
    released on return."""
    try:
        return _drive(table, out, cores, until, rate, dry_run, slurm_req)
    finally:
        runcontrol.release_all()        # the rows' locks (the kernel drops them on any exit)


def _drive(table, out, cores, until, rate, dry_run, slurm_req):
    if until is not None and slurm_req is not None:
        return driver.refuse(TOOL, "--until is for this machine; on SLURM give --time")
    try:
        deadline = driver.deadline(until, time.time())
    except ValueError as err:
        return driver.refuse(TOOL, err)
    out = os.path.abspath(out)
    try:
        check_out(out, local=slurm_req is None)
        rows = read_rows(table)
    except (ValueError, OSError) as err:
        return driver.refuse(TOOL, err)
    names = [r.name for r in rows]
    queued = {}
    if slurm_req is not None:
        try:
            queued = slurm_queued(out, dry_run)
        except slurm.SlurmError as err:
            return driver.refuse(TOOL, err)
    if not dry_run:
        os.makedirs(os.path.join(out, "logs"), exist_ok=True)
    elsewhere = claim_rows(out, names, dry_run or slurm_req is not None)
    s = sort_rows(rows, out, queued, elsewhere)
    for line in s.lines:
        print(line)
    # a committed result is never moved behind the user's back: say what is wrong with it
    # and how to restore it or run it again, before anything is moved or run
    refusals = driver.committed_refusals([(path, st) for _, path, st in s.moves])
    for line in refusals:
        driver.refuse(TOOL, line)
    if refusals:
        return driver.REFUSED
    move_aside(s.moves, out, dry_run)
    print(f"{len(rows)} jobs: {len(s.skipped)} already complete, {len(s.pending)} to run"
          + (f", {len(elsewhere)} being run by another campaigns/run" if elsewhere else ""))
    for name in s.skipped:
        print(f"  skip {name}")
    pending = s.pending
    if deadline is not None:
        pending, lines = in_sitting(pending, cores, deadline - time.time(), rate=rate)
        for line in lines:
            print(line)
    pending = [j[:3] for j in pending]
    if not dry_run and slurm_req is None:
        free_rows(out, names, [name for name, _, _ in pending])
    if slurm_req is not None:
        return run_slurm(slurm_req, table, out, rows, pending, dry_run)
    if dry_run or not pending:
        for name, _, _ in pending:
            print(f"  would run {name}")
        return driver.DONE
    return run_local(pending, out, cores, deadline, until)
