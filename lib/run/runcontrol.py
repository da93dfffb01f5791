"""How a run process owns its result and how it is stopped.

- ``hold_lock``: chute.py and ramp.py hold ``<out>.lock`` for their whole life, so two
  processes never run, checkpoint and write one result (a campaign job and a hand-started run
  of the same name, say). ``fcntl.flock`` locks belong to the open file: the kernel drops them
  when the process ends, also on kill -9, so a stale lock file (left by a kill) is harmless.
  ``release_lock`` removes the file on every ordinary exit, refusals included; a holder checks
  after locking that the path still names the file it locked, so removing it cannot let two
  processes in.
- ``stop_on_signal``: SIGTERM or SIGINT (kill, Ctrl-C, a sitting's deadline, a SLURM time limit) set a flag and
  (``on_stop``) pause the simulation, so that the run saves what it has and exits within
  seconds whatever its chunk length (Python runs a handler only while Python runs: chute.py
  waits for each chunk in short sleeps); a second signal kills at once.
"""
from __future__ import annotations

import fcntl
import os
import signal
import sys

__all__ = ["hold_lock", "release_lock", "release_all", "stop_on_signal", "STOP_MARK"]

#: what the first SIGTERM makes a run print (lib.campaigns.slurm's batch shell looks for it in the log)
STOP_MARK = "received: stopping"

_HELD = []          # open lock files: kept referenced until the process ends


def hold_lock(out):
    """Take the lock on ``out``.lock for the rest of the process (or until :func:`release_lock`),
    or raise OSError saying that another process holds it. Creates the directory of ``out`` if
    needed."""
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    path = out + ".lock"
    while True:
        f = open(path, "a")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.close()
            raise OSError(f"out={out} is being run by another process ({path} is held)") from None
        try:
            same = os.stat(path).st_ino == os.fstat(f.fileno()).st_ino
        except FileNotFoundError:       # its holder removed it between our open and flock
            same = False
        if same:
            break
        f.close()
    _HELD.append((path, f))


def lock_held(out):
    """True if another process holds the lock on ``out``.lock (a run of ``out`` is going on,
    on this machine); a lock file left without a holder is not held."""
    path = out + ".lock"
    try:
        f = open(path, "r")
    except FileNotFoundError:
        return False
    with f:
        try:
            fcntl.flock(f, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        fcntl.flock(f, fcntl.LOCK_UN)
    return False


def release_lock(out):
    """Remove and unlock ``out``.lock if this process holds it (no-op otherwise)."""
    path = out + ".lock"
    for held in [h for h in _HELD if h[0] == path]:
        _HELD.remove(held)
        try:
            os.remove(path)             # while still locked: a newcomer sees no file or a new one
        except FileNotFoundError:
            pass
        held[1].close()


def release_all():
    """:func:`release_lock` every lock this process holds (a script's last act)."""
    for path, _ in list(_HELD):
        release_lock(path[:-len(".lock")])


def stop_on_signal(run, who, on_stop=None):
    """On SIGTERM or SIGINT set ``run.interrupted`` to the signal's name and call ``on_stop()``
    (chute.py: pause the simulation now; without it the run stops at the end of its chunk) so
    that it keeps what it has and exits; a second signal restores the default and kills at
    once. ``who`` names the script in the message."""

    def handler(signum, frame):
        if run.interrupted is not None:
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)
        run.interrupted = signal.Signals(signum).name
        print(f"{who}: {run.interrupted} {STOP_MARK} "
              + ("now: checkpoint, then exit" if on_stop else "at the end of this chunk"),
              file=sys.stderr, flush=True)
        if on_stop is not None:
            on_stop()

    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, handler)
