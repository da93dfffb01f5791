"""What the campaign drivers (campaigns/run, campaigns/friction, campaigns/reproduce) do the same
way: their exit statuses and refusals, the command lines by which one starts another, the
SLURM site options they pass on, the committed results they refuse to touch, and their
processes (a SIGTERM taken as Ctrl-C, passed on to a job or its whole process group, waited
for).

Times are epoch seconds, rates particle-steps per second of one core (lib.study.cost.RATE).
"""
from __future__ import annotations

import contextlib
import dataclasses
import os
import signal
import sys
import threading
import time

from lib.campaigns import sitting
from lib.study import results

__all__ = ["ROOT", "DONE", "FAILED", "REFUSED", "INTERRUPTED", "refuse", "deadline", "until_args",
           "script", "Site", "committed_refusals", "sigterm_as_interrupt", "stop",
           "stop_group", "watch_stderr", "keep_log"]

#: the package's root: the campaign commands are ROOT/campaigns/<name>
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

#: exit statuses of every driver: done; a job failed (the others ran); refused before any
#: work; interrupted (the running jobs stopped, chute runs with a checkpoint)
DONE, FAILED, REFUSED, INTERRUPTED = 0, 1, 2, 4


def refuse(tool, reason):
    """Print the one-line refusal '<tool>: refused: <reason>' on stderr; :data:`REFUSED`."""
    print(f"{tool}: refused: {reason}", file=sys.stderr)
    return REFUSED


def deadline(until, now, announce=True):
    """The sitting's deadline (epoch s) of the option ``until`` (HH:MM, +MINUTES or a driver's
    @EPOCH, lib.campaigns.sitting.parse_until: ValueError in one line), None without one;
    ``announce`` prints 'sitting until today 18:10 (in 0 h 21 min)', except for a deadline
    handed on by a driver (@EPOCH): that driver has said it."""
    if until is None:
        return None
    at = sitting.parse_until(until, now)
    if announce and not str(until).startswith("@"):
        print(f"sitting until {sitting.describe(at, now)}", flush=True)
    return at


def until_args(deadline, rate):
    """The options by which a driver hands its ``deadline`` (epoch s, or None: no sitting) and
    its ``rate`` (particle-steps/s) on to the driver it starts: ``--until @EPOCH --rate R``."""
    if deadline is None:
        return []
    return ["--until", f"@{deadline:.0f}", "--rate", repr(rate)]


def script(name, *args, python=sys.executable, root=ROOT):
    """The command line of the campaign command ``name`` (campaigns/<name>) with ``args``;
    ``root`` '' gives its path relative to the package's root (a driver that runs from it)."""
    return [python, os.path.join(root, "campaigns", name), *map(str, args)]


@dataclasses.dataclass(frozen=True)
class Site:
    """The SLURM site options a driver passes on to the drivers it submits through:
    ``partition`` (sbatch --partition), ``sbatch_args`` (extra sbatch options), ``setup``
    (shell lines run first in every job)."""

    partition: str | None = None
    sbatch_args: tuple = ()
    setup: tuple = ()

    def args(self):
        """The same options as command-line arguments of campaigns/run or campaigns/friction."""
        return ([f"--partition={self.partition}"] if self.partition else []) + \
            [f"--sbatch-arg={x}" for x in self.sbatch_args] + [f"--setup={x}" for x in self.setup]


def committed_refusals(problems, tracked=results.tracked):
    """One line per result of ``problems`` [(path, status)] that git tracks
    (``tracked(paths)``, lib.study.results.tracked): a committed result is never moved,
    replaced or run again behind the user's back; each line says what is wrong with it and
    how to restore it or run it again (lib.study.results.committed_problem)."""
    committed = tracked([path for path, _ in problems])
    return [results.committed_problem(path, status) for path, status in problems
            if path in committed]


@contextlib.contextmanager
def sigterm_as_interrupt():
    """Within: a SIGTERM to the driver raises KeyboardInterrupt, as Ctrl-C does, so that one
    handler stops its jobs either way; the default is back once the block is left."""
    def interrupted(signum, frame):
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, interrupted)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


def stop(proc, group=False):
    """SIGTERM to ``proc``, or (``group``) to the whole process group it leads (started with
    ``start_new_session``: a ramp and its YADE, yade-batch and its jobs)."""
    if group:
        os.killpg(proc.pid, signal.SIGTERM)
    else:
        proc.send_signal(signal.SIGTERM)


def stop_group(proc, grace=900, poll=2.0):
    """SIGTERM the process group led by ``proc`` (started with start_new_session) and wait
    until every process of it has exited: chute runs finish their chunk and checkpoint, the
    orphaned ones too; SIGKILL after ``grace`` seconds."""
    pgid = proc.pid
    try:
        os.killpg(pgid, signal.SIGTERM)
    except ProcessLookupError:
        return
    end = time.time() + grace
    while time.time() < end:
        proc.poll()                     # reap the leader: a zombie stays in its group
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return
        time.sleep(poll)
    os.killpg(pgid, signal.SIGKILL)


def watch_stderr(proc, out=None):
    """Pass ``proc``'s stderr on to ``out`` (default sys.stderr), line by line, from a thread;
    the returned list gets the last line of each traceback of a thread of yade-batch that runs
    a job (runJob). A job whose shell line failed (its log could not be made) kills that
    thread, and yade-batch then waits for it forever."""
    broken, trace = [], []

    def pump():
        sink = out or sys.stderr
        for line in proc.stderr:
            sink.write(line)
            sink.flush()
            if line.startswith(("Exception ignored in thread", "Exception in thread")):
                trace.append(line)
            elif trace and "runJob" in line:
                trace.append(line)
            elif trace and line.strip() and not line.startswith((" ", "\t", "Traceback")):
                if any("runJob" in t for t in trace):
                    broken.append(line.strip())     # the exception's own line
                trace.clear()
    threading.Thread(target=pump, daemon=True).start()
    return broken


def keep_log(log):
    """Move an existing ``log`` to <log minus .log>.<its mtime>[.n].log (never overwritten)."""
    if not os.path.exists(log):
        return
    stamp = time.strftime("%Y%m%dT%H%M%S", time.localtime(os.path.getmtime(log)))
    base, n = f"{log[:-4]}.{stamp}", 0
    kept = base + ".log"
    while os.path.exists(kept):
        n += 1
        kept = f"{base}.{n}.log"
    os.replace(log, kept)
