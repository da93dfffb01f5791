"""How a run process owns its result and how it is stopped.

- ``hold_lock``: chute.py and ramp.py hold ``<out>.lock`` for their whole life, so two
  processes never run, checkpoint and write one result (a campaign job and a hand-started run
  of the same name, say). ``fcntl.flock`` locks belong to the open file: the kernel drops them
  when the process ends, also on kill -9, so a stale lock file (left by a kill) is harmless.
  ``release_lock`` removes the file on every ordinary exit, refusals included; a holder checks
  after locking that the path still names the file it locked, so removing it cannot let two
  processes in.
- ``stop_on_signal``: SIGTERM or SIGINT (kill, Ctrl-C, the end of a session) only set a flag,
  which the run checks between its chunks to save what it has and exit; a second signal kills.
"""
from __future__ import annotations

import fcntl
import os
import signal
import sys

__all__ = ["hold_lock", "release_lock", "release_all", "stop_on_signal"]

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


def stop_on_signal(run, who):
    """On SIGTERM or SIGINT set ``run.interrupted`` to the signal's name (the run stops at its
    next check and keeps what it has); a second signal restores the default and kills at once.
    ``who`` names the script in the message."""

    def handler(signum, frame):
        if run.interrupted is not None:
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)
        run.interrupted = signal.Signals(signum).name
        print(f"{who}: {run.interrupted} received: stopping at the end of this chunk",
              file=sys.stderr, flush=True)

    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, handler)
