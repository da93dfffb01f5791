"""Campaign tables on a SLURM cluster: one job-array task per table row, dependent jobs, status.

``campaigns/run TABLE --out DIR --slurm`` validates and names the rows exactly as the
yade-batch path does, writes the pending rows to a yade-batch table of this submission
(DIR/slurm/jobs-<stamp>.table) and submits one array (:func:`array_script`). Array task i runs
line i + 2 of that table as yade-batch runs a line: ``YADE_BATCH=TABLE:LINE`` with the job
directory DIR as working directory, ``chute.py`` through ``tools/yade`` (listeners on loopback),
one thread, its output appended to DIR/logs/<name>.log. The parameter values therefore reach
chute.py through YADE's own table reader, as under yade-batch, including ``resume=1`` and ``out``.

Preemption and time limits. ``--signal=B:TERM@LEAD`` has SLURM send SIGTERM to the batch
shell LEAD seconds before the time limit; the shell passes it on to chute.py, which finishes its
chunk, checkpoints and exits 4; the shell then requeues its own task (``scontrol requeue``),
and the task starts again with ``resume=1`` from the checkpoint. The shell, not chute.py, is
signalled because ``--signal`` without ``B:`` and ``scancel --signal=TERM`` without ``--batch``
or ``--full`` reach only job steps, and a task without ``srun`` has none (tested: nothing is
signalled). Some deliveries (``scancel --full``, preemption) signal every process of the job;
chute.py takes a second SIGTERM as "kill at once", so the shell passes the signal on only if
chute.py has not reported one of its own in the log within :data:`FORWARD_WAIT` s.

No accounting is assumed (a cluster without slurmdbd has no ``sacct``; the one-node test cluster
has none): ``campaigns/status`` classifies a row from its result file, ``squeue`` (pending,
running) and the exit record each task writes when it ends (DIR/slurm/tasks/<name>.exit).
``sacct`` is used only to name how a task ended that wrote no exit record (time limit, memory),
when it works.
"""
from __future__ import annotations

import json
import math
import os
import re
import shlex
import subprocess
import time

from . import batch
from .runcontrol import STOP_MARK

__all__ = ["parse_time", "format_time", "array_spec", "checkpoint_lead", "choose_time", "limits",
           "array_script", "ramp_script", "final_script", "submit", "parse_squeue",
           "parse_jobcomp", "parse_exit_record", "classify", "wall_time", "queue",
           "SlurmError"]

#: seconds the batch shell waits after a SIGTERM for chute.py's own report of one before it
#: passes the signal on (a duplicate would kill chute.py without a checkpoint)
FORWARD_WAIT = 2
#: what chute.py and ramp.py print on their first SIGTERM: lib.runcontrol.STOP_MARK
#: least checkpoint lead, s: YADE start, the scene's last chunk and the checkpoint write
MIN_LEAD = 120
#: SLURM's largest --signal time, s
MAX_LEAD = 65535

QUEUED = {"PENDING", "REQUEUED", "REQUEUE_HOLD", "REQUEUE_FED", "CONFIGURING", "RESV_DEL_HOLD",
          "SUSPENDED", "RESIZING", "SIGNALING", "STAGE_OUT"}
RUNNING = {"RUNNING", "COMPLETING"}


class SlurmError(ValueError):
    """Bad SLURM option or an sbatch/squeue failure; the message names what and the value."""


_TIME = re.compile(r"^(?:(\d+)-)?(\d+)(?::(\d+))?(?::(\d+))?$")


def parse_time(text):
    """Seconds of a SLURM time limit: ``M``, ``M:S``, ``H:M:S``, ``D-H``, ``D-H:M``, ``D-H:M:S``
    (sbatch --time's formats). Raises SlurmError naming the value otherwise."""
    m = _TIME.match(str(text).strip())
    if not m:
        raise SlurmError(f"--time {text!r} is not a SLURM time (M, M:S, H:M:S, D-H, D-H:M, D-H:M:S)")
    d, a, b, c = m.groups()
    a, b, c = int(a), (int(b) if b else None), (int(c) if c else None)
    if d is None:
        if b is None:
            s = 60 * a
        elif c is None:
            s = 60 * a + b
        else:
            s = 3600 * a + 60 * b + c
    else:
        s = 86400 * int(d) + 3600 * a + 60 * (b or 0) + (c or 0)
    if s <= 0:
        raise SlurmError(f"--time {text!r} must be positive")
    return s


def format_time(seconds):
    """``D-HH:MM:SS`` of a time limit in seconds, rounded up to the minute (SLURM's resolution)."""
    m = math.ceil(seconds / 60)
    return f"{m // 1440}-{m % 1440 // 60:02d}:{m % 60:02d}:00"


def array_spec(n, limit=None):
    """``--array`` of n tasks (indices 0 … n-1), at most ``limit`` running at once."""
    if n < 1:
        raise SlurmError(f"an array needs at least one task, got {n}")
    if limit is not None and limit < 1:
        raise SlurmError(f"--array-limit must be at least 1, got {limit}")
    spec = "0" if n == 1 else f"0-{n - 1}"
    return spec + (f"%{limit}" if limit else "")


def checkpoint_lead(chunk_s):
    """Seconds before the time limit at which SIGTERM is sent, from the longest chunk wall time
    ``chunk_s`` (s) of the rows (chute.py checks for a signal between chunks of progressEvery *
    tEnd, then writes its checkpoint): twice the chunk, plus a minute for the checkpoint and a
    late signal, at least :data:`MIN_LEAD`."""
    return int(min(MAX_LEAD, max(MIN_LEAD, math.ceil(2 * chunk_s + 60))))


def choose_time(cost_s, lead_s, margin=1.25, site_max_s=None):
    """Time limit (s) for tasks costing at most ``cost_s`` (s at the tEnd cap, campaigns/estimate):
    ``margin`` times the cost plus the checkpoint lead and 5 minutes of start-up, rounded up to
    5 minutes, and not above ``site_max_s``. A limit below a row's cost is not fatal: the task
    is stopped with a checkpoint, requeued and resumed, losing about ``lead_s`` each time."""
    s = math.ceil((margin * cost_s + lead_s + 300) / 300) * 300
    return min(s, site_max_s) if site_max_s else s


def _sbatch_header(job_name, output, time_s, partition, extra, more=()):
    lines = ["#!/bin/sh", f"#SBATCH --job-name={job_name}", "#SBATCH --ntasks=1",
             "#SBATCH --cpus-per-task=1", f"#SBATCH --time={format_time(time_s)}",
             f"#SBATCH --output={output}", "#SBATCH --open-mode=append", *more]
    if partition:
        lines.append(f"#SBATCH --partition={partition}")
    lines += [f"#SBATCH {arg}" for arg in extra]
    return lines


def _check_extra(extra):
    for arg in extra:
        if not arg.startswith("-") or "\n" in arg:
            raise SlurmError(f"--sbatch-arg {arg!r} must be one sbatch option such as --account=X")


def _exit_record(path_expr):
    return ('printf "exit=%s job=%s array=%s restarts=%s end=%s\\n" "$code" "${SLURM_JOB_ID:-}" '
            '"${SLURM_ARRAY_JOB_ID:-}_${SLURM_ARRAY_TASK_ID:-}" "${SLURM_RESTART_COUNT:-0}" '
            f'"$(date -u +%Y-%m-%dT%H:%M:%SZ)" > {path_expr}.tmp && mv {path_expr}.tmp {path_expr}')


def array_script(*, root, out, jobs_table, names, array, time_s, lead_s, partition=None,
                 extra=(), setup=(), python="/usr/bin/python3"):
    """The sbatch script of one campaign submission: task i runs line i + 2 of ``jobs_table``
    (a yade-batch table whose rows are the campaign's pending jobs, in the order of ``names``)
    as yade-batch would, in ``out``, single-threaded, logging to out/logs/<name>.log.
    ``setup`` are shell lines run first (a site's ``module load``); ``extra`` sbatch options."""
    _check_extra(extra)
    q = shlex.quote
    head = _sbatch_header(f"chute:{os.path.basename(out)}", f"{out}/logs/slurm-%A_%a.out",
                          time_s, partition, extra,
                          [f"#SBATCH --array={array}", "#SBATCH --requeue",
                           f"#SBATCH --signal=B:TERM@{lead_s}"])
    cases = "\n".join(f"    {i}) name={q(n)} ;;" for i, n in enumerate(names))
    body = f"""
# One task per pending row of the campaign: task i runs line i+2 of the yade-batch table
# below exactly as yade-batch runs a line (YADE_BATCH=TABLE:LINE, one thread, in the results
# directory), every listener bound to loopback (tools/yade). Written by campaigns/run --slurm.
{chr(10).join(setup)}
set -u
ROOT={q(root)}
DIR={q(out)}
JOBS={q(jobs_table)}
i=${{SLURM_ARRAY_TASK_ID:?submit this script with sbatch}}
case $i in
{cases}
    *) echo "task $i: no such row in $JOBS" >&2; exit 2 ;;
esac
log="$DIR/logs/$name.log"
mkdir -p "$DIR/logs" "$DIR/slurm/tasks"
echo "=== SLURM job ${{SLURM_JOB_ID:-}} (task ${{SLURM_ARRAY_JOB_ID:-}}_$i), start $((${{SLURM_RESTART_COUNT:-0}} + 1)), $(date -u +%Y-%m-%dT%H:%M:%SZ) on $(hostname)" >> "$log"
stops=$(grep -c {q(STOP_MARK)} "$log")
pid=
forward() {{
    # SIGTERM for the task: pass it on once. If the scheduler signalled chute.py as well
    # (scancel --full, preemption), a second SIGTERM would kill it without a checkpoint.
    sleep {FORWARD_WAIT}
    if [ -n "$pid" ] && [ "$(grep -c {q(STOP_MARK)} "$log")" -le "$stops" ]; then
        kill -TERM "$pid" 2>/dev/null
    fi
}}
trap 'term=1; forward' TERM INT
cd "$DIR" || exit 2
YADE_BATCH="$JOBS:$((i + 2))" DISPLAY= OMP_NUM_THREADS=1 \\
    "$ROOT/tools/yade" -n -j 1 -x "$ROOT/yade_scripts/chute.py" >> "$log" 2>&1 < /dev/null &
pid=$!
while :; do
    # a trapped signal interrupts wait (status > 128): wait again for chute.py's own status
    term=0
    wait "$pid"; code=$?
    [ "$term" = 1 ] && [ "$code" -gt 128 ] || break
done
{_exit_record('"$DIR/slurm/tasks/$name.exit"')}
if [ "$code" -eq 4 ]; then
    # interrupted with a checkpoint (time limit near, or preempted): run again, resume=1
    echo "=== exit 4 (checkpoint kept): requeued" >> "$log"
    # the task's own id ARRAY_TASK: the plain job id of the array's last task is the array's
    # id, and requeueing that would requeue (kill) every task of the array
    scontrol requeue "${{SLURM_ARRAY_JOB_ID}}_${{SLURM_ARRAY_TASK_ID}}"
fi
exit "$code"
"""
    return "\n".join(head) + "\n" + body


def ramp_script(*, root, out, source, dependency, time_s, options, partition=None, extra=(),
                setup=(), python="/usr/bin/python3"):
    """sbatch script of the theta ramp from one row's result (``source``, a file name in
    ``out``): ``campaigns/ramps out --only source options`` after ``dependency``; campaigns/ramps
    skips a source that is not complete, not steady or at another slope, as without SLURM."""
    _check_extra(extra)
    q = shlex.quote
    more = [f"#SBATCH --dependency={dependency}"] if dependency else []
    more.append("#SBATCH --kill-on-invalid-dep=yes")
    stem = source[:-3]
    head = _sbatch_header(f"ramp:{stem}", f"{out}/logs/slurm-ramp-%j.out", time_s, partition,
                          extra, more)
    body = f"""
# The theta ramp from {source}, once its run has completed (afterok). campaigns/run --slurm.
{chr(10).join(setup)}
set -u
mkdir -p {q(out + '/slurm/tasks')}
{python} {q(root + '/campaigns/ramps')} {q(out)} --only {q(source)} --jobs 1 {' '.join(q(o) for o in options)}
code=$?
{_exit_record(q(f'{out}/slurm/tasks/ramp-{stem}.exit'))}
exit "$code"
"""
    return "\n".join(head) + "\n" + body


def final_script(*, root, out, dependency, time_s, theta, partition=None, extra=(), setup=(),
                 python="/usr/bin/python3"):
    """sbatch script of the aggregation and the paper's figures after every other job of the
    submission (``afterany``: a failed row must not keep the summary from being written)."""
    _check_extra(extra)
    q = shlex.quote
    more = [f"#SBATCH --dependency={dependency}"] if dependency else []
    head = _sbatch_header(f"figures:{os.path.basename(out)}", f"{out}/logs/slurm-final-%j.out",
                          time_s, partition, extra, more)
    body = f"""
# Aggregation and figures after every job of the campaign (afterany). campaigns/run --slurm.
{chr(10).join(setup)}
set -u
mkdir -p {q(out + '/slurm/tasks')}
{python} {q(root + '/campaigns/aggregate')} {q(out)} && \\
    {python} {q(root + '/analysis/paper_figures.py')} {q(out)} {q(out + '/ramps')} --out {q(out + '/figures')} --theta {theta:g}
code=$?
{_exit_record(q(f'{out}/slurm/tasks/final.exit'))}
exit "$code"
"""
    return "\n".join(head) + "\n" + body


def submit(script_path, run=subprocess.run):
    """Submit a script with ``sbatch --parsable``; return the job id (text). SlurmError with
    sbatch's message if it fails."""
    try:
        r = run(["sbatch", "--parsable", script_path], capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.SubprocessError) as err:
        raise SlurmError(f"sbatch {script_path} could not be run: {err}") from None
    if r.returncode != 0:
        raise SlurmError(f"sbatch {script_path} failed ({r.returncode}): {r.stderr.strip()}")
    job = r.stdout.strip().split(";")[0]
    if not job.isdigit():
        raise SlurmError(f"sbatch {script_path} printed {r.stdout.strip()!r}, not a job id")
    return job


#: squeue output format of :func:`queue`: task or job id, state, reason
SQUEUE_FORMAT = "%i|%T|%r"


def parse_squeue(text):
    """{job id: (state, reason)} from ``squeue -h -r -o '%i|%T|%r'``; array tasks are keyed
    ``ARRAY_TASK`` (123_4). A pending array's not yet split range (123_[5-9%2]) is expanded."""
    jobs = {}
    for line in text.splitlines():
        if not line.strip():
            continue
        parts = line.strip().split("|")
        if len(parts) != 3:
            raise SlurmError(f"squeue line {line!r} is not 'id|state|reason'")
        jid, state, reason = parts
        m = re.match(r"^(\d+)_\[(.*)\]$", jid)
        if m:
            for task in _expand(m.group(2).split("%")[0]):
                jobs[f"{m.group(1)}_{task}"] = (state, reason)
        else:
            jobs[jid] = (state, reason)
    return jobs


def _expand(spec):
    out = []
    for part in spec.split(","):
        if "-" in part:
            a, b = part.split("-")[:2]
            out += range(int(a), int(b.split(":")[0]) + 1)
        elif part:
            out.append(int(part))
    return out


def queue(run=subprocess.run):
    """The user's jobs in the queue (:func:`parse_squeue`), or None if squeue cannot be run or
    reach the controller (status then comes from the files alone)."""
    try:
        r = run(["squeue", "-h", "-r", "--me", "-o", SQUEUE_FORMAT], capture_output=True,
                text=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        return None
    return parse_squeue(r.stdout) if r.returncode == 0 else None


def sacct_states(job_ids, run=subprocess.run):
    """{job id: (state, exit code)} from sacct for the given ids, or {} without accounting
    (no slurmdbd: sacct fails; the classification does without it)."""
    if not job_ids:
        return {}
    try:
        r = run(["sacct", "-n", "-P", "-X", "-j", ",".join(sorted(job_ids)), "-o",
                 "JobID,State,ExitCode"], capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        return {}
    if r.returncode != 0:
        return {}
    states = {}
    for line in r.stdout.splitlines():
        parts = line.split("|")
        if len(parts) == 3:
            states[parts[0]] = (parts[1].split()[0] if parts[1] else "", parts[2])
    return states


def parse_jobcomp(text):
    """Records of a ``jobcomp/filetxt`` file (one ``Key=Value ...`` line per finished job) as
    dicts of text; keys as SLURM writes them (JobId, JobState, ExitCode, ArrayJobId,
    ArrayTaskId, StartTime, EndTime, SubmitTime, ...). Values never contain blanks but Name may
    be empty."""
    recs = []
    for line in text.splitlines():
        if not line.strip():
            continue
        rec = {}
        for item in line.split():
            if "=" in item:
                k, v = item.split("=", 1)
                rec[k] = v
        recs.append(rec)
    return recs


def parse_exit_record(text):
    """{'exit': int, 'job': ..., 'array': ..., 'restarts': int, 'end': ...} of an exit record
    written by a task's script (DIR/slurm/tasks/<name>.exit)."""
    rec = dict(item.split("=", 1) for item in text.split() if "=" in item)
    if "exit" not in rec:
        raise SlurmError(f"exit record {text.strip()!r} has no exit=")
    rec["exit"] = int(rec["exit"])
    rec["restarts"] = int(rec.get("restarts") or 0)
    return rec


#: what chute.py's exit codes mean for a row that has no result file saying more
EXIT_MEANING = {2: "refused before it started (exit 2)", 3: "numerically broken (exit 3)",
                4: "interrupted with a checkpoint and not requeued (exit 4): submitting again "
                   "resumes it",
                5: "the result could not be written (exit 5: disk full?); once there is room, "
                   "submitting again writes it from the kept checkpoint"}


def classify(result_status, queued, exit_record=None, submitted=True, checkpoint=False,
             accounting=None, log=None, here=(False, None)):
    """One row's status line (without its name).

    ``result_status``: the result file's status attribute (None if there is none);
    ``queued``: (state, reason) from squeue or None; ``exit_record``: the task's last exit
    record (:func:`parse_exit_record`) or None; ``submitted``: whether a task was ever
    submitted for it; ``checkpoint``: whether its checkpoint exists; ``accounting``: (state,
    exit code) from sacct if known; ``log``: its log file, named in failure lines; ``here``:
    (whether a process of this machine holds the run's lock, the time its checkpoint reached
    in t0 or None), for rows never submitted (a yade-batch directory). A complete result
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
        code = exit_record["exit"]
        if code == 0:
            return f"failed: task ended with exit 0 but no result file{where}"
        meaning = EXIT_MEANING.get(code, f"exit {code}")
        return f"failed: {meaning}{'' if code in (4, 5) else kept}{where}"
    if accounting:
        state, code = accounting
        return f"failed: {state} (exit {code}) without an exit record{kept}{where}"
    return (f"failed: the task ended without a result or an exit record (killed: time limit, "
            f"memory or node failure?){kept}{where}")


def wall_time(costs, after=None, cores=2):
    """Expected wall time (s) of a campaign on ``cores`` cores and its critical path (s).

    ``costs``: {job: seconds}; ``after``: {job: [jobs it waits for]} (a ramp after its run).
    List scheduling as a cluster would run it: whenever a core is free, the ready job with the
    longest chain still behind it starts (critical path first). Returns (wall, critical path);
    the wall time is never below the critical path, however many cores."""
    if cores < 1:
        raise SlurmError(f"--cores must be at least 1, got {cores}")
    after = {j: list(after.get(j, ())) if after else [] for j in costs}
    for j, deps in after.items():
        for d in deps:
            if d not in costs:
                raise SlurmError(f"job {j!r} waits for {d!r}, which is not a job of the campaign")
    users = {j: [k for k in costs if j in after[k]] for j in costs}
    tail = {}

    def chain(j, seen=()):
        if j in seen:
            raise SlurmError(f"dependency cycle through {j!r}")
        if j not in tail:
            tail[j] = costs[j] + max((chain(k, seen + (j,)) for k in users[j]), default=0.0)
        return tail[j]

    critical = max((chain(j) for j in costs), default=0.0)
    done_at, running, t = {}, [], 0.0
    waiting = set(costs)
    free = cores
    while waiting or running:
        ready = sorted((j for j in waiting if all(d in done_at for d in after[j])),
                       key=lambda j: -tail[j])
        while free and ready:
            j = ready.pop(0)
            waiting.discard(j)
            running.append((t + costs[j], j))
            free -= 1
        running.sort()
        t, j = running.pop(0)
        done_at[j] = t
        free += 1
    return t, critical


def write_json(path, obj):
    """Atomic JSON write (temporary file, then os.replace)."""
    tmp = f"{path}.tmp"
    with open(tmp, "w") as f:
        json.dump(obj, f, indent=1, sort_keys=True)
        f.write("\n")
    os.replace(tmp, path)


def stamp():
    """A submission's time stamp (UTC, to the second), part of its file names."""
    return time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())


# --- one submission of a campaign (campaigns/run --slurm) and its record ------------------

#: the record of a campaign directory's submissions: DIR/slurm/campaign.json
RECORD = os.path.join("slurm", "campaign.json")


def read_record(out):
    """The submission record of campaign directory ``out`` ({'rows': [...], 'submissions':
    [...]}), empty if there is none."""
    path = os.path.join(out, RECORD)
    if not os.path.exists(path):
        return {"rows": [], "submissions": []}
    with open(path) as f:
        try:
            return json.load(f)
        except ValueError as err:
            raise SlurmError(f"{path} is not a submission record: {err}") from None


def task_ids(record):
    """{row name: task id (ARRAY_INDEX)} of each row's latest submitted task."""
    ids = {}
    for sub in record["submissions"]:
        for i, name in enumerate(sub.get("tasks", [])):
            if sub.get("array"):
                ids[name] = f"{sub['array']}_{i}"
    return ids


def dependent_jobs(record):
    """[(label, job id, exit-record name)] of the latest submission's ramps and final job."""
    if not record["submissions"]:
        return []
    sub = record["submissions"][-1]
    jobs = [(f"ramp {n}", j, f"ramp-{n[:-3] if n.endswith('.h5') else n}")
            for n, j in sorted(sub.get("ramps", {}).items())]
    if sub.get("final"):
        jobs.append(("aggregation and figures", sub["final"], "final"))
    return jobs


def queued_rows(record, jobs):
    """{row name: (task id, state, reason)} of the rows whose latest task is still in the queue
    ``jobs`` (:func:`parse_squeue`)."""
    out = {}
    for name, tid in task_ids(record).items():
        if tid in jobs:
            out[name] = (tid, *jobs[tid])
    return out


def plan(*, root, out, stamp, pending, all_names, time_s, lead_s, array_limit=None,
         partition=None, extra=(), setup=(), python="/usr/bin/python3", ramps=None,
         ramp_time_s=None, figures=False, final_time_s=3600):
    """The jobs of one submission, in submission order: [(key, script file, render(ids) ->
    script text, dependency keys)]. ``pending``: names of the rows to run, in the order of the
    submission's jobs table; ``all_names``: every row's name (ramp sources may be complete
    already); ``ramps``: None, or {'sources': [names], 'options': [campaigns/ramps options]}.
    Dependencies name earlier keys; ``render`` puts their job ids into the script."""
    _check_extra(extra)
    sdir = os.path.join(out, "slurm")
    jobs_table = os.path.join(sdir, f"jobs-{stamp}.table")
    steps = []
    common = dict(partition=partition, extra=extra, setup=setup, python=python)
    if pending:
        arr = array_spec(len(pending), array_limit)
        steps.append(("array", os.path.join(sdir, f"{stamp}-array.sbatch"),
                      lambda ids: array_script(root=root, out=out, jobs_table=jobs_table,
                                               names=pending, array=arr, time_s=time_s,
                                               lead_s=lead_s, **common), []))
    ramp_keys = []
    for src in (ramps or {}).get("sources", []):
        key = f"ramp:{src}"
        dep = [] if src not in pending else ["array"]
        idx = pending.index(src) if src in pending else None

        def render(ids, src=src, idx=idx):
            d = f"afterok:{ids['array']}_{idx}" if idx is not None else None
            return ramp_script(root=root, out=out, source=src + ".h5", dependency=d,
                               time_s=ramp_time_s or time_s, options=ramps["options"], **common)
        steps.append((key, os.path.join(sdir, f"{stamp}-ramp-{src}.sbatch"), render, dep))
        ramp_keys.append(key)
    if figures:
        deps = (["array"] if pending else []) + ramp_keys

        def render_final(ids):
            d = ("afterany:" + ":".join(ids[k] for k in deps)) if deps else None
            return final_script(root=root, out=out, dependency=d, time_s=final_time_s,
                                theta=float((ramps or {}).get("theta", 17.0)), **common)
        steps.append(("final", os.path.join(sdir, f"{stamp}-final.sbatch"), render_final, deps))
    return jobs_table, steps


def graph_text(steps, pending):
    """The dependency graph of a plan, one line per job (for --dry-run and the log)."""
    lines = []
    for key, path, _, deps in steps:
        what = (f"{len(pending)} task{'' if len(pending) == 1 else 's'}: "
                + ", ".join(pending)) if key == "array" else ""
        lines.append(f"  {key}{' after ' + ' and '.join(deps) if deps else ''}"
                     f"{': ' + what if what else ''}  ({os.path.basename(path)})")
    return "\n".join(lines)


def submit_plan(steps, run=subprocess.run):
    """Write and submit every script of a plan in order; return {key: job id}. Stops at the
    first sbatch failure (SlurmError) with the ids submitted so far in ``err.submitted``."""
    ids = {}
    for key, path, render, _ in steps:
        with open(path, "w") as f:
            f.write(render(ids))
        try:
            ids[key] = submit(path, run)
        except SlurmError as err:
            err.submitted = dict(ids)
            raise
    return ids


def record_submission(out, stamp, all_names, pending, ids, table):
    """Add a submission to DIR/slurm/campaign.json (rows keep their first-seen order)."""
    rec = read_record(out)
    rec["rows"] = rec["rows"] + [n for n in all_names if n not in rec["rows"]]
    rec["submissions"].append({
        "stamp": stamp, "table": table, "array": ids.get("array"), "tasks": list(pending),
        "ramps": {k.split(":", 1)[1]: v for k, v in ids.items() if k.startswith("ramp:")},
        "final": ids.get("final")})
    write_json(os.path.join(out, RECORD), rec)
    return rec


def campaign_status(out, names=None, jobs=None, result_status=None, accounting=sacct_states,
                    here=None):
    """[(label, status line)] of every row of campaign directory ``out`` and then of its
    latest submission's ramp and figures jobs, and whether anything failed.

    ``names``: the rows (default: the submission record's, else the result files in ``out``);
    ``jobs``: the queue (:func:`queue`; None when the scheduler cannot be reached: files only);
    ``result_status(path)``: a result file's status attribute or None (campaigns/status passes
    the h5schema reader; lib.slurm itself reads no HDF5); ``here(path)``: (whether a run of
    that result is going on on this machine, its checkpoint's time or None) (:func:`classify`).
    """
    record = read_record(out)
    if names is None:
        names = record["rows"] or sorted(
            f[:-3] for f in os.listdir(out) if f.endswith(".h5") and not f.startswith("summary"))
    tids = task_ids(record)
    exits = {}
    for name, tid in tids.items():
        path = os.path.join(out, "slurm", "tasks", f"{name}.exit")
        if os.path.exists(path):
            rec = parse_exit_record(open(path).read())
            if rec.get("array") == tid:         # not an earlier submission's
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
                        here=here(path) if here and name not in tids else (False, None))
        if line == "not submitted" and st is None and jobs is None and name in tids:
            line = "unknown (the scheduler cannot be reached)"
        failed |= line.startswith("failed")
        lines.append((name, line))
    for label, jid, exit_name in dependent_jobs(record):
        if jobs is not None and jid in jobs:
            state, reason = jobs[jid]
            line = "running" if state in RUNNING else f"pending ({reason})"
        else:
            path = os.path.join(out, "slurm", "tasks", f"{exit_name}.exit")
            if os.path.exists(path):
                code = parse_exit_record(open(path).read())["exit"]
                line = "complete" if code == 0 else f"failed: exit {code}"
            elif jobs is None:
                line = "unknown (the scheduler cannot be reached)"
            else:
                line = "not run (its dependency failed: cancelled)"
        # a ramp or the figures failing is reported, but the rows decide the exit status
        lines.append((f"{label} (job {jid})", line))
    return lines, failed


def limits(rows, todo, time_text=None, ramp=None, rate=None):
    """Time limits and checkpoint lead of a submission, from the rows' estimated costs.

    ``rows``: [(name, validated chute parameters)] of the whole table; ``todo``: names of the
    rows to run; ``time_text``: --time as given (None: chosen from the cost); ``ramp``: None or
    {'theta', 'to', 'rate', 'window'} of --with-ramps (every row at ``theta`` gets one).
    Returns {'time_s', 'lead_s', 'ramps' (plan()'s ramps or None), 'ramp_time_s'}; SlurmError
    if --time leaves less than two checkpoint leads."""
    rate = rate or batch.RATE
    cost = {n: batch.job_cost(p, rate)[2] for n, p in rows}
    chunk = max([cost[n] * p["progressEvery"] for n, p in rows if n in todo], default=0.0)
    lead = checkpoint_lead(chunk)
    given = parse_time(time_text) if time_text else None
    time_s = given or choose_time(max([cost[n] for n in todo], default=0.0), lead)
    if time_s < 2 * lead:
        raise SlurmError(f"--time {time_text} is shorter than twice the checkpoint lead "
                         f"({lead} s before the limit, from the longest chunk)")
    out = {"time_s": time_s, "lead_s": lead, "ramps": None, "ramp_time_s": None}
    if ramp:
        sources = [n for n, p in rows if abs(p["theta"] - ramp["theta"]) < 1e-6]
        longest = max([batch.ramp_cost(p, ramp["rate"], ramp["to"], rate) for n, p in rows
                       if n in sources], default=0.0)
        # ramp.py cannot resume: its limit must hold the whole ramp
        out["ramp_time_s"] = given or choose_time(longest, MIN_LEAD, margin=1.5)
        out["ramps"] = {"sources": sources, "theta": ramp["theta"],
                        "options": ["--theta", f"{ramp['theta']:g}", "--to", f"{ramp['to']:g}",
                                    "--rate", f"{ramp['rate']:g}",
                                    "--window", f"{ramp['window']:g}"]}
    return out
