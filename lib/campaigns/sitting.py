"""Which jobs fit in a sitting: start only what can end before a deadline.

A checkpoint resumes only on the machine that wrote it, and a machine may not come back: a
job that is still running when the sitting ends is lost with the machine. ``campaigns/run``,
``campaigns/friction`` and ``campaigns/reproduce`` take ``--until HH:MM`` and start a job only
if its estimated cost (lib.study.cost.job_cost at the tEnd cap, or what is left of it after a
checkpoint) ends before then on the cores it has; at the deadline they stop what still runs
with SIGTERM (chute runs checkpoint, exit 4).

Pure functions; times in seconds (epoch or durations), costs in core-seconds.
"""
from __future__ import annotations

import datetime as _dt
import heapq

__all__ = ["parse_until", "fit_in_sitting", "left_fraction", "describe", "left_line",
           "RECENT_PAST_H"]

#: hours: an HH:MM that passed less than this long ago is refused (a sitting of hours, not of
#: a day: it is a mistake), one that passed longer ago is tomorrow's (a night's sitting)
RECENT_PAST_H = 6.0


def parse_until(text, now):
    """The deadline ``text`` as epoch seconds: ``HH:MM`` (local time: today's, or tomorrow's if
    today's passed more than :data:`RECENT_PAST_H` hours before ``now``, epoch seconds),
    ``+MINUTES`` from ``now``, or ``@EPOCH`` (as is, even if past: how a driver hands its
    deadline on). ValueError in one line if it is none of these, or an HH:MM that has just
    passed (taking it as tomorrow's would start every job)."""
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
        ago = (now - at.timestamp()) / 3600.0
        if ago < RECENT_PAST_H:
            raise ValueError(f"--until={text!r} has passed (it is "
                             f"{_dt.datetime.fromtimestamp(now):%H:%M}); give a later time or "
                             f"+MINUTES")
        at += _dt.timedelta(days=1)
    return at.timestamp()


def describe(deadline, now):
    """The deadline (epoch s) in words for the line a driver prints: 'today 18:10 (in 0 h 21
    min)', 'tomorrow 02:00 (...)', or 'passed' with the time."""
    at, day = _dt.datetime.fromtimestamp(deadline), _dt.datetime.fromtimestamp(now).date()
    which = {0: "today", 1: "tomorrow"}.get((at.date() - day).days, f"{at:%Y-%m-%d}")
    left = deadline - now
    if left <= 0:
        return f"{which} {at:%H:%M} (passed)"
    return f"{which} {at:%H:%M} (in {int(left // 3600)} h {int(left % 3600 // 60)} min)"


def left_line(name, cost, by="the deadline"):
    """What a driver says of the job ``name`` it does not start: its ``cost`` (core-seconds,
    in core-minutes) does not end ``by`` the deadline (its time, HH:MM, or 'the deadline')."""
    return (f"left for the next sitting: {name} (up to {cost / 60:.0f} core-min, does not end "
            f"by {by})")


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
