"""Where a layer stops: the slope theta_stop(H) under which a steady flow of height H comes to
rest, measured by a staircase down from it (the stopping height H_stop(theta) of Pouliquen,
Phys. Fluids 11, 542 (1999), read the other way: the layer of height H stops on slopes under
theta_stop(H) as the layers thinner than H_stop(theta) stop at theta).

Why it matters for the law: a law that is local, mu* = phi + b I_D (paper, eq. 7), lets a layer
of any height flow steadily wherever tan(theta) > phi, with I ~ (tan theta - phi)/b (the paper's
text under its eq. 2); it has no stopping height. A layer that stops at tan(theta) > phi, and
more so the thinner it is, is a finite-size effect the local law does not hold.

The staircase: from a committed steady flow at theta_0 (its final state, ``init=``), a run at
theta_0 - STEP with STEP_RUN's settings; if it still flows (steady, or flowing at its cap), the
next step starts from its final state, one STEP lower, down to FLOOR; the first step whose layer
stops (mean v_x under lib.physics.steady.STOPPED_VX over one detection window) ends the chain.
The stop is then bracketed: stops at theta, flows at theta + STEP from the flow just above.
A flow still slowing at its cap is "flowing" for this run's length only: a layer near its stop
can come to rest later (the metastable flows of thin layers), so a bracket is what was seen in
that time, and the table says which flows were steady.

Pure functions of the results' root attributes and of the catalogue: :func:`step_job` and
:func:`plan` list what campaigns/stopping runs, :func:`verdict` reads one step's end,
:func:`brackets` the stopping slopes of every (mixture, H, L) from all results.
Units: slopes deg, times t0.
"""
from __future__ import annotations

import dataclasses
import math
import os

from lib.physics import params
from lib.study import frictionmethods, results

__all__ = ["STEP", "FLOOR", "STEP_RUN", "METHOD", "ROLE", "STOPPED", "STEADY", "SLOWING", "LOST",
           "step_name", "step_job", "verdict", "plan", "Bracket", "brackets"]

STEP = 1.0          #: deg, the staircase's step (the slopes of the study's law runs are 1-2 deg apart)
#: deg, the lowest step: the paper's smallest slope (12 deg, its section on the set-up)
FLOOR = 12.0
#: the chute settings of one step. A 50 t0 window: the stop test waits one window of rest,
#: and a steady flow is called so after 3 windows (150 t0) without trend; its averages
#: are not a law point (10 % on <I_D>), only the proof that it flows. 300 t0 caps a flow
#: that neither stops nor settles: twice the ~150 t0 a layer of H = 30 takes to relax to a new
#: slope (lib.physics.params, RAMP_RATE's note).
STEP_RUN = {"detectSteady": 1, "steadyWindow": 50.0, "tAvg": 50.0, "precision": 0.1,
            "tEnd": 300.0}
METHOD = "stop"     #: the method name of the jobs (lib.study.frictionmethods.Job.method)
ROLE = "stopping"   #: their role (lib.physics.params.ROLES)

#: how a step ended (:func:`verdict`)
STOPPED, STEADY, SLOWING, LOST = "stopped", "steady", "flowing, not steady", "lost"


def _stem(path):
    name = os.path.basename(path)
    return name[:-3] if name.endswith(".h5") else name


def step_name(origin, theta):
    """The result name (without .h5) of the step at ``theta`` (deg) of the staircase that
    began at the result ``origin``: the origin's name and the slope, never nested, so a
    chain of any length keeps short names."""
    return f"{_stem(origin)}-down{float(theta):g}"


def step_job(start, start_attrs, origin):
    """The step one STEP under the slope of ``start`` (the path of the flow it starts from,
    its root attributes ``start_attrs``), in the staircase that began at the result
    ``origin``: a lib.study.frictionmethods.Job whose ``needs`` is ``start`` when it is a step
    of the same staircase (a result of the folder), else nothing (a committed flow)."""
    theta = float(start_attrs["theta"]) - STEP
    grains = {k: start_attrs[k] for k in params.GRAIN_DEFINING if k in start_attrs}
    name = step_name(origin, theta)
    p = dict(grains, theta=theta, init=start, role=ROLE, description=name, **STEP_RUN)
    needs = (os.path.basename(start),) if _stem(start) != _stem(origin) else ()
    return frictionmethods.Job(METHOD, "run", p, name + ".h5", needs)


def verdict(attrs):
    """How a step ended from its root attributes: STOPPED, STEADY (a steady flow), SLOWING
    (complete and flowing at its cap without a steady state) or LOST (failed, or not
    finished); None while it has not run."""
    status = attrs.get("status")
    if status is None:
        return None
    if status != "complete":
        return LOST
    return {"stopped": STOPPED, "steady": STEADY}.get(attrs.get("steady"), SLOWING)


def plan(origin, origin_attrs, directory, read=results.state):
    """Every step of the staircase down from the steady flow ``origin`` (a path; its root
    attributes ``origin_attrs``) whose results are in ``directory``, then the next one to
    run: [Job], each after the one before. The chain ends after a step that stopped or was
    lost, or at FLOOR. ``read(path)`` -> (kind, status, attrs) of a result (None status: not
    there), lib.study.results.state."""
    if float(origin_attrs["theta"]) - STEP < FLOOR - 1e-6:
        return []
    jobs, start, attrs = [], origin, origin_attrs
    while True:
        job = step_job(start, attrs, origin)
        jobs.append(job)
        path = os.path.join(directory, job.out)
        _, status, got = read(path)
        end = verdict(dict(got or {}, status=status) if status else {})
        if end in (None, STOPPED, LOST) or job.params["theta"] - STEP < FLOOR - 1e-6:
            return jobs
        start, attrs = path, got


@dataclasses.dataclass(frozen=True)
class Bracket:
    """The stopping slope of one layer: mixture key (Dr, Sr), H and L (d_s); ``flows`` the
    lowest slope (deg) with a steady flow and ``steady_name`` that result; ``stops`` the
    highest slope under it at which a run started from a flow came to rest and ``stop_name``
    that result (NaN and '' if none did); ``slowing``, slopes between them where a run still
    flowed at its cap without a steady state; ``stopped_higher``, slopes at or above
    ``flows`` where a run from another start stopped (a larger step down, say)."""

    key: tuple
    H: float
    L: float
    flows: float
    steady_name: str
    stops: float
    stop_name: str
    slowing: tuple = ()
    stopped_higher: tuple = ()

    @property
    def theta_stop(self):
        """(low, high) deg: theta_stop lies in [stops, flows); (NaN, flows) without a stop."""
        return self.stops, self.flows

    @property
    def consistent(self):
        """False when a run stopped at or above a slope where the layer flowed steadily (two
        starts of one layer that disagree: a metastable flow, or a stop after a larger step)."""
        return not self.stopped_higher


def brackets(entries):
    """[Bracket] per (mixture, H, L) of catalogue entries (lib.study.catalogue.Entry, chute
    runs of any folder), sorted by mixture, H, L. A steady flow of any role sets ``flows``;
    only a run started from a flowing state (``init=``: a staircase step, a friction law's
    run below) that stopped sets ``stops`` (a deposit that does not start to flow is another
    question, that of the slope where a layer starts). Layers with no steady flow are left
    out."""
    groups = {}
    for e in entries:
        if e.kind != "run":
            continue
        groups.setdefault((e.mixture, float(e.H), float(e.L)), []).append(e)
    out = []
    for (key, H, L), es in sorted(groups.items()):
        flowing = [e for e in es if e.steady]
        if not flowing:
            continue
        low = min(flowing, key=lambda e: (e.theta, e.name))
        stopped = [e for e in es if e.attrs.get("init") and e.status == "complete"
                   and e.attrs.get("steady") == "stopped"]
        higher = tuple(sorted({e.theta for e in stopped if e.theta >= low.theta - 1e-6}))
        stopped = [e for e in stopped if e.theta < low.theta - 1e-6]
        high = max(stopped, key=lambda e: (e.theta, e.name)) if stopped else None
        stops = high.theta if high else math.nan
        slowing = tuple(sorted({e.theta for e in es if e.status == "complete"
                                and e.attrs.get("steady") == "not steady"
                                and (math.isnan(stops) or e.theta > stops)
                                and e.theta < low.theta}))
        out.append(Bracket(key, H, L, low.theta, low.name, stops,
                           high.name if high else "", slowing, higher))
    return out

