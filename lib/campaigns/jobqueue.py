"""Jobs that start from each other's results, run a few at a time within a sitting: the
scheduling of campaigns/friction, apart from how a job is started or stopped.

A job (lib.study.frictionmethods.Job: ``out``, its result's name, ``needs``, the names it starts
from, ``kind`` 'run' or 'ramp') starts as soon as a core is free and what it needs is
complete, in the order of the plan; a job whose start failed is skipped; before a
``deadline`` (epoch s) a job starts only if its cost ends by then (lib.campaigns.sitting.fit_in_sitting),
else it is left for the next sitting, with what waits on it. After each job the plan is made
again (a slope found unsteady narrows a mixture's range). At the deadline the jobs without a
checkpoint of their own (ramps) are stopped; chute runs stop themselves (campaigns/run
--until), and a job that ended at the deadline without its result is paused, not failed.

The caller gives what touches processes and files: ``launch(job)`` returns a process
(``poll()``: None while it runs, as subprocess.Popen), ``stop(proc, job)`` ends one,
``complete(out)`` and ``replan(started)`` read the results folder (``started``: the names
already started, done, failed or left; it returns (jobs to run, kept failed jobs)),
``cost(job)`` the core-seconds a job may still take. Messages go to ``say(text, error)``.
"""
from __future__ import annotations

import time

from lib.campaigns import sitting

__all__ = ["Queue"]


class Queue:
    """The jobs of one call: ``todo`` (in priority order) until each is ``done``, ``failed``
    (its result not complete, or what it needs failed) or ``later`` (left for the next
    sitting); ``kept_failed``, failed results kept from earlier calls, count as failed for
    what needs them. At most ``slots`` run at once."""

    def __init__(self, todo, slots, *, launch, stop, complete, replan, kept_failed=(),
                 cost=None, deadline=None, until="", say=None, clock=time.time):
        self.todo, self.slots = list(todo), slots
        self.launch, self.stop, self.complete, self.replan = launch, stop, complete, replan
        self.cost, self.deadline, self.until, self.clock = cost, deadline, until, clock
        self.say = say or (lambda text, error=False: None)
        self.running, self.done, self.later = [], [], []
        self.failed = list(kept_failed)

    def past_deadline(self):
        return self.deadline is not None and self.clock() >= self.deadline

    def fill(self):
        """Start what can start now, in order, while a slot is free."""
        failed = {j.out for j in self.failed}
        for job in list(self.todo):
            if len(self.running) >= self.slots:
                break
            if failed & set(job.needs):
                self.todo.remove(job)
                self.failed.append(job)
                self.say(f"skipped {job.out}: what it starts from failed")
                continue
            if not all(self.complete(n) for n in job.needs):
                continue
            self.todo.remove(job)
            if self.deadline is not None:
                cost = self.cost(job)
                if not sitting.fit_in_sitting([cost], 1, self.deadline - self.clock())[0]:
                    self.later.append(job)
                    self.say(sitting.left_line(job.out, cost, self.until))
                    continue
            self.say(f"start {job.method} {job.out}")
            self.running.append((self.launch(job), job))

    def strand(self):
        """With nothing running, what is still to do cannot start: left for the next sitting
        if it waits on a job left there, else failed (its needs are not complete). True if
        anything was stranded."""
        if self.running or not self.todo:
            return False
        left = {k.out for k in self.later}
        waiting = [j for j in self.todo if set(j.needs) & left]
        for job in waiting:
            self.say(f"left for the next sitting: {job.out} (after {', '.join(job.needs)})")
        self.later += waiting
        for job in self.todo:
            if job not in waiting:
                self.say(f"cannot start {job.out}: {job.needs} not complete", error=True)
                self.failed.append(job)
        self.todo = []
        return True

    def stop_at_deadline(self):
        """Past the deadline, stop the running jobs that have no checkpoint (once each)."""
        if not self.past_deadline():
            return
        for proc, job in self.running:
            if job.kind != "run" and proc.poll() is None and job not in self.later:
                self.later.append(job)
                self.say(f"stopped {job.out} at the deadline (a ramp has no checkpoint)")
                self.stop(proc, job)

    def collect(self):
        """Take in the jobs that ended: [(job, ok)] of those done or failed (a job that ended
        at the deadline without its result is paused, in ``later``); the plan is made again
        after each."""
        ended = []
        for proc, job in list(self.running):
            if proc.poll() is None:
                continue
            self.running.remove((proc, job))
            ok = self.complete(job.out)
            if not ok and self.past_deadline():
                if job not in self.later:
                    self.later.append(job)
                self.say(f"paused {job.out}: stopped at the deadline")
                continue
            self.say(("done   " if ok else "FAILED ") + job.out)
            self.done.append(job)
            if not ok:
                self.failed.append(job)
            ended.append((job, ok))
            self._replan()
        return ended

    def _replan(self):
        started = ({j.out for j in self.done + self.failed + self.later}
                   | {job.out for _, job in self.running})
        fresh, kept = self.replan(started)
        before, after = {j.out for j in self.todo}, {j.out for j in fresh}
        for j in fresh:
            if j.out not in before:
                self.say(f"added  {j.method} {j.kind} {j.out}")
        for out in sorted(before - after):
            self.say(f"dropped {out}: above the slope where the mixture stopped flowing steadily")
        self.todo = fresh
        self.failed += [j for j in kept if j not in self.failed]

    def stop_all(self):
        """Stop every running job and wait for it (Ctrl-C, SIGTERM)."""
        for proc, job in self.running:
            if proc.poll() is None:
                try:
                    self.stop(proc, job)
                except ProcessLookupError:
                    pass
        for proc, _ in self.running:
            proc.wait()

    def run(self, pause=5.0, on_end=None):
        """Run until every job is done, failed or left: fill, wait ``pause`` s, stop what the
        deadline stops, collect (``on_end(job, ok)`` for each job that ended)."""
        while self.todo or self.running:
            self.fill()
            if self.strand():
                break
            time.sleep(pause)
            self.stop_at_deadline()
            for job, ok in self.collect():
                if on_end is not None:
                    on_end(job, ok)
