"""The rounds of the friction laws: what campaigns/friction plans from the committed steady
flows, runs on this machine and submits to SLURM (its module docstring says why each rule is
there).

Decisions are functions of the parameters and of the results folder: which sources a law starts
from (:func:`sources_of`), which jobs of the plan are left to run or kept failed
(:func:`pending`), what the dry run says (:func:`plan_lines`), which law runs a SLURM round
submits and after which tasks (:func:`submittable`, :func:`law_groups`). How the jobs' processes
are started and stopped is :func:`run_queue` (on lib.campaigns.jobqueue) and, on SLURM,
:func:`slurm_round` (through campaigns/run --slurm); :func:`drive` is the command itself.

Times are epoch seconds, costs core-seconds, rates particle-steps per second of one core.
"""
from __future__ import annotations

import fcntl
import json
import os
import re
import subprocess
import sys
import tempfile
import time

from lib.campaigns import batch, driver, jobqueue, slurm
from lib.physics import params
from lib.run import h5schema
from lib.study import catalogue, cost, frictionmethods, laws
from lib.study.results import complete, failed_before, finished, outcome, ran_to_end

__all__ = ["TOOL", "MAX_SUBMISSIONS", "parse_law_settings", "check_options", "results_folder",
           "why_not", "sources_of", "plan_all", "target_jobs", "job_seconds", "pending",
           "plan_lines", "command", "Processes", "say", "run_queue", "table_starts",
           "submittable", "law_groups", "planning_command", "submit_rows", "last_job",
           "slurm_round", "drive"]

TOOL = "campaigns/friction"

#: a run is submitted at most this many times by the rounds of campaigns/friction --slurm (a
#: task killed or lost goes again in the next round; one that keeps dying needs a person)
MAX_SUBMISSIONS = 3


def parse_law_settings(text):
    """Method c's run settings replaced (``--law-settings``, a JSON object of chute
    parameters, or None); ValueError naming the option and its value otherwise."""
    try:
        stop = json.loads(text) if text else None
        if stop is not None and not isinstance(stop, dict):
            raise ValueError("not a JSON object")
    except ValueError as err:
        raise ValueError(f"--law-settings {text!r}: {err}") from None
    return stop


def check_options(methods, slurm=False, to_targets=False):
    """Refuse (ValueError, one line) the options that do not go together: ``--slurm`` and
    ``--to-targets`` are method c's."""
    if slurm and methods != "c":
        raise ValueError(f"--slurm runs method c, got --methods {methods}")
    if to_targets and methods != "c":
        raise ValueError(f"--to-targets extends method c's points, got --methods {methods}")


def results_folder(directory, sources=(), table=None):
    """The results folder: ``directory`` (``--dir``), else the first source's folder, else
    for a campaign ``table`` campaigns/results/<its name> (where campaigns/keep keeps a
    table's results: campaigns/paper.table's are in campaigns/results/paper); ValueError if
    that is no folder."""
    if not directory and sources:
        directory = os.path.dirname(sources[0])
    elif not directory and table:
        stem = os.path.splitext(os.path.basename(table))[0]
        directory = os.path.join(driver.ROOT, "campaigns", "results", stem)
    if not directory or not os.path.isdir(directory):
        raise ValueError(f"--dir={directory!r} is not a results folder")
    return directory


def why_not(path):
    """Why the result at ``path`` is no steady flow, in a few words."""
    try:
        return catalogue.entry(path).usable or "steady"
    except (OSError, ValueError, KeyError):
        return "unreadable"


def sources_of(named, table_paths, directory):
    """The laws' sources [(path, attributes)] in ``directory``: the results ``named`` on the
    command line, each of which must be a complete steady chute result (ValueError naming it),
    then the table's ``table_paths``, of which those that are no steady flow are left out:
    returns (sources, [(file name, why not)] left out)."""
    checked, left_out = [], []
    for src in list(named) + list(table_paths):
        is_named = src in named
        src = os.path.join(directory, os.path.basename(src))
        if not complete(src):
            if is_named:
                raise ValueError(f"source {src} is not a complete steady chute result")
            # a table row whose run ended without a steady flow has no law to measure yet
            left_out.append((os.path.basename(src), why_not(src)))
            continue
        checked.append((src, h5schema.read_run(src).attrs))
    return checked, left_out


def plan_all(sources, directory, methods, to_targets=False, stop=None):
    """Every job of ``methods`` for ``sources`` [(path, attrs)], re-planned after every job:
    a run that ends unsteady is continued, one that is lost adds the slope below
    (lib.study.frictionmethods.plan_folder); with ``to_targets``, what brings the laws whose runs
    have all ended to the targets (:func:`target_jobs`)."""
    jobs = frictionmethods.plan_folder(sources, directory, methods, batch.result_name, outcome,
                                       stop)
    if to_targets:
        # the mixture's key, as the catalogue's entries hold it (lib.physics.params.mixture_key)
        ended = {params.mixture_key(a["Dr"], a["Sr"]) for _, a in sources}
        for job in jobs:
            out = os.path.join(directory, job.out)
            if not (ran_to_end(out) or failed_before(out)):   # a kept failure has ended too
                ended.discard(params.mixture_key(job.params["Dr"], job.params["Sr"]))
        jobs += target_jobs([(path, a) for path, a in sources
                             if params.mixture_key(a["Dr"], a["Sr"]) in ended], directory, stop)
    return jobs


def target_jobs(sources, directory, stop=None):
    """The jobs that bring the method-c laws of ``sources`` to the targets
    (lib.study.laws.target_plan, from the catalogue of ``directory``), the cheapest laws
    first: the most laws brought to their targets per core-hour."""
    plan = laws.target_plan(sources, catalogue.read(directory), batch.result_name, stop)
    by_cost = sorted((sum(job_seconds(j, directory) for j in jobs), key, jobs)
                     for key, jobs in plan.items())
    return [j for _, _, jobs in by_cost for j in jobs]


def job_seconds(job, directory, rate=cost.RATE):
    """Core-seconds a job still costs at most at ``rate`` particle-steps/s: a chute run to its
    cap less its checkpoint's share (lib.campaigns.batch.cost_left), a ramp its whole length
    (lib.study.cost.ramp_cost)."""
    if job.kind == "run":
        return batch.cost_left(batch.job_params(batch.table_row(job.params)),
                               os.path.join(directory, job.out), rate)
    p = job.params
    return cost.ramp_cost(params.defaults(h5schema.read_run(p["source"]).attrs), p["rate"],
                           p["thetaEnd"], rate)


def pending(jobs, directory, known=()):
    """(to run, kept failed) among ``jobs``, leaving out the file names in ``known``. A kept
    failed result is a measurement (a slope where the mixture does not flow steadily, say):
    the deterministic job would fail again, so it is not re-run. A job whose result ran to its
    end, steady or not, is done: the plan decides what follows."""
    fresh = [j for j in jobs if j.out not in known
             and not ran_to_end(os.path.join(directory, j.out))]
    kept = [j for j in fresh if failed_before(os.path.join(directory, j.out))]
    return [j for j in fresh if j not in kept], kept


def plan_lines(jobs, todo, kept_failed):
    """What the command says of its plan before it runs anything: the count, the kept
    failures, then each job to run (method, kind, result, what it starts from)."""
    lines = [f"{len(jobs)} jobs: {len(jobs) - len(todo) - len(kept_failed)} complete, "
             f"{len(todo)} to run"]
    lines += [f"  failed before, kept, not run again: {j.out} (delete it to run it again)"
              for j in kept_failed]
    lines += [f"  {j.method} {j.kind} {j.out}" + (f" (after {', '.join(j.needs)})" if j.needs
                                                 else "") for j in todo]
    return lines


def command(job, directory, tmp, deadline=None, rate=cost.RATE):
    """The command line of one job (chute runs through campaigns/run, ramps campaigns/ramps);
    a chute run stops itself at ``deadline`` (epoch s). A run's one-row table is written to
    the folder ``tmp``."""
    if job.kind == "run":
        table = os.path.join(tmp, job.out[:-3] + ".table")
        batch.write_table(table, [batch.table_row(job.params)])
        return driver.script("run", table, "--out", directory, "--jobs", "1",
                             *driver.until_args(deadline, rate))
    p = job.params
    theta = h5schema.read_run(p["source"]).attrs["theta"]
    return driver.script("ramps", directory, "--only", os.path.basename(p["source"]),
                         "--rate", repr(p["rate"]), "--to", repr(p["thetaEnd"]),
                         "--theta", repr(theta), "--jobs", "1")


class Processes:
    """How the local jobs of a call run: each in a process of its own (:func:`command`), its
    output to a log in the folder ``tmp``, printed if the job fails; a ramp in its own process
    group, stopped whole (deadline, SIGTERM), a chute run stopped by SIGTERM to campaigns/run,
    which stops its jobs with a checkpoint. The launch, stop and on_end of
    lib.campaigns.jobqueue.Queue."""

    def __init__(self, directory, tmp, deadline=None, rate=cost.RATE):
        self.directory, self.tmp, self.deadline, self.rate = directory, tmp, deadline, rate

    def log_of(self, job):
        return os.path.join(self.tmp, os.path.basename(job.out) + ".log")

    def launch(self, job):
        log = open(self.log_of(job), "w")
        try:
            return subprocess.Popen(command(job, self.directory, self.tmp, self.deadline,
                                            self.rate), stdout=log, stderr=subprocess.STDOUT,
                                    start_new_session=job.kind != "run")
        finally:
            log.close()

    def stop(self, proc, job):
        driver.stop(proc, group=job.kind != "run")

    def on_end(self, job, ok):
        if not ok:
            print(open(self.log_of(job)).read()[-2000:], file=sys.stderr)


def say(text, error=False):
    """A line of the queue's progress, on stdout (stderr if ``error``), at once."""
    print(text, file=sys.stderr if error else sys.stdout, flush=True)


def run_queue(todo, kept_failed, replan, directory, slots, deadline=None, rate=cost.RATE,
              tool=TOOL):
    """Run the jobs ``todo`` on ``slots`` cores (lib.campaigns.jobqueue.Queue, each job by
    :class:`Processes`), ``replan(started)`` after each; within a sitting up to ``deadline``
    (epoch s, or None) at ``rate`` particle-steps/s. Exit status: 0, 1 if a job failed in this
    call, 4 if interrupted (Ctrl-C or SIGTERM: the running jobs are stopped, chute runs
    checkpoint). ``tool`` names the command in its messages."""
    until = time.strftime("%H:%M", time.localtime(deadline)) if deadline is not None else ""
    with tempfile.TemporaryDirectory() as tmp:
        procs = Processes(directory, tmp, deadline, rate)
        queue = jobqueue.Queue(
            todo, slots, launch=procs.launch, stop=procs.stop,
            complete=lambda out: ran_to_end(os.path.join(directory, out)), replan=replan,
            kept_failed=kept_failed, cost=lambda job: job_seconds(job, directory, rate),
            deadline=deadline, until=until, say=say)
        try:
            with driver.sigterm_as_interrupt():
                queue.run(on_end=procs.on_end)
        except KeyboardInterrupt:   # Ctrl-C or SIGTERM: every job stops, chute runs checkpoint
            print(f"{tool}: interrupted: stopping the running jobs (chute runs checkpoint; the "
                  f"command again resumes them)", file=sys.stderr, flush=True)
            queue.stop_all()
            return driver.INTERRUPTED
    if queue.later:
        print(f"{len(queue.later)} job(s) left for the next sitting (run the command again)")
    new = [j for j in queue.failed if j not in kept_failed]
    if new:
        print(f"{len(new)} job(s) failed: {[j.out for j in new]}", file=sys.stderr)
        return driver.FAILED
    return driver.DONE


# --- SLURM rounds -------------------------------------------------------------------------

def table_starts(table, directory):
    """[(path, validated parameters)] of the table's rows that start a friction law: at a start
    slope (lib.study.frictionmethods.is_start_slope) and not continued by a later row (``init=``
    its result: the continuation starts the law, lib.study.catalogue.is_continuation)."""
    rows = [(row, batch.job_params(row)) for _, row in batch.read_table(table)]
    continued = {os.path.basename(p["init"]) for _, p in rows if p["init"]}
    out = []
    for row, p in rows:
        path = os.path.join(directory, batch.job_name(row, p) + ".h5")
        if frictionmethods.is_start_slope(p["theta"]) and os.path.basename(path) not in continued:
            out.append((path, p))
    return out


def submittable(name, out, queued, record):
    """(True if the run ``name`` has to be submitted, why not in one line or None): not if its
    result in ``out`` ran to its end or failed (kept: a measurement), nor if it is ``queued``
    ({name: task}), nor if the submission ``record`` (lib.campaigns.slurm.read_record) has
    it :data:`MAX_SUBMISSIONS` times already (that one is said)."""
    path = os.path.join(out, name + ".h5")
    if ran_to_end(path) or failed_before(path) or name in queued:
        return False, None
    if slurm.submissions_of(record, name) >= MAX_SUBMISSIONS:
        return False, (f"  not submitted again: {name} (submitted {MAX_SUBMISSIONS} times "
                       f"without a result; see its log)")
    return True, None


def law_groups(jobs, out, queued, fresh):
    """{task ids to wait for (sorted tuple): [table rows]} of the chute runs among ``jobs``
    that ``fresh(name)`` says to submit, each after the queued tasks ({name: (task, ...)}) of
    what it starts from; a run whose start is neither complete in ``out`` nor queued waits
    for a later round."""
    groups, seen = {}, set()
    for job in jobs:
        name = job.out[:-3]
        if job.kind != "run" or name in seen or not fresh(name):
            continue
        seen.add(name)
        after = set()
        for need in job.needs:
            if ran_to_end(os.path.join(out, need)):
                continue
            if need[:-3] in queued:
                after.add(queued[need[:-3]][0])
            else:
                after = None                # what it starts from is not there: a later round
                break
        if after is not None:
            groups.setdefault(tuple(sorted(after)), []).append(batch.table_row(job.params))
    return groups


def planning_command(table, out, site, to_targets=False, docs=None, law_settings=None,
                     python=sys.executable):
    """The command line of a round's planning job: this command again on the same table and
    folder, with the same options."""
    return driver.script("friction", "--table", os.path.abspath(table), "--dir", out, "--slurm",
                         *site.args(), python=python) + \
        (["--to-targets"] if to_targets else []) + (["--docs", docs] if docs else []) + \
        (["--law-settings", law_settings] if law_settings else [])


def submit_rows(rows, path, out, site, after=()):
    """campaigns/run --slurm on ``rows`` (table rows, written to the table ``path``) into
    ``out``, after the tasks ``after`` (``afterok``; each row then runs only if its start is a
    steady flow); its output passed on. (exit status, the array id it submitted or None)."""
    batch.write_table(path, rows)
    dep = ([f"--sbatch-arg=--dependency=afterok:{':'.join(sorted(after))}",
            "--sbatch-arg=--kill-on-invalid-dep=yes", "--steady-start"] if after else [])
    r = subprocess.run(driver.script("run", path, "--out", out, "--slurm", *dep, *site.args()),
                       cwd=driver.ROOT, capture_output=True, text=True)
    sys.stdout.write(r.stdout)
    sys.stderr.write(r.stderr)
    m = re.search(r"submitted: array (\d+)", r.stdout)
    return r.returncode, (m.group(1) if m else None)


def last_job(record, queue, out):
    """Once no run of ``out`` is queued: ('queued', id) if the study's last job (aggregation,
    docs) is in the ``queue``, ('done', id) if it ran after the newest result and exited 0,
    else ('submit', None): it is to be submitted."""
    finals = [s.get("final") for s in record["submissions"] if s.get("final")]
    if finals and finals[-1] in queue:
        return "queued", finals[-1]
    done = os.path.join(out, "slurm", "tasks", "final.exit")
    newest = max([os.path.getmtime(f) for f in finished(out)], default=0.0)
    if finals and os.path.exists(done) and os.path.getmtime(done) > newest and \
            slurm.parse_exit_record(open(done).read())["exit"] == 0:
        return "done", finals[-1]
    return "submit", None


def slurm_round(table, checked, directory, stop, site, to_targets=False, docs=None,
                law_settings=None):
    """One round of the study on SLURM (``--slurm``, campaigns/friction's docstring): the
    table's rows without a result and not queued, the law runs of ``checked`` (the sources) and
    of the table's start states still queued, a planning job after them; or, once every run
    has ended, the aggregation (and docs). Exit status."""
    out = os.path.abspath(directory)
    os.makedirs(os.path.join(out, "slurm", "tasks"), exist_ok=True)
    lock = open(os.path.join(out, "slurm", "plan.lock"), "w")
    fcntl.flock(lock, fcntl.LOCK_EX)        # one planner at a time on a folder
    me = os.environ.get("SLURM_JOB_ID", "")
    record = slurm.read_record(out)
    queue = slurm.queue()
    if queue is None:
        return driver.refuse(TOOL, "squeue cannot reach a SLURM controller")
    waiting = [j for j in slurm.planning_jobs(record) if j in queue and j != me]
    if waiting:
        print(f"planning job {waiting[-1]} is queued: it plans and submits the next round "
              f"(nothing submitted)")
        return driver.DONE
    stamp = slurm.stamp()
    submitted = []

    def fresh(name):
        ok, why = submittable(name, out, queued, record)
        if why:
            print(why, file=sys.stderr)
        return ok

    def round_table(tag):
        return os.path.join(out, "slurm", f"round-{stamp}-{tag}.table")

    # the table's own rows (the profile runs)
    queued = slurm.queued_rows(record, queue)
    if table:
        rows = [(row, batch.job_params(row)) for _, row in batch.read_table(table)]
        missing = [row for row, p in rows if fresh(batch.job_name(row, p))]
        if missing:
            code, array = submit_rows(missing, round_table("table"), out, site)
            submitted += [array] if array else []
            if code != 0:
                return driver.FAILED
    record, queue = slurm.read_record(out), slurm.queue() or {}
    queued = slurm.queued_rows(record, queue)
    # the laws: planned from the start states there, and from those still queued
    jobs = plan_all(checked, directory, "c", to_targets, stop)
    have = {os.path.basename(s) for s, _ in checked}
    for path, p in table_starts(table, directory) if table else []:
        name = os.path.basename(path)[:-3]
        if name + ".h5" not in have and name in queued:
            jobs += frictionmethods.plan(path, p, batch.result_name, "c", stop=stop)
    for i, (after, rows) in enumerate(sorted(law_groups(jobs, out, queued, fresh).items())):
        code, array = submit_rows(rows, round_table(f"laws{i}"), out, site, after)
        submitted += [array] if array else []
        if code:
            return driver.FAILED
    record, queue = slurm.read_record(out), slurm.queue() or {}
    queued = slurm.queued_rows(record, queue)
    arrays = sorted({tid.split("_")[0] for tid, _, _ in queued.values()})
    if arrays:
        script = os.path.join(out, "slurm", f"{stamp}-plan.sbatch")
        with open(script, "w") as f:
            f.write(slurm.round_script(
                root=driver.ROOT, out=out,
                command=planning_command(table, out, site, to_targets, docs, law_settings),
                dependency="afterany:" + ":".join(arrays), partition=site.partition,
                extra=site.sbatch_args, setup=site.setup, python=sys.executable))
        job = slurm.submit(script)
        slurm.record_round(out, stamp, plan=job)
        print(f"round: {len(queued)} run(s) queued ({len(submitted)} array(s) submitted now); "
              f"planning job {job} after them (afterany)")
        return driver.DONE
    state, final = last_job(record, queue, out)
    if state == "queued":
        print(f"every run has ended; the last job {final} is queued")
    elif state == "done":
        print(f"every run has ended and the last job {final} ran after the newest result: "
              f"nothing to submit")
    elif docs:
        script = os.path.join(out, "slurm", f"{stamp}-final.sbatch")
        with open(script, "w") as f:
            f.write(slurm.docs_script(root=driver.ROOT, out=out, partition=site.partition,
                                      extra=site.sbatch_args, setup=site.setup,
                                      python=sys.executable, docs=docs == "study"))
        job = slurm.submit(script)
        slurm.record_round(out, stamp, final=job, note="docs" if docs == "study" else
                           "aggregate")
        print(f"every run has ended: aggregation{' and docs' if docs == 'study' else ''} "
              f"job {job}")
    else:
        print("every run has ended: nothing left to submit")
    return driver.DONE


# --- the command ----------------------------------------------------------------------------

def drive(*, sources=(), table=None, directory=None, methods=frictionmethods.CAMPAIGN, jobs=2,
          until=None, rate=cost.RATE, to_targets=False, dry_run=False, slurm=False, docs=None,
          site=driver.Site(), law_settings=None):
    """campaigns/friction (its docstring): check every option and source (a bad one is refused
    in one line before any work), then plan, and run the jobs here (``jobs`` at once, within
    the sitting ``until``: HH:MM or +MINUTES), or submit one SLURM round (``slurm``), or only
    say the plan (``dry_run``). ``rate``: particle-steps/s of one core, for the sitting and the
    targets' cost. Exit status: 0, 1 a job failed, 2 refused, 4 interrupted."""
    try:
        stop = parse_law_settings(law_settings)
        check_options(methods, slurm, to_targets)
        deadline = driver.deadline(until, time.time(), announce=False)
        if slurm and table and directory and not dry_run:
            os.makedirs(directory, exist_ok=True)   # from an empty folder: the table's rows first
        directory = results_folder(directory, sources, table)
    except ValueError as err:
        return driver.refuse(TOOL, err)
    directory = os.path.relpath(os.path.abspath(directory), driver.ROOT)
    try:
        checked, left_out = sources_of(
            sources, batch.table_sources(table, directory) if table else [], directory)
        for name, why in left_out:
            print(f"  no law from {name}: not a steady flow ({why})")
        if slurm and not dry_run:
            os.chdir(driver.ROOT)
            return slurm_round(table, checked, directory, stop, site, to_targets, docs,
                               law_settings)
        planned = plan_all(checked, directory, methods, to_targets, stop)
    except (ValueError, OSError) as err:
        return driver.refuse(TOOL, err)
    os.chdir(driver.ROOT)
    todo, kept_failed = pending(planned, directory)
    print("\n".join(plan_lines(planned, todo, kept_failed)), flush=True)
    if to_targets:    # their inputs exist: each costs at most its cap
        targets = target_jobs(checked, directory, stop)
        extra = [j for j in todo if j in targets]
        print(f"{len(extra)} jobs to the targets: "
              f"{sum(job_seconds(j, directory, rate) for j in extra) / 60:.0f} core-min at "
              f"{rate:.3g} particle-steps/s")
    if dry_run:
        return driver.DONE
    return run_queue(todo, kept_failed,
                     lambda started: pending(plan_all(checked, directory, methods, to_targets,
                                                      stop), directory, started),
                     directory, jobs, deadline, rate)
