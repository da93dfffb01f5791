"""The sbatch scripts of a campaign on SLURM, their time limits and the plan of one submission
(lib.campaigns.slurm gathers this module, slurmqueue and slurmstatus).

``campaigns/run TABLE --out DIR --slurm`` validates and names the rows exactly as the
yade-batch path does, writes the pending rows to a yade-batch table of this submission
(DIR/slurm/jobs-<stamp>.table) and submits one array (:func:`array_script`, a bash script:
a site's ``--setup 'module load …'`` needs bash). Array task k runs line k + 2 of that table
(``--pack K``: lines k K + 2 … k K + K + 1, side by side on K cores of one node) as yade-batch
runs a line: ``YADE_BATCH=TABLE:LINE`` with the job directory DIR as working directory,
``chute.py`` through ``tools/yade`` (listeners on loopback), one thread, its output appended
to DIR/logs/<name>.log. The parameter values therefore reach chute.py through YADE's own
table reader, as under yade-batch, including ``resume=1`` and ``out``.

Stops. Only a stop that SLURM or the time limit asked for may bring a task back:

- the time limit: ``--signal=B:USR1@LEAD`` has SLURM send SIGUSR1 to the batch shell alone
  LEAD seconds before the limit (and at a preemption where the site sets
  ``SlurmctldParameters=preempt_send_user_signal``); the shell passes SIGTERM on to chute.py,
  which checkpoints and exits 4, and the shell requeues its own task (``scontrol requeue``);
  the task starts again with ``resume=1`` from the checkpoint;
- a preemption (``PreemptMode=REQUEUE``) and ``scontrol requeue``: SLURM sends SIGTERM to
  every process of the task and requeues it itself (the task is ``--requeue``);
- a user's ``scancel``: SIGTERM to every process of the task too, and nothing requeues it:
  chute.py checkpoints and exits 4, the task ends cancelled, and submitting the table again
  resumes the row from its checkpoint.

So the batch shell requeues only after SIGUSR1, and the exit record it writes says which
signal stopped the task (``stop=USR1`` or ``stop=TERM``). The shell, not chute.py, gets the
warning because ``--signal`` without ``B:`` and ``scancel --signal`` without ``--batch`` or
``--full`` reach only job steps, and a task without ``srun`` has none (tested). Where the
scheduler signalled chute.py itself (every SIGTERM above), a second SIGTERM would kill it
without a checkpoint, so the shell passes a signal on only if chute.py has not reported one of
its own in the log within :data:`FORWARD_WAIT` s.

No accounting is assumed (a cluster without slurmdbd has no ``sacct``; the one-node test cluster
has none): ``campaigns/status`` classifies a row from its result file, ``squeue`` (pending,
running) and the start and exit records each task writes for each row
(DIR/slurm/tasks/<name>.start, .exit: the task, SLURM's restart count, the exit status and the
stopping signal), keeping only an exit record of the row's latest attempt. ``sacct`` is used
only to name how a task ended that wrote no exit record (time limit, memory), when it works.
"""
from __future__ import annotations

import math
import os
import re
import shlex

from lib.campaigns.slurmqueue import SlurmError
from lib.physics import params
from lib.run.runcontrol import STOP_MARK
from lib.study import cost

__all__ = ["FORWARD_WAIT", "MIN_LEAD", "MAX_LEAD", "parse_time", "format_time", "array_spec",
           "checkpoint_lead", "choose_time", "EXIT_FIELDS", "array_script", "ramp_script",
           "final_script", "round_script", "docs_script", "plan", "graph_text", "limits"]


#: seconds the batch shell waits after a SIGTERM for chute.py's own report of one before it
#: passes the signal on (a duplicate would kill chute.py without a checkpoint)
FORWARD_WAIT = 2

#: what chute.py and ramp.py print on their first SIGTERM: lib.run.runcontrol.STOP_MARK
#: least checkpoint lead, s: YADE start, the scene's last chunk and the checkpoint write
MIN_LEAD = 120

#: SLURM's largest --signal time, s
MAX_LEAD = 65535

_TIME = re.compile(r"^(?:(\d+)-)?(\d+)(?::(\d+))?(?::(\d+))?$")

def parse_time(text, option="--time"):
    """Seconds of a SLURM time limit: ``M``, ``M:S``, ``H:M:S``, ``D-H``, ``D-H:M``, ``D-H:M:S``
    (sbatch --time's formats). Raises SlurmError naming ``option`` and the value otherwise."""
    m = _TIME.match(str(text).strip())
    if not m:
        raise SlurmError(f"{option} {text!r} is not a SLURM time (M, M:S, H:M:S, D-H, D-H:M, "
                         f"D-H:M:S)")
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
        raise SlurmError(f"{option} {text!r} must be positive")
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

def _sbatch_header(job_name, output, time_s, partition, extra, more=(), cpus=1, dependency=None):
    """The #SBATCH lines of a one-node job: ``dependency`` (e.g. 'afterok:12') if any, then
    ``more``, the partition and the site's ``extra`` options."""
    dep = [f"#SBATCH --dependency={dependency}"] if dependency else []
    lines = ["#!/bin/bash", f"#SBATCH --job-name={job_name}", "#SBATCH --nodes=1",
             "#SBATCH --ntasks=1", f"#SBATCH --cpus-per-task={cpus}",
             f"#SBATCH --time={format_time(time_s)}", f"#SBATCH --output={output}",
             "#SBATCH --open-mode=append", *dep, *more]
    if partition:
        lines.append(f"#SBATCH --partition={partition}")
    lines += [f"#SBATCH {arg}" for arg in extra]
    return lines

def _check_extra(extra):
    for arg in extra:
        if not arg.startswith("-") or "\n" in arg:
            raise SlurmError(f"--sbatch-arg {arg!r} must be one sbatch option such as --account=X")

def _check_setup(setup):
    for line in setup:
        if "\n" in line or not line.strip():
            raise SlurmError(f"--setup {line!r} must be one non-empty shell line")

#: the exit record's fields, in order (parse_exit_record): chute.py's (or the setup line's) exit
#: status, the job and task ids, SLURM's restart count of the attempt, the first signal the
#: batch shell received (USR1: the time limit near; TERM or INT: a stop that is not the time
#: limit's), what ended (run or setup) and when
EXIT_FIELDS = ("exit", "job", "array", "restarts", "stop", "stage", "end")

def _record_fn():
    """Shell functions writing a row's start and exit records (atomically: temporary, mv)."""
    return r"""attempt() {
    printf 'job=%s array=%s restarts=%s start=%s\n' "${SLURM_JOB_ID:-}" "$task" \
        "${SLURM_RESTART_COUNT:-0}" "$(date -u +%Y-%m-%dT%H:%M:%SZ)" > "$1.tmp" && mv "$1.tmp" "$1"
}
record() {   # FILE CODE STAGE
    printf 'exit=%s job=%s array=%s restarts=%s stop=%s stage=%s end=%s\n' "$2" \
        "${SLURM_JOB_ID:-}" "$task" "${SLURM_RESTART_COUNT:-0}" "$stop" "$3" \
        "$(date -u +%Y-%m-%dT%H:%M:%SZ)" > "$1.tmp" && mv "$1.tmp" "$1"
}"""

def _exit_record(path_expr):
    return ('printf "exit=%s job=%s array=%s restarts=%s stop= stage=%s end=%s\\n" "$code" '
            '"${SLURM_JOB_ID:-}" "${SLURM_ARRAY_JOB_ID:-}_${SLURM_ARRAY_TASK_ID:-}" '
            '"${SLURM_RESTART_COUNT:-0}" "${stage:-run}" "$(date -u +%Y-%m-%dT%H:%M:%SZ)" '
            f'> {path_expr}.tmp && mv {path_expr}.tmp {path_expr}')

def _setup_or_record(setup, path_expr):
    """--setup lines for a ramp or figures job: a failing one writes the exit record and ends."""
    fail = (f'{{\n    echo "setup line failed (exit $sc): $1" >&2\n    code=$sc stage=setup\n'
            f'    {_exit_record(path_expr)}\n    exit "$sc"\n}}')
    return f"setup_failed() {fail}\n" + _setup_lines(setup, "setup_failed")

def _setup_lines(setup, on_fail):
    """Each --setup line run in the job's own bash (so that ``module`` changes its environment),
    its output into the job's SLURM output; a failing line stops the job (``on_fail LINE CODE``)
    instead of letting it go on with whatever is on PATH."""
    q = shlex.quote
    out = []
    for line in setup:
        out.append(f"{{ {line}\n}}; sc=$?; [ \"$sc\" -eq 0 ] || {on_fail} {q(line)} \"$sc\"")
    return "\n".join(out)

def array_script(*, root, out, jobs_table, names, array, time_s, lead_s, partition=None,
                 extra=(), setup=(), python="/usr/bin/python3", pack=1, steady_starts=None):
    """The sbatch script of one campaign submission: rows k*pack … k*pack + pack - 1 of
    ``names`` (the order of the rows of ``jobs_table``, a yade-batch table of the campaign's
    pending jobs) run in array task k, each as yade-batch runs a line (``YADE_BATCH=TABLE:LINE``)
    in ``out``, single-threaded, side by side on ``pack`` cores of one node, each logging to
    out/logs/<name>.log. ``setup`` are shell lines run first (a site's ``module load``, in bash);
    ``extra`` sbatch options.

    Stops: SLURM sends ``--signal=B:USR1@lead_s`` to the batch shell only, lead_s s before the
    time limit (and at a preemption where the site sets ``preempt_send_user_signal``); the
    shell passes SIGTERM on to the runs, which checkpoint and exit 4, and then requeues its own
    task (``scontrol requeue``). Any other stop arrives as SIGTERM (``scancel``, ``scontrol
    requeue``, a preemption, the time limit itself): the shell passes it on where a run did not
    get it from SLURM as well, and does not requeue, so a user's ``scancel`` ends the task with
    its checkpoint kept, and SLURM itself requeues the task after a preemption in
    ``PreemptMode=REQUEUE`` and after ``scontrol requeue``. A row whose run ended in an
    earlier attempt of the task (complete, refused or broken) is not run again.

    ``steady_starts``: None, or one start state (a result path) per row of ``names``: the row
    runs only if that start is a measured steady flow (lib.study.results.complete), as
    campaigns/friction plans a law only from one; else its exit record says so (stage
    ``start``, exit 0) and the row is not run: a law run submitted with ``afterok`` on its
    start before that start had ended."""
    _check_extra(extra)
    _check_setup(setup)
    if steady_starts is not None and len(steady_starts) != len(names):
        raise SlurmError("steady_starts must give one start state per row")
    if pack < 1:
        raise SlurmError(f"--pack must be at least 1, got {pack}")
    q = shlex.quote
    head = _sbatch_header(f"chute:{os.path.basename(out)}", f"{out}/logs/slurm-%A_%a.out",
                          time_s, partition, extra,
                          [f"#SBATCH --array={array}", "#SBATCH --requeue",
                           f"#SBATCH --signal=B:USR1@{lead_s}"], cpus=pack)
    listed = " \\\n    ".join(q(n) for n in names)
    starts = " ".join(q(x) for x in steady_starts or ())
    check = (f"""    # a law run whose start ended without a steady flow is not run (no law from it)
    if [ -n "${{STARTS[$r]:-}}" ] && ! (cd "$ROOT" && {q(python)} -c 'import sys; from lib.study import results; sys.exit(0 if results.complete(sys.argv[1]) else 1)' "${{STARTS[$r]}}"); then
        echo "=== start state ${{STARTS[$r]}} is not a steady flow: not run (no law from it)" >> "$DIR/logs/$name.log"
        record "$DIR/slurm/tasks/$name.exit" 0 start
        continue
    fi
""" if steady_starts else "")
    body = f"""
# Array task k runs rows k*PACK ... k*PACK+PACK-1 of the yade-batch table below, each exactly
# as yade-batch runs a line (YADE_BATCH=TABLE:LINE, one thread, in the results directory),
# side by side, every listener bound to loopback (tools/yade). Written by campaigns/run --slurm.
ROOT={q(root)}
DIR={q(out)}
JOBS={q(jobs_table)}
PACK={pack}
NAMES=(
    {listed})
STARTS=({starts})
k=${{SLURM_ARRAY_TASK_ID:?submit this script with sbatch}}
task="${{SLURM_ARRAY_JOB_ID:-}}_$k"
stop=
{_record_fn()}
rows=()
for ((r = k * PACK; r < (k + 1) * PACK && r < ${{#NAMES[@]}}; r++)); do rows+=("$r"); done
if [ "${{#rows[@]}}" -eq 0 ]; then echo "task $k: no such row in $JOBS" >&2; exit 2; fi
mkdir -p "$DIR/logs" "$DIR/slurm/tasks"
setup_failed() {{
    local r
    echo "setup line failed (exit $2): $1" >&2
    for r in "${{rows[@]}}"; do
        echo "=== setup line failed (exit $2), the run not started: $1" >> "$DIR/logs/${{NAMES[$r]}}.log"
        record "$DIR/slurm/tasks/${{NAMES[$r]}}.exit" "$2" setup
    done
    exit "$2"
}}
{_setup_lines(setup, "setup_failed")}
set -u
declare -A pid marks
todo=()
for r in "${{rows[@]}}"; do
    name=${{NAMES[$r]}}
    # ended in an earlier attempt of this task (complete, refused or broken: its result or its
    # refusal stands), not again; a row stopped (4), killed or not written (5) goes on
    if grep -qsE "^exit=(0|2|3) .* array=$task " "$DIR/slurm/tasks/$name.exit"; then continue; fi
{check}    log="$DIR/logs/$name.log"
    echo "=== SLURM job ${{SLURM_JOB_ID:-}} (task $task), start $((${{SLURM_RESTART_COUNT:-0}} + 1)), $(date -u +%Y-%m-%dT%H:%M:%SZ) on $(hostname)" >> "$log"
    attempt "$DIR/slurm/tasks/$name.start"
    marks[$r]=$(grep -c {q(STOP_MARK)} "$log")
    todo+=("$r")
done
forward() {{
    # pass the stop on once: a run that SLURM signalled as well (scancel, preemption: every
    # process of the job) has said so in its log, and a second SIGTERM would kill it
    local r
    sleep {FORWARD_WAIT}
    for r in "${{todo[@]}}"; do
        if [ -n "${{pid[$r]:-}}" ] && [ "$(grep -c {q(STOP_MARK)} "$DIR/logs/${{NAMES[$r]}}.log")" -le "${{marks[$r]}}" ]; then
            kill -TERM "${{pid[$r]}}" 2>/dev/null
        fi
    done
}}
on_stop() {{ [ -n "$stop" ] || stop=$1; term=1; forward; }}
trap 'on_stop USR1' USR1
trap 'on_stop TERM' TERM
trap 'on_stop INT' INT
cd "$DIR" || exit 2
for r in "${{todo[@]}}"; do
    YADE_BATCH="$JOBS:$((r + 2))" DISPLAY= OMP_NUM_THREADS=1 \\
        "$ROOT/tools/yade" -n -j 1 -x "$ROOT/yade_scripts/chute.py" >> "$DIR/logs/${{NAMES[$r]}}.log" 2>&1 < /dev/null &
    pid[$r]=$!
done
status=0
requeue=0
for r in "${{todo[@]}}"; do
    while :; do
        # a trapped signal interrupts wait (status > 128): wait again for the run's own status
        term=0
        wait "${{pid[$r]}}"; c=$?
        [ "$term" = 1 ] && [ "$c" -gt 128 ] || break
    done
    name=${{NAMES[$r]}}
    record "$DIR/slurm/tasks/$name.exit" "$c" run
    if [ "$c" -eq 4 ] && [ "$stop" = USR1 ]; then
        echo "=== exit 4 (checkpoint kept), stopped for the time limit: requeued" >> "$DIR/logs/$name.log"
        requeue=1
    elif [ "$c" -eq 4 ]; then
        echo "=== exit 4 (checkpoint kept) after SIG${{stop:-TERM}}: not requeued by the task (submitting again resumes it)" >> "$DIR/logs/$name.log"
    elif [ "$c" -gt 128 ]; then
        echo "=== killed by signal $((c - 128)) (exit $c)" >> "$DIR/logs/$name.log"
    fi
    [ "$status" -ne 0 ] || status=$c
done
if [ "$requeue" = 1 ]; then
    # the task's own id ARRAY_TASK: the plain job id of the array's last task is the array's
    # id, and requeueing that would requeue (kill) every task of the array
    scontrol requeue "$task"
fi
exit "$status"
"""
    return "\n".join(head) + "\n" + body

def ramp_script(*, root, out, source, dependency, time_s, options, partition=None, extra=(),
                setup=(), python="/usr/bin/python3"):
    """sbatch script of the theta ramp from one row's result (``source``, a file name in
    ``out``): ``campaigns/ramps out --only source options`` after ``dependency``; campaigns/ramps
    skips a source that is not complete, not steady or at another slope, as without SLURM."""
    _check_extra(extra)
    _check_setup(setup)
    q = shlex.quote
    stem = source[:-3]
    head = _sbatch_header(f"ramp:{stem}", f"{out}/logs/slurm-ramp-%j.out", time_s, partition,
                          extra, ["#SBATCH --kill-on-invalid-dep=yes"], dependency=dependency)
    body = f"""
# The theta ramp from {source}, once its run has completed (afterok). campaigns/run --slurm.
mkdir -p {q(out + '/slurm/tasks')}
{_setup_or_record(setup, q(f'{out}/slurm/tasks/ramp-{stem}.exit'))}
set -u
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
    _check_setup(setup)
    q = shlex.quote
    head = _sbatch_header(f"figures:{os.path.basename(out)}", f"{out}/logs/slurm-final-%j.out",
                          time_s, partition, extra, dependency=dependency)
    body = f"""
# Aggregation and figures after every job of the campaign (afterany). campaigns/run --slurm.
mkdir -p {q(out + '/slurm/tasks')}
{_setup_or_record(setup, q(f'{out}/slurm/tasks/final.exit'))}
set -u
{python} {q(root + '/campaigns/aggregate')} {q(out)} && \\
    {python} {q(root + '/analysis/paper_figures.py')} {q(out)} {q(out + '/ramps')} --out {q(out + '/figures')} --theta {theta:g}
code=$?
{_exit_record(q(f'{out}/slurm/tasks/final.exit'))}
exit "$code"
"""
    return "\n".join(head) + "\n" + body

def round_script(*, root, out, command, dependency, time_s=600, partition=None, extra=(),
                 setup=(), python="/usr/bin/python3"):
    """sbatch script of a planning job: after ``dependency`` (``afterany`` on the jobs of the
    round before) it runs ``command`` (campaigns/friction --slurm: it plans the next round of
    the study from the results that have come in, submits it with its own planning job after
    it, or, once nothing is left, the aggregation and docs). One core, minutes at most; its
    exit record is DIR/slurm/tasks/plan-<job id>.exit."""
    _check_extra(extra)
    _check_setup(setup)
    q = shlex.quote
    head = _sbatch_header(f"plan:{os.path.basename(out)}", f"{out}/logs/slurm-plan-%j.out",
                          time_s, partition, extra, dependency=dependency)
    rec = q(out + "/slurm/tasks") + '/plan-"${SLURM_JOB_ID:-}".exit'
    body = f"""
# Plans the study's next round from the results so far and submits it (campaigns/friction
# --slurm, written by campaigns/reproduce --slurm).
mkdir -p {q(out + '/slurm/tasks')}
{_setup_or_record(setup, rec)}
set -u
cd {q(root)} || exit 2
{' '.join(q(c) for c in command)}
code=$?
{_exit_record(rec)}
exit "$code"
"""
    return "\n".join(head) + "\n" + body

def docs_script(*, root, out, time_s=3600, partition=None, extra=(), setup=(),
                python="/usr/bin/python3", docs=True):
    """sbatch script of the study's last job: campaigns/aggregate on ``out``, then (``docs``)
    analysis/study_docs.py from it (docs/study.md, docs/study/, the replica table); exit
    record DIR/slurm/tasks/final.exit."""
    _check_extra(extra)
    _check_setup(setup)
    q = shlex.quote
    head = _sbatch_header(f"docs:{os.path.basename(out)}", f"{out}/logs/slurm-final-%j.out",
                          time_s, partition, extra)
    rec = q(f"{out}/slurm/tasks/final.exit")
    then = (f" && \\\n    {python} {q(root + '/analysis/study_docs.py')} {q(out)}"
            if docs else "")
    body = f"""
# Aggregation and the study's docs once every run of the study has ended
# (campaigns/reproduce --slurm).
mkdir -p {q(out + '/slurm/tasks')}
{_setup_or_record(setup, rec)}
set -u
cd {q(root)} || exit 2
{python} {q(root + '/campaigns/aggregate')} {q(out)}{then}
code=$?
{_exit_record(rec)}
exit "$code"
"""
    return "\n".join(head) + "\n" + body

def plan(*, root, out, stamp, pending, all_names, time_s, lead_s, array_limit=None,
         partition=None, extra=(), setup=(), python="/usr/bin/python3", ramps=None,
         ramp_time_s=None, figures=False, final_time_s=3600, pack=1, steady_starts=None):
    """The jobs of one submission, in submission order: [(key, script file, render(ids) ->
    script text, dependency keys)]. ``pending``: names of the rows to run, in the order of the
    submission's jobs table, ``pack`` rows to an array task; ``all_names``: every row's name
    (ramp sources may be complete already); ``ramps``: None, or {'sources': [names],
    'options': [campaigns/ramps options]}; ``ramp_time_s``: the ramps' time limit (s), one
    number or {source: s}. Dependencies name earlier keys; ``render`` puts their job ids into
    the script."""
    _check_extra(extra)
    if pack < 1:
        raise SlurmError(f"--pack must be at least 1, got {pack}")
    sdir = os.path.join(out, "slurm")
    jobs_table = os.path.join(sdir, f"jobs-{stamp}.table")
    steps = []
    common = dict(partition=partition, extra=extra, setup=setup, python=python)
    if pending:
        arr = array_spec(math.ceil(len(pending) / pack), array_limit)
        steps.append(("array", os.path.join(sdir, f"{stamp}-array.sbatch"),
                      lambda ids: array_script(root=root, out=out, jobs_table=jobs_table,
                                               names=pending, array=arr, time_s=time_s,
                                               lead_s=lead_s, pack=pack,
                                               steady_starts=steady_starts, **common), []))
    ramp_keys = []
    for src in (ramps or {}).get("sources", []):
        key = f"ramp:{src}"
        dep = [] if src not in pending else ["array"]
        idx = pending.index(src) // pack if src in pending else None
        limit = ramp_time_s.get(src) if isinstance(ramp_time_s, dict) else ramp_time_s

        def render(ids, src=src, idx=idx, limit=limit):
            d = f"afterok:{ids['array']}_{idx}" if idx is not None else None
            return ramp_script(root=root, out=out, source=src + ".h5", dependency=d,
                               time_s=limit or time_s, options=ramps["options"], **common)
        steps.append((key, os.path.join(sdir, f"{stamp}-ramp-{src}.sbatch"), render, dep))
        ramp_keys.append(key)
    if figures:
        deps = (["array"] if pending else []) + ramp_keys

        def render_final(ids):
            d = ("afterany:" + ":".join(ids[k] for k in deps)) if deps else None
            return final_script(root=root, out=out, dependency=d, time_s=final_time_s,
                                theta=float((ramps or {}).get("theta", params.THETA0)), **common)
        steps.append(("final", os.path.join(sdir, f"{stamp}-final.sbatch"), render_final, deps))
    return jobs_table, steps

def graph_text(steps, pending, pack=1):
    """The dependency graph of a plan, one line per job (for --dry-run and the log)."""
    lines = []
    n = math.ceil(len(pending) / pack)
    for key, path, _, deps in steps:
        what = (f"{n} task{'' if n == 1 else 's'}"
                + (f" of {pack} rows" if pack > 1 else "") + ": "
                + ", ".join(pending)) if key == "array" else ""
        lines.append(f"  {key}{' after ' + ' and '.join(deps) if deps else ''}"
                     f"{': ' + what if what else ''}  ({os.path.basename(path)})")
    return "\n".join(lines)

def limits(rows, todo, time_text=None, ramp=None, rate=None, ramp_time_text=None):
    """Time limits and checkpoint lead of a submission, from the rows' estimated costs.

    ``rows``: [(name, validated chute parameters)] of the whole table; ``todo``: names of the
    rows to run; ``time_text``: --time as given (None: chosen from the cost); ``ramp``: None or
    {'theta', 'to', 'rate', 'window'} of --with-ramps (every row at ``theta`` gets one);
    ``rate``: particle-steps/s of one core (default lib.study.cost.calibrated_rate());
    ``ramp_time_text``: --ramp-time as given (None: each ramp's own limit from its cost).
    Returns {'time_s', 'lead_s', 'ramps' (plan()'s ramps or None), 'ramp_time_s' ({source:
    s} or None)}; SlurmError if --time leaves less than two checkpoint leads."""
    rate = rate or cost.calibrated_rate()
    seconds = {n: cost.job_cost(p, rate)[2] for n, p in rows}
    chunk = max([seconds[n] * p["progressEvery"] for n, p in rows if n in todo], default=0.0)
    lead = checkpoint_lead(chunk)
    given = parse_time(time_text) if time_text else None
    time_s = given or choose_time(max([seconds[n] for n in todo], default=0.0), lead)
    if time_s < 2 * lead:
        raise SlurmError(f"--time {time_text} is shorter than twice the checkpoint lead "
                         f"({lead} s before the limit, from the longest chunk)")
    out = {"time_s": time_s, "lead_s": lead, "ramps": None, "ramp_time_s": None}
    if ramp:
        sources = [n for n, p in rows if abs(p["theta"] - ramp["theta"]) < 1e-6]
        ramp_given = parse_time(ramp_time_text, "--ramp-time") if ramp_time_text else None
        # ramp.py cannot resume: each ramp's limit must hold the whole ramp, whatever --time
        # (the rows' limit, which a resumable row may exceed) says
        out["ramp_time_s"] = {n: ramp_given or choose_time(
            cost.ramp_cost(p, ramp["rate"], ramp["to"], rate), MIN_LEAD, margin=1.5)
            for n, p in rows if n in sources}
        out["ramps"] = {"sources": sources, "theta": ramp["theta"],
                        "options": ["--theta", f"{ramp['theta']:g}", "--to", f"{ramp['to']:g}",
                                    "--rate", f"{ramp['rate']:g}",
                                    "--window", f"{ramp['window']:g}"]}
    return out
