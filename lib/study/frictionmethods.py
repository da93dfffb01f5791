"""Three ways to measure a friction law mu* = phi + b I_D (paper, eq. 7), and which result
belongs to which.

All three start from a committed steady flow of the mixture at the campaign's slope
``THETA0`` (lib.physics.params; its final configuration, ``init=``/``source=``) and span the
same slopes up to ``THETA_TOP``, or, for a mixture that does not flow steadily there, up to the
highest slope where it does (:func:`law_slopes`):

- ``a`` the paper's slow upward ramp (``RATE_SLOW`` deg/t0): one point per 20 t0 window;
  quasi-steady only if the layer relaxes faster than the slope changes;
- ``b`` an up-and-down pair at ``RATE_FAST``: the up leg from the THETA0 state lags behind the
  slope, the down leg from the steady THETA_TOP state of method ``c`` leads it; fitted
  together, the lag cancels to first order;
- ``c`` steady runs at ``SLOPES`` from the THETA0 state (the detector waits for the relaxation
  to the new slope, then averages to its precision), plus the THETA0 run itself; a run still
  flowing but not steady by its cap is continued once over a longer span (:func:`continuation`).

A law that misses ``TARGET`` can be brought to it, on purpose (``campaigns/friction
--to-targets``): first by a point under its start slope (:func:`below`: the lever arm on
phi), then, if it still misses, by averaging its points longer: a point's flow is continued
at its slope from its final state, averaged whole (:func:`extension`), each point for its own
length, the cheapest that brings the fit's predicted errors to TARGET, errors falling as
1/sqrt(averaging time) (:func:`extension_spans`: the ends of the I_D range for b, the point
nearest I_D = 0 for phi, a point in the middle little or nothing); the extension is a point
of its own, independent of the one it continues.

Pure functions: :func:`law_slopes`, :func:`plan`, :func:`below` and :func:`extensions` list the jobs (what
``campaigns/friction`` runs), :func:`method_of` sorts a result into its method (lib.study.laws fits each method's
points), :func:`marginal_cost` and :func:`choose` pick the campaign's method.
Units: slopes deg, rates deg/t0.
"""
from __future__ import annotations

import dataclasses
import math
import os

import numpy as np

from lib.physics import lawfit, params
from lib.study import cost

__all__ = ["THETA_TOP", "SLOPES", "RATE_SLOW", "RATE_FAST", "STEADY_STOP",
           "CONTINUE_SPAN", "BELOW", "EXTEND_STEP", "EXTEND_SUFFIX", "TO_TARGETS", "CAMPAIGN", "TARGET", "STEADY",
           "UNSTEADY", "LOST", "METHODS", "Job", "law_slopes", "continuation", "law_run", "below",
           "plan", "plan_folder",
           "target_factor", "averaged", "uniform_spans", "extension_spans", "extension",
           "extension_costs", "extensions", "is_start_slope", "ramp_name",
           "method_of", "marginal_cost", "meets", "choose"]

THETA_TOP = 21.0            #: deg, the top of the measured range (I_D from ~0.04 to ~0.15)
SLOPES = (19.0, 21.0)       #: deg, method c's steady runs besides THETA0
RATE_SLOW = params.RAMP_RATE  #: deg/t0, method a: the study's ramp (4000 t0 over 4 deg)
RATE_FAST = 0.005           #: deg/t0, method b (800 t0 per leg)
#: method c's stop: 3 % on <I_D> or 1500 t0 (from a steady neighbour the relaxation takes
#: ~150 t0; mixtures with few large grains do not reach 2 % in 3000 t0: docs/study.md)
STEADY_STOP = {"precision": 0.03, "tEnd": 1500.0}
#: a method-c run still flowing but not steady by its cap is continued once with this many
#: times its detection window (lib.physics.params steadyWindow): Sr 1/4 mixtures oscillate with a
#: period of ~1000 t0, which the default 3 x 200 t0 span sees as a trend (docs/study.md,
#: "unsteady"); the continuation averages at least one span (tAvg = 3 windows)
CONTINUE_SPAN = 2.0
#: deg, how far under its start slope a law short of TARGET gets a point first (:func:`below`)
BELOW = 1.0
#: t0, the step an extension's length is rounded up to (:func:`extension`)
EXTEND_STEP = 50.0
#: the ending of an extension's name (its ``description``): '<point>-extended'
EXTEND_SUFFIX = "-extended"
#: the cost kind of the runs ``--to-targets`` adds, the run below a law's start and the
#: extensions (lib.study.laws.points, :func:`marginal_cost`): the law's work,
#: below its start slope or at it too, not the profile run's
TO_TARGETS = "to targets"

#: the method the campaign measures every mixture's law with (campaigns/reproduce): the
#: cheapest that met the targets on the comparison's scenes, docs/study.md "friction-law methods"
CAMPAIGN = "c"
#: how a finished method-c run ended (lib.study.results.outcome, :func:`plan`): a steady flow, still
#: flowing but not steady by its cap, or no point (failed, stopped; also the cost kind of
#: the runs that gave no point, unsteady ones included: :func:`marginal_cost`)
STEADY, UNSTEADY, LOST = "steady", "unsteady", "lost"
#: one-standard-error targets of a mixture's law (what the study's claims need to tell mixtures apart)
TARGET = {"phi_err": 0.005, "b_err": 0.08}

#: what each method is; "top": THETA_TOP, or the highest slope where the mixture flows steadily
METHODS = {"a": f"slow ramp {params.THETA0:g} deg -> top at {RATE_SLOW:g} deg/t0",
           "b": f"up-down ramp pair {params.THETA0:g} deg <-> top at {RATE_FAST:g} deg/t0",
           "c": f"steady runs at {params.THETA0:g} deg and {', '.join(f'{s:g}' for s in SLOPES)} deg up to "
                f"the top (3 % or 1500 t0)"}


@dataclasses.dataclass(frozen=True)
class Job:
    """One job of a method: a chute run (``kind`` 'run', ``params`` for chute.py without
    ``out``) or a ramp (``kind`` 'ramp', ``params`` for ramp.py: source, rate, thetaEnd).
    ``out`` is the result's file name inside the results folder (ramps: ``ramps/NAME``);
    ``needs`` the file names (in the folder) that must be complete before it starts."""

    method: str
    kind: str
    params: dict
    out: str
    needs: tuple = ()


def is_start_slope(theta):
    """True for a slope a mixture's profile run and friction law start from: THETA0, or, for a
    mixture that stops there, a higher slope below SLOPES where it flows (deg)."""
    return params.THETA0 - 1e-6 <= float(theta) < min(SLOPES) - 1e-6


def ramp_name(source, rate, theta_end):
    """File name of a ramp result from ``source`` (a result file name): the one rule, shared
    with campaigns/ramps."""
    stem = os.path.basename(source)[:-3]
    return f"{stem}-ramp{rate:+g}-to{theta_end:g}.h5"


def law_slopes(start, lost=lambda theta: False):
    """(method c's slopes above ``start``, the ramps' top slope or None) of one mixture (deg).

    ``lost(theta) -> bool``: whether the mixture's method-c runs from its ``start`` state at
    slope ``theta`` have ended without a steady uniform flow (a kept failed, stopped, or
    unsteady result, the last only once continued: :func:`plan`). The law spans the slopes
    where the mixture flows steadily: SLOPES, up to the highest one it is steady at (the top,
    where the ramps go and b's down leg starts). Where a slope of SLOPES is lost, the midpoint
    between ``start`` and the highest steady slope (min(SLOPES) if none is) is added, so that
    the law keeps two slopes besides its start (Dr 8 Sr 3/4: 21 deg unsteady, 18 deg
    added). Unsteady slopes stay in the list: their kept results are the measurement.
    """
    steady = [s for s in SLOPES if not lost(s)]
    slopes = list(SLOPES)
    if len(steady) < len(SLOPES):
        fill = 0.5 * (start + max(steady, default=min(SLOPES)))
        slopes.append(fill)
        if not lost(fill):
            steady.append(fill)
    top = max(steady, default=None)
    return sorted(slopes, reverse=True), top


def continuation(run, folder, run_name):
    """The job that continues the method-c chute job ``run`` (a :class:`Job` whose result, in
    the results folder ``folder`` as the jobs name it, ended flowing but not steady) at its
    slope from its final state, detecting over CONTINUE_SPAN times its window and averaging
    at least one detection span (3 windows), to 3 % or the least cap that allows (lib.physics.params:
    tEnd >= 3 steadyWindow + tAvg). Named after the run with '-continued'; its role
    (lib.physics.params.ROLES) 'law-continued', or 'continued' for a profile run's."""
    window = CONTINUE_SPAN * float(run.params.get("steadyWindow",
                                                  params.defaults()["steadyWindow"]))
    # role (lib.study.catalogue): more of a profile run is the mixture's row, more of a law
    # or below run a point of its law
    role = "continued" if run.params.get("role") in ("profile", "continued") else "law-continued"
    p = dict(run.params, init=os.path.join(folder, run.out), steadyWindow=window,
             tAvg=3 * window, tEnd=6 * window, description=run.out[:-3] + "-continued",
             role=role)
    return Job(run.method, "run", p, run_name(p), (run.out,))


def law_run(source, source_params, theta, run_name, stop=None):
    """Method c's steady run at ``theta`` (deg) from the start result ``source`` (its
    parameters ``source_params``: the grain-defining ones are repeated), to STEADY_STOP, or to
    the chute parameters ``stop`` that replace it (a scene of a few grains whose law runs last
    seconds, for tests of the machinery; not physics); its role (lib.physics.params.ROLES)
    'law', or 'below' under the start slope (:func:`below`)."""
    grains = {k: source_params[k] for k in params.GRAIN_DEFINING if k in source_params}
    theta = float(theta)
    role = "below" if theta < float(source_params["theta"]) - 1e-6 else "law"
    p = dict(grains, theta=theta, init=source, role=role,
             **(STEADY_STOP if stop is None else stop))
    return Job("c", "run", p, run_name(p), (os.path.basename(source),))


def below(source, source_params, run_name, steps=1, stop=None):
    """The first step of a law short of TARGET (``campaigns/friction --to-targets``): a
    :func:`law_run` ``steps`` times BELOW degrees under its start slope, from its start state
    (lib.study.laws.target_plan goes one step lower each time a law is still short
    once all it planned has run), nearer the law's intercept phi at
    I_D = 0. With the law's points at 17-21 deg (I_D from 0.04 to 0.23), phi is extrapolated
    over most of that span; one point at 16 deg (I_D 0.02-0.06, where the mixture still
    flows) was projected to divide the phi and b errors of every short law by 1.5 to 4, at
    the cost of one law run where extensions of every point at one length would have cost 1 to
    10 runs' worth (:func:`extensions` now gives each point its own, less). Measured
    on the committed laws: it brought six of the eight short laws in (Dr 2 Sr 3/4 at 17 deg, Dr 8
    Sr 1/2 and 1/4, Dr 2, 4 and 6 Sr 1/4); Dr 6 Sr 1/2 and Dr 8 Sr 3/4 gave noisier points
    than projected (slow, fluctuating flows near their stop) and went on to extensions. Where the mixture stops
    there, the run is lost and the extensions follow."""
    if not (isinstance(steps, int) and steps >= 1):
        raise ValueError(f"below: steps must be a whole number >= 1, got {steps!r}")
    return law_run(source, source_params, float(source_params["theta"]) - steps * BELOW,
                   run_name, stop)


def plan(source, source_params, run_name, methods="abc", outcome=lambda name: None, stop=None):
    """The jobs of ``methods`` for the mixture whose steady THETA0 result is ``source`` (or,
    for a mixture that stops at THETA0, its steady result at the lowest slope where it flows,
    below SLOPES: the ramps then start there).

    ``source`` is the result's path as the jobs will name it (``init=``/``source=``, relative
    to the repository); ``source_params`` its parameters (the grain-defining ones are what a
    run from it must repeat: Dr, Sr, H, L, poly, seed); ``run_name(params) -> file name`` the
    campaign's naming rule (lib.campaigns.batch.result_name: a ``description`` names the result);
    ``outcome(file name)`` how that method-c result ended (lib.study.results.outcome: None not yet,
    'steady', 'unsteady', 'lost'); ``stop`` the law runs' settings (:func:`law_run`). A run that ended unsteady is followed by its
    :func:`continuation`, which gives the slope's point; a slope whose run is lost, or whose
    continuation is not steady either, narrows the range (:func:`law_slopes`). Every method
    runs method c's slopes: the ramps go to the highest steady one and need its run (b's down
    leg starts from it, and the ramps are judged against the steady runs). Jobs come in
    priority order: method c, the top slope first, then b, a.
    """
    unknown = set(methods) - set(METHODS)
    if unknown:
        raise ValueError(f"methods={methods!r}: unknown {sorted(unknown)}; known {sorted(METHODS)}")
    start = float(source_params["theta"])
    if not is_start_slope(start):
        raise ValueError(f"source {source} is at theta={start:g} deg: the methods start at "
                         f"{params.THETA0:g} deg, or at the lowest slope below {min(SLOPES):g} where the "
                         f"mixture flows")
    src_name = os.path.basename(source)
    folder = os.path.dirname(source)

    slope = {}                      # theta -> (its jobs, whether it gave no point)

    def of_slope(theta):
        """(the jobs of one slope: its run, then the continuation of a run that ended
        unsteady; True if the slope is lost: its run is, or its continuation ended unsteady
        too), each outcome read once."""
        if theta not in slope:
            jobs = [law_run(source, source_params, theta, run_name, stop)]
            ended = outcome(jobs[0].out)
            if ended == UNSTEADY:
                jobs.append(continuation(jobs[0], folder, run_name))
                ended = outcome(jobs[1].out)
            slope[theta] = (jobs, ended == LOST or (len(jobs) > 1 and ended == UNSTEADY))
        return slope[theta]

    slopes, top = law_slopes(start, lambda theta: of_slope(theta)[1])
    jobs = [j for theta in slopes for j in of_slope(theta)[0]]
    if top is None or not set(methods) & {"a", "b"}:
        return jobs
    top_run = of_slope(top)[0][-1].out
    top_path = os.path.join(folder, top_run)
    if "b" in methods:
        jobs.append(Job("b", "ramp", dict(source=source, rate=RATE_FAST, thetaEnd=top),
                        "ramps/" + ramp_name(source, RATE_FAST, top), (src_name, top_run)))
        jobs.append(Job("b", "ramp", dict(source=top_path, rate=-RATE_FAST, thetaEnd=start),
                        "ramps/" + ramp_name(top_run, -RATE_FAST, start), (top_run,)))
    if "a" in methods:
        jobs.append(Job("a", "ramp", dict(source=source, rate=RATE_SLOW, thetaEnd=top),
                        "ramps/" + ramp_name(source, RATE_SLOW, top), (src_name, top_run)))
    return jobs


def target_factor(phi_err, b_err):
    """Factor on a law's averaging time that brings its errors to TARGET, errors falling as
    1/sqrt(averaging time) (independent blocks, lib.physics.stats): the larger of (err / target)^2,
    at least 1 (1: the law meets TARGET)."""
    return max(1.0, (phi_err / TARGET["phi_err"]) ** 2, (b_err / TARGET["b_err"]) ** 2)


def averaged(attrs):
    """t0 a steady chute result (root attributes ``attrs``) averaged: t_reached - t_avg_from."""
    return float(attrs["t_reached"]) - float(attrs["t_avg_from"])


def uniform_spans(t_avg, factor):
    """The extension lengths (t0) of the uniform rule, for comparison (campaigns/friction
    planned with it before :func:`extension_spans`): every point averaged ``factor`` times as
    long in all (:func:`target_factor`) and never less than it again (``t_avg``: (n,) the
    points' averaging times, t0), rounded up to EXTEND_STEP; zeros for factor <= 1."""
    t_avg = np.asarray(t_avg, float)
    if factor <= 1.0:
        return np.zeros_like(t_avg)
    return EXTEND_STEP * np.ceil(np.maximum(1.0, factor - 1.0) * t_avg / EXTEND_STEP - 1e-9)


def carried(values, errs):
    """(n,) ``values`` rounded to the precision their standard errors ``errs`` give them: two
    significant figures of the error (an error itself to two). The extension design picks which
    points to extend, a choice that flips between near-equal options: decided on the digits a
    measurement carries, it does not flip between a run and its resumed twin, whose last
    digits differ (the collider rebuilds its bounds after a checkpoint)."""
    values, errs = np.asarray(values, float), np.asarray(errs, float)
    out = values.copy()
    for k, e in enumerate(errs):
        if np.isfinite(e) and e > 0:
            out[k] = round(float(values[k]), 1 - int(math.floor(math.log10(e))))
    return out


def extension_spans(measured, t_avg, cost_per_t0):
    """The extension length (t0, 0: no job) of each point of one law that brings its fit to
    TARGET at the least cost (lib.physics.lawfit.extension_design): ``measured`` (I_D,
    I_D_err, mu*, mu*_err), four (n,) arrays of the points as the law's fit takes them
    (lib.study.laws), ``t_avg`` (n,) their averaging times (t0), ``cost_per_t0`` (n,) what one
    t0 of each extension costs (core-s; :func:`extension_costs`). An extension is never
    shorter than its point (nor than EXTEND_STEP), a whole number of EXTEND_STEP: a second
    window at least as long resolves the correlation time the point's did (lib.physics.stats:
    tau resolved to a sixth of the window), so its errors fall as sqrt(t_avg / span) from the
    point's, and it spans the slow swings a short one would sample a phase of (Dr 8 Sr 1/4 at
    17 deg: v_x fell 6 % over the first 200 t0). Zeros for a law that meets TARGET."""
    i_d, i_err, mu, mu_err = (carried(v, e) for v, e in
                              zip(measured, (measured[1], measured[1], measured[3], measured[3])))
    t_avg = np.asarray(t_avg, float)
    return lawfit.extension_design(i_d, i_err, mu, mu_err, t_avg, cost_per_t0,
                                   TARGET["phi_err"], TARGET["b_err"],
                                   shortest=np.maximum(t_avg, EXTEND_STEP), step=EXTEND_STEP)


def extension(path, attrs, run_name, span):
    """The job that averages the steady chute result at ``path`` (root attributes ``attrs``:
    its slope, grains, ``t_avg_from`` and ``t_reached`` in t0) ``span`` t0 more (> 0, rounded
    up to EXTEND_STEP): continued at its slope from its final state, averaged whole
    (detectSteady=0, tAvg = tEnd: it starts in the steady state the result ended in). Named
    after the result with '-extended', whatever its length (the plan recognises a committed
    one by that name); ``path`` as the job will name it (relative to the repository)."""
    if not (span > 0.0 and averaged(attrs) > 0.0):
        raise ValueError(f"extension of {os.path.basename(path)}: needs a span > 0 t0 and an "
                         f"averaging time > 0 t0, got span={span!r}, {averaged(attrs):g} t0 "
                         f"averaged")
    span = EXTEND_STEP * math.ceil(float(span) / EXTEND_STEP - 1e-9)
    p = {k: attrs[k].item() if hasattr(attrs[k], "item") else attrs[k]   # numpy: Python
         for k in params.GRAIN_DEFINING if k in attrs}                   # numbers, for rows
    p.update(theta=float(attrs["theta"]), init=path, detectSteady=0, tAvg=span, tEnd=span,
             description=os.path.basename(path)[:-3] + EXTEND_SUFFIX, role="extension")
    return Job("c", "run", p, run_name(p), (os.path.basename(path),))


def extension_costs(points, run_name):
    """(n,) core-seconds one t0 of each point's extension costs at the unloaded rate
    (lib.study.cost.job_cost of its job): ``points`` [(path, attrs)] of steady chute results."""
    return np.array([cost.job_cost(params.defaults(dict(
        extension(path, attrs, run_name, EXTEND_STEP).params, tEnd=1.0)))[2]
        for path, attrs in points])


def extensions(points, measured, run_name, stop=None, extended=()):
    """The extensions (:func:`extension`) that bring one law to TARGET, each point's length its
    own (:func:`extension_spans`: the cheapest design, which leaves points that barely
    constrain the short parameter without a job). ``points`` are the law's steady chute
    results [(path, attrs)] other than extensions (role 'extension', lib.study.catalogue), in
    the order of ``measured`` (their (I_D, I_D_err, mu*, mu*_err), as the law's fit takes
    them); ``extended`` the file names of those already extended: the design is made on all
    of ``points`` (so it does not move as the extensions come in) and these get no job again.
    [] for a law that meets TARGET. ``stop``: the law runs' settings that replace STEADY_STOP
    (:func:`law_run`, scenes for tests whose points are far from the targets): an extension
    is then averaged over at most its ``tEnd``."""
    if not points:
        return []
    spans = extension_spans(measured, [averaged(a) for _, a in points],
                            extension_costs(points, run_name))
    jobs = [extension(path, attrs, run_name, span)
            for (path, attrs), span in zip(points, spans)
            if span > 0 and os.path.basename(path) not in extended]
    if stop is not None and "tEnd" in stop:
        jobs = [dataclasses.replace(j, params=dict(j.params, tEnd=min(j.params["tEnd"], stop["tEnd"]),
                                                   tAvg=min(j.params["tAvg"], stop["tEnd"])))
                for j in jobs]
    return jobs


def plan_folder(sources, directory, methods, run_name, outcome, stop=None):
    """Every job of ``methods`` for ``sources`` [(path, attributes)] of the results folder
    ``directory``, as their finished method-c runs there ended (:func:`plan`;
    ``outcome(path)``, lib.study.results.outcome): campaigns/friction re-plans with it after every
    job, campaigns/estimate counts what is left with it."""
    jobs = []
    for src, attrs in sources:
        jobs += plan(src, attrs, run_name, methods,
                     outcome=lambda name: outcome(os.path.join(directory, name)), stop=stop)
    return jobs


def method_of(kind, attrs):
    """The method a result belongs to: 'a' or 'b' for a ramp at RATE_SLOW or RATE_FAST (either
    direction), None for a ramp at another rate; 'c' for a chute run (its slope is where it
    was run: the campaign's runs are at THETA0 and SLOPES).

    ``kind`` is 'run' or 'ramp' (lib.study.results.kind_of); ``attrs`` the result's root attributes
    (a ramp's own parameters are its ``ramp_<name>`` attributes).
    """
    if kind != "ramp":
        return "c"
    rate = abs(float(attrs["ramp_rate"]))
    for method, r in (("a", RATE_SLOW), ("b", RATE_FAST)):
        if math.isclose(rate, r, rel_tol=1e-6):
            return method
    return None


def marginal_cost(method, spent):
    """(wall, work) in core-seconds that a method adds to a mixture's profile run.

    ``spent`` is {kind: [(slope or ramp start in deg, wall time in s, work in s), ...]} of the
    mixture's results (lib.study.laws.points' ``costs``; work: particle-steps at
    the unloaded rate, independent of the machine's load; kind LOST: the chute runs that gave
    no point, failed or unsteady). Method c: its runs other than those at the mixture's lowest
    slope (its profile run and replicas, which every method starts from), the lost ones
    included (Dr 8 Sr 3/4's failed 21 deg run is what found its range), and the runs that
    bring it to TARGET (kind TO_TARGETS: :func:`below`, :func:`extensions`, at or under the
    start slope too); a and b: their ramps,
    b also its down leg's start, the steady run at the mixture's top slope (the highest steady
    one; shared with c when both are measured).
    """
    steady = spent.get("c", [])
    start = min((e[0] for e in steady), default=params.THETA0)
    if method == "c":
        mine = [e for e in steady + list(spent.get(LOST, [])) if e[0] > start + 1e-6]
        mine += list(spent.get(TO_TARGETS, []))
    else:
        mine = list(spent.get(method, []))
        if method == "b":
            top = max((e[0] for e in steady), default=THETA_TOP)
            mine += [e for e in steady if math.isclose(e[0], top, abs_tol=1e-6)]
    return (float(sum(e[1] for e in mine)), float(sum(e[2] for e in mine)))


def meets(row):
    """True if a method's law on one mixture meets TARGET (a ramp method only if its windows
    are quasi-steady: z_steady <= 2 against the steady runs; method c is that reference)."""
    return (row["phi_err"] <= TARGET["phi_err"] and row["b_err"] <= TARGET["b_err"]
            and (row["method"] == "c" or row["z_steady"] <= 2))


def choose(rows):
    """(method, reason): the cheapest method that meets TARGET (:func:`meets`) on every
    mixture where all three were measured and at least one of them meets it, or (None,
    reason). A mixture on which no method meets the targets at the measured cost (Dr 8 Sr 3/4
    over its 17-19 deg range) cannot tell the methods apart: the reason names it, and its law
    needs longer runs whichever method measures it.

    ``rows``: [{key, method, phi_err, b_err, cost, z_steady}]: cost its marginal work in
    core-seconds (marginal_cost's second value), z_steady the largest |z| of its windows
    against the steady runs of the mixture at their slopes (analysis/ramp_vs_steady.py).
    """
    by_key = {}
    for r in rows:
        by_key.setdefault(r["key"], {})[r["method"]] = r
    full = {k: m for k, m in by_key.items() if set(m) >= set(METHODS)}
    if not full:
        return None, "no mixture has all three methods measured"
    beyond = sorted(k for k, m in full.items() if not any(meets(r) for r in m.values()))
    judged = {k: m for k, m in full.items() if k not in beyond}
    note = ""
    if beyond:
        names = ", ".join(params.mixture_name(*k) for k in beyond)
        note = f"; no method reaches the targets on {names} at the measured cost"
    if not judged:
        return None, (f"no method meets phi +- {TARGET['phi_err']:g}, b +- {TARGET['b_err']:g} "
                      f"(a ramp also quasi-steady) on any of {len(full)} mixture(s){note}")
    ok = [m for m in METHODS if all(meets(mm[m]) for mm in judged.values())]
    total = {m: sum(mm[m]["cost"] for mm in judged.values()) for m in METHODS}
    if not ok:
        return None, (f"no method meets phi +- {TARGET['phi_err']:g}, b +- {TARGET['b_err']:g} "
                      f"(a ramp also quasi-steady) on all of {len(judged)} mixture(s){note}")
    best = min(ok, key=lambda m: total[m])
    return best, (f"cheapest of the methods within phi +- {TARGET['phi_err']:g} and "
                  f"b +- {TARGET['b_err']:g}, ramps quasi-steady against the steady runs, on "
                  f"{len(judged)} mixture(s): {', '.join(sorted(ok))}{note}")
