"""The friction law mu* = phi + b I_D (paper, eq. 7) per mixture and per method, from the
study's catalogue (lib.study.catalogue): each result's points, their fits, and what brings a
law short of its targets there (the plan of ``campaigns/friction --to-targets``).

A point is (key, kind, theta, I_D, I_D_err, mu, mu_err): key the mixture (Dr, Sr)
(lib.physics.params.mixture_key: Sr = 0 is the quasi-monodisperse reference whatever Dr
says), kind the method (lib.study.frictionmethods: 'c' the steady runs, 'a' the slow ramps,
'b' the fast up-down ramp pairs, 'ramp' ramps at any other rate), theta in deg. Every group
with at least three points at two or more slopes is fitted with errors in both I_D and mu*
(lib.physics.lawfit, York's line: no regression dilution by the windows' scatter in I_D).
Pure functions of catalogue entries; analysis/friction_law.py is their command line and
figure.
"""
from __future__ import annotations

import itertools
import os

import numpy as np

from lib.physics import lawfit, params
from lib.study import cost, frictionmethods, results, stopping

__all__ = ["FIELDS", "KINDS", "STEADY", "LOST", "TO_TARGETS", "points", "fittable",
           "fit_arrays", "fit_groups", "target_plan", "extension_designs"]

#: the columns of a fit row (friction_law.csv): kind (the method), Dr, Sr, n, phi, phi_err,
#: b, b_err, cov (of phi and b), chi2, dof
FIELDS = ("kind", "Dr", "Sr", "n", "phi", "phi_err", "b", "b_err", "cov", "chi2", "dof")
#: the groups fitted, in this order: the methods of lib.study.frictionmethods, then other ramps
KINDS = tuple(frictionmethods.METHODS) + ("ramp",)
STEADY = "c"                    #: the kind of a steady run's point
LOST = frictionmethods.LOST     #: the cost kind of a chute run that gave no point
TO_TARGETS = frictionmethods.TO_TARGETS  #: the cost kind of a run below, an extension: points too


def points(entries, costs=None, skipped=None):
    """[(key, kind, theta, I_D, I_D_err, mu, mu_err)] of catalogue entries (chute runs and
    theta ramps, lib.study.catalogue.Entry) in their order: a measured steady run gives one
    point (its flow summary with the honest errors, lib.run.summary.of), a ramp one per window,
    its errors scaled to the windows' scatter about the ramp's trend
    (lib.physics.lawfit.window_errors).

    ``skipped``, a list if given, gets (path, reason) of every entry that gave no point (a run
    that is no measured steady flow, a ramp with too few windows). ``costs``, a dict if given,
    gets {(key, kind): [(theta, wall time in s, work in s), ...]} of the results used, the work
    being the particle-steps it took at the unloaded rate of one core (lib.study.cost
    .work_seconds at lib.study.cost.RATE, ramp_cost): a cost that does not depend on how
    loaded the machine was; chute runs that gave no point (failed, unsteady) under the kind
    LOST: they were paid for all the same; the runs below a law's start and the extensions
    (roles 'below' and 'extension') under TO_TARGETS, the law's work at any slope."""
    from lib.run import summary
    pts = []
    for e in entries:
        key, a = e.mixture, e.attrs
        if e.kind == "ramp":
            attrs, ramp = e.ramp
            kind = frictionmethods.method_of("ramp", attrs) or "ramp"
            # a window's errors understate its scatter: scaled to it (lib.physics.lawfit)
            try:
                errs = {q: lawfit.window_errors(ramp["theta"], ramp[q], ramp[q + "_err"])
                        for q in ("I_D", "mu_star")}
            except ValueError as err:
                if skipped is not None:
                    skipped.append((e.path, str(err)))
                continue
            for k in range(len(ramp["t"])):
                pts.append((key, kind, ramp["theta"][k], ramp["I_D"][k], errs["I_D"][k],
                            ramp["mu_star"][k], errs["mu_star"][k]))
            if costs is not None:
                costs.setdefault((key, kind), []).append(
                    (float(attrs["theta"]), float(attrs.get("wall_time", np.nan)),
                     cost.ramp_cost(params.defaults(attrs), attrs["ramp_rate"],
                                    attrs["ramp_thetaEnd"])))
            continue
        if e.role == stopping.ROLE:     # a short staircase step: proof of a flow, no point
            if skipped is not None:
                skipped.append((e.path, "a step of a stopping staircase"))
            continue
        if e.usable:
            if skipped is not None:
                skipped.append((e.path, e.usable))
        else:
            fs = summary.of(e.run)
            pts.append((key, STEADY, a["theta"], fs["I_D"], fs["I_D_err"],
                        fs["mu_star"], fs["mu_star_err"]))
        if costs is not None and np.isfinite(e.t_reached):
            cost_kind = (LOST if e.usable else TO_TARGETS if e.role in ("extension", "below")
                         else STEADY)
            costs.setdefault((key, cost_kind), []).append(
                (e.theta, float(a.get("wall_time", np.nan)), cost.work_seconds(a, cost.RATE)))
    return pts


def fittable(sel):
    """'' if points ``sel`` can be fitted (>= 3 points at >= 2 distinct slopes), else why not."""
    n_theta = len({round(p[2], 6) for p in sel})
    if len(sel) >= 3 and n_theta >= 2:
        return ""
    return (f"{len(sel)} point{'s' * (len(sel) != 1)} at {n_theta} distinct slope"
            f"{'s' * (n_theta != 1)}, need >= 2 distinct slopes/I and >= 3 points")


def fit_arrays(sel):
    """(I_D, I_D_err, mu*, mu*_err), four (n,) arrays of the points ``sel`` as their fit takes
    them: an I_D error that is not finite counts as 0 (I_D exact), a mu* error that is not
    finite or not positive as the median of the others (0.01 if none is)."""
    x, xe, y, ye = (np.array([p[i] for p in sel], float) for i in (3, 4, 5, 6))
    xe = np.where(np.isfinite(xe), xe, 0.0)
    ye = np.where(np.isfinite(ye) & (ye > 0), ye, np.nanmedian(ye[ye > 0]) if np.any(ye > 0) else 0.01)
    return x, xe, y, ye


def fit_groups(pts):
    """The fit rows ({FIELDS}) of every fittable (mixture, kind) group of ``pts``, mixtures
    sorted, kinds in the order of KINDS."""
    rows = []
    keys = sorted({p[0] for p in pts})
    for key in keys:
        for kind in KINDS:
            sel = [p for p in pts if p[0] == key and p[1] == kind]
            if fittable(sel):
                continue
            x, xe, y, ye = fit_arrays(sel)
            # a ramp's points are successive windows, correlated (in file and time order)
            f = lawfit.fit_friction_law(x, y, ye, xe, serial=kind != STEADY)
            rows.append(dict(kind=kind, Dr=key[0], Sr=key[1], n=f.n, phi=f.phi, phi_err=f.phi_err,
                             b=f.b, b_err=f.b_err, cov=f.cov, chi2=f.chi2, dof=f.dof))
    return rows


def _law_fit(entries, point_of):
    """Method c's fit (a fit_groups row) of catalogue ``entries``, whose points are
    ``point_of[name]``; None if unfittable."""
    rows = [r for r in fit_groups([q for e in entries for q in point_of[e.name]])
            if r["kind"] == STEADY]
    return rows[0] if rows else None


def _law_arrays(entries, point_of):
    """:func:`fit_arrays` of method c's points of catalogue ``entries`` (one per entry, in
    their order), the points ``point_of[name]``."""
    return fit_arrays([q for e in entries for q in point_of[e.name] if q[1] == STEADY])


def target_plan(sources, cat, run_name, stop=None):
    """{mixture key: [lib.study.frictionmethods.Job]}: what brings the method-c law of each source
    to the targets (``campaigns/friction --to-targets``). Nothing for a law that meets them
    with all its points (extensions included: the plan ends as soon as it does); else, in
    rounds k = 1, 2, ..., each waiting for the one before to end: the run k degrees (k
    BELOW) under its start slope from its start state (lib.study.frictionmethods.below), and once
    that has ended, steady or not, the extensions (lib.study.frictionmethods.extensions) of the
    points not extended yet (extensions aside), each for its own length, designed on the fit
    of the points other than extensions (the runs below included; a point the design leaves
    out gets no job), so the plan does not move as they come in.
    The next round only if the law is still short once all that has ended and its run below
    was a steady flow (where it stops, nothing lower does better). No key for a law that
    cannot be fitted.

    ``sources`` are the laws' start results [(path, attrs)] as campaigns/friction takes them;
    ``cat`` the catalogue of their results folder (lib.study.catalogue.read); ``run_name`` the
    campaign's naming rule (lib.campaigns.batch.result_name); ``stop`` the runs' settings below
    the start slope (lib.study.frictionmethods.law_run)."""
    runs = [e for e in cat if e.kind == "run"]
    extended = {e.start for e in runs if e.role == "extension"}   # steady or not: its turn
    by_key = {}
    for e in runs:
        if not e.usable:
            by_key.setdefault(e.mixture, []).append(e)
    plan = {}
    for src, src_attrs in sources:
        key = params.mixture_key(src_attrs["Dr"], src_attrs["Sr"])
        mine = by_key.get(key, [])
        point_of = {e.name: points([e]) for e in mine}
        law = _law_fit(mine, point_of)
        if law is None:
            continue
        plan[key] = []
        if frictionmethods.target_factor(law["phi_err"], law["b_err"]) <= 1.0:
            continue
        # the design is made on the points other than extensions, so that it does not move
        # as they come in; an extension's result marks its point extended, so none of these
        # has run yet: the plan goes a round lower only once this list is empty
        own = [e for e in mine if e.role != "extension"]
        ext = frictionmethods.extensions(
            [(e.path, e.attrs) for e in own], _law_arrays(own, point_of), run_name, stop,
            extended)
        for steps in itertools.count(1):
            low = frictionmethods.below(src, src_attrs, run_name, steps, stop)
            plan[key].append(low)
            ended = results.outcome(os.path.join(os.path.dirname(src), low.out))
            if ended is None:
                break                                 # the extensions wait for it
            if ext or ended != frictionmethods.STEADY:
                plan[key] += ext
                break
    return plan


def extension_designs(cat, run_name):
    """The extension plans of every method-c law of the catalogue ``cat`` that needed or still
    needs extensions, the uniform rule beside the design (what ``campaigns/friction
    --to-targets`` plans, lib.study.frictionmethods.extension_spans): [{key, thetas, t_avg,
    cost, uniform, optimal, committed}] by mixture, each (n,) over the law's points other than
    extensions (the ones both rules are made on; :func:`target_plan`): slopes (deg),
    averaging times (t0), cost of one t0 of each point's extension (core-s at the unloaded
    rate, lib.study.cost.RATE), the extension lengths of the uniform rule
    (lib.study.frictionmethods.uniform_spans at the law's target_factor) and of the design
    (t0, 0: no job), and the committed extension's length (t0, its ``tEnd``; 0 none). A law
    needs extensions when its points other than extensions miss the targets and it has
    extensions committed or a run below its start (the plan extends only once that has
    ended: :func:`target_plan`). ``run_name``: the campaign's naming rule
    (lib.campaigns.batch.result_name)."""
    runs = [e for e in cat if e.kind == "run"]
    committed = {}
    for e in runs:
        if e.role == "extension":
            committed[e.start] = float(e.attrs["tEnd"])
    by_key = {}
    for e in runs:
        by_key.setdefault(e.mixture, []).append(e)
    out = []
    for key in sorted(by_key):
        es = by_key[key]
        own = [e for e in es if not e.usable and e.role != "extension"]
        point_of = {e.name: points([e]) for e in own}
        law = _law_fit(own, point_of)
        if law is None or frictionmethods.target_factor(law["phi_err"], law["b_err"]) <= 1.0:
            continue
        if not any(e.role in ("extension", "below") for e in es):
            continue
        t_avg = np.array([frictionmethods.averaged(e.attrs) for e in own])
        unit = frictionmethods.extension_costs([(e.path, e.attrs) for e in own], run_name)
        out.append(dict(
            key=key, thetas=np.array([e.theta for e in own]), t_avg=t_avg, cost=unit,
            uniform=frictionmethods.uniform_spans(
                t_avg, frictionmethods.target_factor(law["phi_err"], law["b_err"])),
            optimal=frictionmethods.extension_spans(_law_arrays(own, point_of), t_avg, unit),
            committed=np.array([committed.get(os.path.basename(e.path), 0.0) for e in own])))
    return out
