"""The status of a campaign's rows on SLURM without accounting: the start and exit records
its tasks write, the queue, the result files (campaigns/status; lib.campaigns.slurm gathers
this module, slurmscripts and slurmqueue)."""
from __future__ import annotations

import os

from lib.campaigns.slurmqueue import (RUNNING, SlurmError, planning_jobs, queued_rows,
                                       read_record, sacct_states, task_ids, waited_for)

__all__ = ["parse_exit_record", "parse_start_record", "latest_exit", "signal_text", "EXIT_MEANING",
           "classify", "dependent_jobs", "campaign_status"]


def parse_exit_record(text):
    """{'exit': int, 'job': ..., 'array': ..., 'restarts': int, 'stop': ..., 'stage': ...,
    'end': ...} of an exit record written by a task's script (DIR/slurm/tasks/<name>.exit,
    fields :data:`EXIT_FIELDS`; ``stop`` and ``stage`` are '' where an older script wrote
    none)."""
    rec = dict(item.split("=", 1) for item in text.split() if "=" in item)
    if "exit" not in rec:
        raise SlurmError(f"exit record {text.strip()!r} has no exit=")
    rec["exit"] = int(rec["exit"])
    rec["restarts"] = int(rec.get("restarts") or 0)
    rec.setdefault("stop", "")
    rec.setdefault("stage", "")
    return rec

def parse_start_record(text):
    """{'job', 'array', 'restarts': int, 'start'} of the record a task's script writes when
    an attempt of a row starts (DIR/slurm/tasks/<name>.start)."""
    rec = dict(item.split("=", 1) for item in text.split() if "=" in item)
    rec["restarts"] = int(rec.get("restarts") or 0)
    return rec

def latest_exit(exit_record, start_record, task):
    """The exit record of task ``task`` (ARRAY_TASK) if it is that of the task's latest
    attempt, else None: a record of another submission's task, or of an attempt before the
    one that started last (SLURM's restart count, which a requeue raises), says nothing of
    how the row stands now."""
    if exit_record is None or exit_record.get("array") != task:
        return None
    if (start_record is not None and start_record.get("array") == task
            and start_record["restarts"] > exit_record["restarts"]):
        return None
    return exit_record

def signal_text(code):
    """'signal 9, SIGKILL' for a shell exit status 128 + 9 (a process killed by a signal)."""
    import signal as _signal
    n = code - 128
    try:
        return f"signal {n}, {_signal.Signals(n).name}"
    except ValueError:
        return f"signal {n}"

#: what chute.py's exit codes mean for a row that has no result file saying more
EXIT_MEANING = {2: "refused before it started (exit 2)", 3: "numerically broken (exit 3)",
                4: "interrupted with a checkpoint and not requeued (exit 4): submitting again "
                   "resumes it",
                5: "the result could not be written (exit 5: disk full?); once there is room, "
                   "submitting again writes it from the kept checkpoint"}

def classify(result_status, queued, exit_record=None, submitted=True, checkpoint=False,
             accounting=None, log=None, here=(False, None), started=True):
    """One row's status line (without its name).

    ``result_status``: the result file's status attribute (None if there is none);
    ``queued``: (state, reason) from squeue or None; ``exit_record``: the task's last exit
    record (:func:`parse_exit_record`) or None; ``submitted``: whether a task was ever
    submitted for it; ``checkpoint``: whether its checkpoint exists; ``accounting``: (state,
    exit code) from sacct if known; ``log``: its log file, named in failure lines; ``here``:
    (whether a process of this machine holds the run's lock, the time its checkpoint reached
    in t0 or None), for rows never submitted (a yade-batch directory); ``started``: whether
    the row's latest task wrote a start record, or had nothing to wait for (a task of an array
    with a dependency that never wrote one was cancelled before it began: what it waited for
    failed, --kill-on-invalid-dep). A complete result
    wins; then the queue (a failed or absent result of a row that is queued
    again is being retried); then what the result, the exit record or sacct say.
    """
    where = f" (log {log})" if log else ""
    if result_status == "complete":
        return "complete"
    if queued is not None:
        state, reason = queued
        if state in RUNNING:
            return "running"
        why = f" ({reason})" if reason and reason not in ("None", "(null)") else ""
        return f"pending{why}" if state != "SUSPENDED" else "pending (suspended)"
    if result_status is not None:
        return result_status if result_status.startswith("failed") else f"failed: {result_status}"
    if not submitted:           # a yade-batch directory's row: running here, or paused
        running, t_ckpt = here
        at = f" at t = {t_ckpt:.0f} t0" if t_ckpt is not None else ""
        if running:
            return f"running on this machine (last checkpoint{at or ': none yet'})"
        return (f"checkpointed{at}: running the table again on this machine resumes it"
                if checkpoint else "not submitted")
    kept = "; checkpoint kept: submitting again resumes it" if checkpoint else ""
    if exit_record is not None:
        code, stop = exit_record["exit"], exit_record.get("stop", "")
        if exit_record.get("stage") == "start":
            return "not run: its start state is not a steady flow (no law from it)"
        if exit_record.get("stage") == "setup":
            return f"failed: a --setup line failed (exit {code}), the run did not start{where}"
        if code == 0:
            return f"failed: task ended with exit 0 but no result file{where}"
        if code == 4 and stop in ("TERM", "INT"):
            # not the time limit's USR1: a user's scancel (SLURM requeues a preempted task
            # itself, and then the row is queued)
            return (f"cancelled (SIG{stop}, not the time limit): checkpoint kept, submitting "
                    f"again resumes it")
        if code == 4 and stop == "USR1":
            return (f"failed: stopped for the time limit with a checkpoint, but not requeued "
                    f"(exit 4): submitting again resumes it{where}")
        if code > 128:
            return f"killed ({signal_text(code)}: out of memory, or by hand?){kept}{where}"
        meaning = EXIT_MEANING.get(code, f"exit {code}")
        return f"failed: {meaning}{'' if code in (4, 5) else kept}{where}"
    if accounting:
        state, code = accounting
        return f"failed: {state} (exit {code}) without an exit record{kept}{where}"
    if not started and not checkpoint:
        # no start record of its task: SLURM cancelled it before it began (a dependency that
        # failed, --kill-on-invalid-dep) or a user did
        return "not run: its task never started (cancelled, or what it waited for failed)"
    return (f"failed: the task ended without a result or an exit record (killed: time limit, "
            f"memory or node failure?){kept}{where}")

def dependent_jobs(record):
    """[(label, job id, exit-record name)] of the ramp jobs, the planning job and the figures
    job: each ramp's latest job over all submissions (a later submission without --with-ramps
    does not hide the ramps submitted before), the latest planning job (campaigns/reproduce
    --slurm), then the latest figures job (or the study's aggregation and docs)."""
    ramps, final, label = {}, None, "aggregation and figures"
    for sub in record["submissions"]:
        ramps.update(sub.get("ramps", {}))
        if sub.get("final"):
            final = sub["final"]
            label = {"docs": "aggregation and docs", "aggregate": "aggregation"}.get(
                sub.get("note"), "aggregation and figures")
    jobs = [(f"ramp {n}", j, f"ramp-{n[:-3] if n.endswith('.h5') else n}")
            for n, j in sorted(ramps.items())]
    plans = planning_jobs(record)
    if plans:       # the latest: the earlier ones have planned their round
        jobs.append((f"planning, round {len(plans)}", plans[-1], f"plan-{plans[-1]}"))
    if final:
        jobs.append((label, final, "final"))
    return jobs

def campaign_status(out, names=None, jobs=None, result_status=None, accounting=sacct_states,
                    here=None):
    """[(label, status line)] of every row of campaign directory ``out`` and then of its
    latest submission's ramp and figures jobs, and whether anything failed.

    ``names``: the rows (default: the submission record's, else the result files in ``out``);
    ``jobs``: the queue (:func:`queue`; None when the scheduler cannot be reached: files only);
    ``result_status(path)``: a result file's status attribute or None (campaigns/status passes
    the h5schema reader; lib.campaigns.slurm itself reads no HDF5); ``here(path)``: (whether a run of
    that result is going on on this machine, its checkpoint's time or None) (:func:`classify`).
    """
    record = read_record(out)
    if names is None:
        names = record["rows"] or sorted(
            f[:-3] for f in os.listdir(out) if f.endswith(".h5") and not f.startswith("summary"))
    tids = task_ids(record)
    exits, began_of, waits = {}, {}, waited_for(record)
    for name, tid in tids.items():
        base = os.path.join(out, "slurm", "tasks", name)
        rec = parse_exit_record(open(base + ".exit").read()) if os.path.exists(
            base + ".exit") else None
        began = parse_start_record(open(base + ".start").read()) if os.path.exists(
            base + ".start") else None
        began_of[name] = began is not None and began.get("array") == tid
        rec = latest_exit(rec, began, tid)      # not an earlier submission's or attempt's
        if rec is not None:
            exits[name] = rec
    queue_of = {n: (s, r) for n, (_, s, r) in queued_rows(record, jobs or {}).items()}
    unknown = [tids[n] for n in names if n in tids and n not in queue_of and n not in exits]
    acct = accounting(set(unknown)) if unknown and accounting else {}
    lines, failed = [], False
    for name in names:
        path = os.path.join(out, name + ".h5")
        st = result_status(path) if result_status else None
        ckpt = os.path.exists(os.path.join(out, name + ".ckpt.npz"))
        line = classify(st, queue_of.get(name), exits.get(name), submitted=name in tids,
                        checkpoint=ckpt, accounting=acct.get(tids.get(name)),
                        log=os.path.join(out, "logs", name + ".log"),
                        here=here(path) if here and name not in tids else (False, None),
                        started=began_of.get(name, True) or not waits.get(name))
        if line == "not submitted" and st is None and jobs is None and name in tids:
            line = "unknown (the scheduler cannot be reached)"
        failed |= line.startswith(("failed", "killed"))
        lines.append((name, line))
    for label, jid, exit_name in dependent_jobs(record):
        if jobs is not None and jid in jobs:
            state, reason = jobs[jid]
            line = "running" if state in RUNNING else f"pending ({reason})"
        else:
            path = os.path.join(out, "slurm", "tasks", f"{exit_name}.exit")
            if os.path.exists(path):
                code = parse_exit_record(open(path).read())["exit"]
                line = ("complete" if code == 0 else f"killed ({signal_text(code)})"
                        if code > 128 else f"failed: exit {code}")
            elif jobs is None:
                line = "unknown (the scheduler cannot be reached)"
            else:
                line = "not run (its dependency failed: cancelled)"
        # a ramp or the figures failing is reported, but the rows decide the exit status
        lines.append((f"{label} (job {jid})", line))
    return lines, failed
