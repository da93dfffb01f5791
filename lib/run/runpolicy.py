"""The run policy of a chute run: what the run decides from its own record, as pure functions.

A chute run (yade_scripts/chute.py) calls :meth:`RunPolicy.check` after every chunk with its
time series so far (``lib.run.h5schema.TIMESERIES`` names -> (T,) arrays, t in t0) and the current
time t_now (t0), and acts on the :class:`Event` s it returns: prints their message, drops
profile frames before ``drop_before``'s time, stops once ``precision_reached`` is set. The
policy never sees YADE nor the profile accumulator: the precision test asks the caller for
<I_D> and its standard error over the profiles averaged from a given time, as two numbers.

Averaging (``t_avg_from``): with detectSteady=0, over [tEnd - tAvg, tEnd]. With detectSteady=1,
profile frames are kept from the start of the steady-state test span; once lib.physics.steady finds no
trend over the last 3 steadyWindow, averaging starts at t_steady = t_now - 3 steadyWindow and
the run stops when the relative error of <I_D> is at most ``precision`` after at least tAvg of
averaging. The state machine of detectSteady=1, tested in this order after each chunk:

- **lost**: steady for at least 6 windows, but a trend over the whole averaging window
  (lib.physics.steady.still_steady): averaging starts again;
- **stopped**: mean v_x below lib.physics.steady.STOPPED_VX over the last window: a static pile, averaged
  over that window, and the run is done (no other test runs);
- **steady**: not yet steady and no trend over the last 3 windows; else frames older than any
  possible window are dropped (**drop_before**);
- **precision**: steady for at least tAvg and <I_D> known to ``precision``, judged on the honest
  error of lib.physics.errors.precision_reached (or its block part below half the error floor, where
  averaging longer cannot help): done;
- **overlap** (both modes): while averaging, the mean overlap over the window passed
  ``overlapWarn`` (the paper's rigid limit), once.

A run that never becomes steady is averaged over its last tAvg and marked 'not steady'
(:meth:`RunPolicy.verdict`).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from lib.physics import errors
from lib.physics import steady as steady_state

__all__ = ["Event", "RunPolicy", "EVENT_KINDS", "projected_end"]

#: what :meth:`RunPolicy.check` may report
EVENT_KINDS = ("lost", "stopped", "steady", "drop_before", "precision", "overlap")

_EPS = 1e-9         # t0: sample times are sums of sampleEvery steps, compared with this slack


@dataclasses.dataclass(frozen=True)
class Event:
    """One decision: ``kind`` (EVENT_KINDS), the time it concerns ``t`` (t0: t_steady for
    'steady', the cut for 'drop_before', t_now otherwise) and the line to print ('' for
    'drop_before')."""

    kind: str
    t: float
    message: str = ""


def projected_end(t_from, t_at, rel_err, precision, t_least, t_cap):
    """Expected end (t0) of a run that averages from ``t_from`` until <I_D> is known to
    ``precision``, from the relative standard error ``rel_err`` it had at ``t_at`` (t0).

    A block error of a time average falls as 1/sqrt(averaging time) (and <I_D> has no error
    floor, lib.physics.errors.FLOOR), so the precision is reached after (t_at - t_from) (rel_err /
    precision)^2 of averaging; not before ``t_least`` (t0; the least averaging, t_from + tAvg)
    and at most ``t_cap`` (t0; tEnd). None when the error is not known (not finite).

    >>> projected_end(100.0, 300.0, 0.04, 0.02, 200.0, 3000.0)    # 4 times the 200 t0 averaged
    900.0
    """
    if not np.isfinite(rel_err) or t_at <= t_from:
        return None
    t_est = t_from + (t_at - t_from) * (rel_err / precision) ** 2
    return float(min(t_cap, max(t_least, t_est)))


class RunPolicy:
    """The decisions of one run with validated parameters ``p`` (lib.physics.params).

    State (saved in checkpoints, :attr:`STATE`): ``t_steady`` (t0 or None), ``precision_reached``,
    ``overlap_warned``.
    """

    STATE = ("overlap_warned", "t_steady", "precision_reached")

    def __init__(self, p, t_steady=None, precision_reached=False, overlap_warned=False):
        self.p = p
        self.t_steady = t_steady
        self.precision_reached = bool(precision_reached)
        self.overlap_warned = bool(overlap_warned)
        self.rel_err = None         # (t_now, relative error of <I_D>) at the last precision test

    def state(self) -> dict:
        """The state as plain values (JSON), for a checkpoint."""
        return {k: getattr(self, k) for k in self.STATE}

    # --- the averaging window
    def t_avg_from(self, t_now) -> float:
        """Start of the averaging window at time ``t_now`` (t0)."""
        p = self.p
        if p["detectSteady"]:
            return self.t_steady if self.t_steady is not None else t_now - p["tAvg"]
        return p["tEnd"] - p["tAvg"]

    def averaging(self, t_now) -> bool:
        """True once the run averages (steady found, or the last tAvg reached)."""
        if self.p["detectSteady"]:
            return self.t_steady is not None
        return t_now >= self.t_avg_from(t_now)

    def keeps_frame(self, t) -> bool:
        """Whether a profile frame sampled at ``t`` (t0) goes into the accumulator: all of them
        with detectSteady=1 (the window is decided later), else those of the last tAvg."""
        return bool(self.p["detectSteady"]) or t >= self.t_avg_from(t) - _EPS

    # --- after each chunk
    def check(self, ts, t_now, i_d_from=None) -> list:
        """The events at ``t_now`` (t0) from the time series ``ts`` ({name: (T,) array}).

        ``i_d_from(t_from)`` -> (<I_D>, its standard error) of the profiles averaged from
        ``t_from`` (t0), errors widened as every reader sees them; called only when the
        precision test is due. Updates the state and returns the events in the order decided.
        """
        p, events = self.p, []
        ts = {k: np.asarray(v, float) for k, v in ts.items()}
        t, w = ts["t"], p["steadyWindow"]
        if p["detectSteady"]:
            h = float(np.mean(ts["h_flow"][-10:])) if len(ts["h_flow"]) else 1.0
            watched = {"vx_mean": (ts["vx_mean"], None), "ekin": (ts["ekin"], None),
                       "h_flow": (ts["h_flow"], h), "y_large": (ts["y_large"], h)}
            if (self.t_steady is not None and t_now - self.t_steady >= 6 * w
                    and not steady_state.still_steady(t, watched, self.t_steady, t_now,
                                                      p["steadyTol"])):
                events.append(Event("lost", t_now, (
                    f"steady state since t={self.t_steady:.5g} lost at t={t_now:.5g} (a trend "
                    f"over the whole averaging window): averaging starts again")))
                self.t_steady, self.precision_reached, self.rel_err = None, False, None
            if t_now >= w and steady_state.is_stopped(ts["vx_mean"][t >= t_now - w - _EPS]):
                # a static pile: its creep decays smoothly towards 0, which a trend test relative
                # to a vanishing mean never accepts (or accepted with the deceleration inside
                # the span), and <I_D> = 0 has no relative precision: one still window decides,
                # and the pile is what is averaged
                self.t_steady = max(self.t_steady or 0.0, t_now - w)
                self.precision_reached = True
                events.append(Event("stopped", t_now, (
                    f"the layer has stopped (mean v_x < {steady_state.STOPPED_VX:g} over the "
                    f"last {w:g} t0): done")))
                return events
            if self.t_steady is None:
                if steady_state.is_steady(t, watched, t_now, w, p["steadyTol"]):
                    self.t_steady = t_now - 3 * w
                    events.append(Event("steady", self.t_steady, (
                        f"steady since t={self.t_steady:.5g} (no trend over {3 * w:g} t0)")))
                else:                   # frames older than any possible window are not needed
                    events.append(Event("drop_before",
                                        t_now - max(3 * w, p["tAvg"]) - p["sampleEvery"]))
            if (self.t_steady is not None and t_now - self.t_steady >= p["tAvg"] - _EPS
                    and i_d_from is not None):
                i_d, i_d_err = i_d_from(self.t_steady)
                done, rel, why = errors.precision_reached("I_D", i_d, i_d_err, p["precision"])
                self.rel_err = (t_now, rel)
                if done:
                    self.precision_reached = True
                    events.append(Event("precision", t_now, (
                        f"<I_D> = {i_d:.4g} +- {i_d_err:.2g} (relative {rel:.3g} <= "
                        f"precision={p['precision']:g}): done") if why == "precision" else (
                        f"<I_D> = {i_d:.4g} +- {i_d_err:.2g}: relative honest error {rel:.3g}, "
                        f"the block part below half the error floor (lib.physics.errors), averaging "
                        f"longer cannot reach precision={p['precision']:g}: done")))
        if len(t) and not self.overlap_warned and self.averaging(t_now):
            # the paper's rigid limit bounds the typical deformation; the largest overlap (a
            # collision in a fast flow) is ~30 times the mean and is recorded, not judged
            ov = ts["mean_overlap"][t >= self.t_avg_from(t_now) - _EPS]
            if len(ov) and ov.mean() > p["overlapWarn"]:
                self.overlap_warned = True
                events.append(Event("overlap", t_now, (
                    f"WARNING: mean overlap {ov.mean():.3g} d_s > overlapWarn="
                    f"{p['overlapWarn']:g} while averaging: outside the paper's rigid limit "
                    f"(raise kn)")))
        return events

    def expected_end(self, t_now):
        """The end (t0) the precision rule leads to at ``t_now`` (:func:`projected_end`, at
        most tEnd), or None when the run ends at tEnd anyway (detectSteady=0) or it cannot be
        estimated yet (no precision test since the steady state was found)."""
        p = self.p
        if not p["detectSteady"] or self.t_steady is None or self.rel_err is None:
            return None
        t_at, rel = self.rel_err
        return projected_end(self.t_steady, t_at, rel, p["precision"],
                             self.t_steady + p["tAvg"], p["tEnd"])

    # --- at the end
    def verdict(self, ts, t_now):
        """(steady, vx_drift) of the finished record: 'steady' | 'not steady' | 'stopped' |
        'unknown', and the relative change of mean v_x between the window's halves."""
        p = self.p
        t, vx = np.asarray(ts["t"], float), np.asarray(ts["vx_mean"], float)
        t_from = self.t_avg_from(t_now)
        steady, drift = steady_state.steadiness(t, vx, t_from, p["nBlocks"])
        if p["detectSteady"]:           # the detector's verdict replaces the halves comparison
            steady = "steady" if self.t_steady is not None else "not steady"
        in_avg = t >= t_from - _EPS
        if steady == "steady" and in_avg.any() and steady_state.is_stopped(vx[in_avg]):
            steady = "stopped"          # stationary, but a static pile, not a flow
        return steady, drift

    def rigid_limit(self) -> str:
        """The result's ``rigid_limit`` attribute."""
        if not self.overlap_warned:
            return "ok"
        return f"exceeded: mean overlap > overlapWarn={self.p['overlapWarn']:g} while averaging"
