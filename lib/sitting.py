"""Which jobs fit in a sitting: start only what can end before a deadline.

A checkpoint resumes only on the machine that wrote it, and a machine may not come back: a
job that is still running when the sitting ends is lost with the machine. ``campaigns/run``,
``campaigns/friction`` and ``campaigns/reproduce`` take ``--until HH:MM`` and start a job only
if its estimated cost (lib.batch.job_cost at the tEnd cap, or what is left of it after a
checkpoint) ends before then on the cores it has; at the deadline they stop what still runs
with SIGTERM (chute runs checkpoint, exit 4).

Pure functions; times in seconds (epoch or durations), costs in core-seconds.
"""
from __future__ import annotations

import datetime as _dt
import heapq

__all__ = ["parse_until", "fit_in_sitting", "left_fraction"]


def parse_until(text, now):
    """The deadline ``text`` as epoch seconds: ``HH:MM`` (local time, today, or tomorrow if
    that has passed at ``now``, epoch seconds), ``+MINUTES`` from ``now``, or ``@EPOCH`` (as
    is, even if past: how a driver hands its deadline on). ValueError in one line if it is
    none of these."""
    text = str(text).strip()
    try:
        if text.startswith("@"):
            return float(text[1:])
        if text.startswith("+"):
            minutes = float(text[1:])
            if not minutes > 0:
                raise ValueError
            return float(now) + 60.0 * minutes
        hh, mm = (int(x) for x in text.split(":"))
        at = _dt.datetime.fromtimestamp(now).replace(hour=hh, minute=mm, second=0, microsecond=0)
    except ValueError:
        raise ValueError(f"--until={text!r}: give a local time HH:MM, +MINUTES (a positive "
                         f"number) or @EPOCH") from None
    if at.timestamp() <= now:
        at += _dt.timedelta(days=1)
    return at.timestamp()


def left_fraction(t_done, t_end):
    """Share of a run's cost still to pay after a checkpoint at ``t_done`` of its ``t_end``
    cap (t0): 1 with no checkpoint (``t_done`` None), never below 0."""
    if t_done is None:
        return 1.0
    return max(0.0, 1.0 - float(t_done) / float(t_end))


def fit_in_sitting(costs, cores, seconds_left):
    """[bool] per job of ``costs`` (core-seconds, in run order, one core each): whether it is
    started in this sitting. Jobs go in order to the core that frees first; a job that would
    end after ``seconds_left`` is left for the next sitting and the later ones still get
    their chance (a short job can fit where a long one does not)."""
    if cores < 1:
        raise ValueError(f"cores={cores}: need at least one")
    free = [0.0] * int(cores)
    heapq.heapify(free)
    take = []
    for cost in costs:
        start = free[0]
        ok = start + float(cost) <= seconds_left
        if ok:
            heapq.heapreplace(free, start + float(cost))
        take.append(ok)
    return take
