"""A campaign's SLURM queue and submissions: sbatch, squeue, sacct and jobcomp records, and
the submission record DIR/slurm/campaign.json (lib.campaigns.slurm gathers this module,
slurmscripts and slurmstatus)."""
from __future__ import annotations

import json
import os
import re
import subprocess
import time

__all__ = ["QUEUED", "RUNNING", "SlurmError", "record_round", "planning_jobs", "submissions_of",
           "submit", "SQUEUE_FORMAT", "parse_squeue", "queue", "sacct_states", "parse_jobcomp",
           "write_json", "stamp", "RECORD", "read_record", "task_ids", "queued_rows",
           "submit_plan", "record_submission", "waited_for"]


QUEUED = {"PENDING", "REQUEUED", "REQUEUE_HOLD", "REQUEUE_FED", "CONFIGURING", "RESV_DEL_HOLD",
          "SUSPENDED", "RESIZING", "SIGNALING", "STAGE_OUT"}

RUNNING = {"RUNNING", "COMPLETING"}

class SlurmError(ValueError):
    """Bad SLURM option or an sbatch/squeue failure; the message names what and the value."""

def record_round(out, stamp, plan=None, final=None, note=""):
    """Add a planning job or the study's last job (aggregation, docs) to DIR/slurm/campaign.json
    (a submission without rows), so that campaigns/status lists it."""
    rec = read_record(out)
    rec["submissions"].append({"stamp": stamp, "table": None, "array": None, "tasks": [],
                               "ramps": {}, "final": final, "plan": plan, "note": note,
                               "pack": 1})
    write_json(os.path.join(out, RECORD), rec)
    return rec

def planning_jobs(record):
    """Job ids of the planning jobs of a campaign directory, first to last."""
    return [sub["plan"] for sub in record["submissions"] if sub.get("plan")]

def submissions_of(record, name):
    """How many times the row ``name`` was submitted (each submission's tasks)."""
    return sum(name in sub.get("tasks", []) for sub in record["submissions"])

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

def write_json(path, obj):
    """Atomic JSON write (temporary file, then os.replace)."""
    tmp = f"{path}.tmp"
    with open(tmp, "w") as f:
        json.dump(obj, f, indent=1, sort_keys=True)
        f.write("\n")
    os.replace(tmp, path)

def stamp():
    """A submission's stamp, part of its file names (its jobs table, its scripts): the UTC time
    to the microsecond and the submitting process. Unique: a planning job submits several
    arrays within one second, and a stamp to the second made them share one jobs table, the
    last one written, so that a requeued task ran another submission's row."""
    us = max(int(time.time() * 1e6), _last_stamp_us[0] + 1)    # never twice in a process
    _last_stamp_us[0] = us
    return (time.strftime("%Y%m%dT%H%M%S", time.gmtime(us // 1_000_000))
            + f".{us % 1_000_000:06d}Z-{os.getpid()}")


_last_stamp_us = [0]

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
                ids[name] = f"{sub['array']}_{i // sub.get('pack', 1)}"
    return ids

def queued_rows(record, jobs):
    """{row name: (task id, state, reason)} of the rows whose latest task is still in the queue
    ``jobs`` (:func:`parse_squeue`)."""
    out = {}
    for name, tid in task_ids(record).items():
        if tid in jobs:
            out[name] = (tid, *jobs[tid])
    return out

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

def record_submission(out, stamp, all_names, pending, ids, table, pack=1, after=None):
    """Add a submission to DIR/slurm/campaign.json (rows keep their first-seen order;
    ``pack`` rows to an array task; ``after`` the array's sbatch dependency, if any)."""
    rec = read_record(out)
    rec["rows"] = rec["rows"] + [n for n in all_names if n not in rec["rows"]]
    rec["submissions"].append({
        "stamp": stamp, "table": table, "array": ids.get("array"), "tasks": list(pending),
        "ramps": {k.split(":", 1)[1]: v for k, v in ids.items() if k.startswith("ramp:")},
        "final": ids.get("final"), "pack": pack, "after": after})
    write_json(os.path.join(out, RECORD), rec)
    return rec


def waited_for(record):
    """{row name: the sbatch dependency of its latest task's array, or None}."""
    after = {}
    for sub in record["submissions"]:
        for name in sub.get("tasks", []):
            after[name] = sub.get("after")
    return after
