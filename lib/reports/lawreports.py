"""The friction-law tables of docs/study.md as data (lib.reports.datatable): the methods compared
per mixture (their fits, marginal cost, agreement with the slow ramp and with the steady runs,
the campaign's choice, lib.study.frictionmethods.choose) and every mixture's law by the
campaign's method against the targets. analysis/method_tables.py renders them.

Inputs: the law points of lib.study.laws.points (``pts``: (mixture key, method, theta, I_D,
I_D_err, mu*, mu*_err)), their fits (lib.study.laws.fit_groups) and the costs laws.points
counts ({(key, method): [(theta, wall s, work core-s)]}). Eq. (7) of Rognon et al. (2007):
mu* = phi + b I_D; costs in core-seconds (work at the unloaded rate, lib.study.cost.RATE) or
core-minutes where a column says so; z in combined standard errors.
"""
from __future__ import annotations

import math
import os

from lib.campaigns import batch
from lib.physics import params
from lib.study import cost, frictionmethods, laws
from lib.reports.datatable import Column as C, Measured, Table

__all__ = ["method_rows", "to_target", "slopes_of", "methods", "campaign_laws", "targets_left"]


def slopes_of(pts, key, method):
    """The slopes (deg, to 0.1) of the points of mixture ``key`` by ``method``, sorted."""
    return sorted({round(p[2], 1) for p in pts if p[0] == key and p[1] == method})


def method_rows(pts, fits, costs, z_steady=None):
    """[{key, method, fit, cost, wall, z_phi, z_b, z_steady, b_exact}] for every mixture with a
    ramp method fitted: its fits by each method (lib/study/frictionmethods.py), the marginal cost in
    core-seconds (work at the unloaded rate, and wall time), the differences from the slow
    ramp (method a) in combined standard errors, and ``z_steady`` {(key, method): largest |z|
    of a ramp method's windows against the steady runs} (0 for method c, the reference);
    ``b_exact`` the b of the same points fitted with I_D taken as exact. What
    lib.study.frictionmethods.choose takes."""
    z_steady = z_steady or {}
    fit_of = {((r["Dr"], r["Sr"]), r["kind"]): r for r in fits}
    # the same points fitted as if I_D were exact: what regression dilution does to b
    exact = {((r["Dr"], r["Sr"]), r["kind"]): r
             for r in laws.fit_groups([p[:4] + (0.0,) + p[5:] for p in pts])}
    keys = sorted({k for k, m in fit_of if m in ("a", "b")})
    rows = []
    for key in keys:
        spent = {m: v for (k, m), v in costs.items() if k == key}
        ref = fit_of.get((key, "a"))
        for method in frictionmethods.METHODS:
            f = fit_of.get((key, method))
            if f is None:
                continue
            z = {q: ((f[q] - ref[q]) / math.hypot(f[q + "_err"], ref[q + "_err"])
                     if ref is not None and method != "a" else (0.0 if method == "a" else math.nan))
                 for q in ("phi", "b")}
            wall, work = frictionmethods.marginal_cost(method, spent)
            rows.append(dict(key=key, method=method, fit=f, phi_err=f["phi_err"],
                             b_err=f["b_err"], cost=work, wall=wall,
                             z_phi=z["phi"], z_b=z["b"], b_exact=exact[(key, method)]["b"],
                             z_steady=0.0 if method == "c" else z_steady.get((key, method), math.nan),
                             slopes=slopes_of(pts, key, method)))
    return rows


def to_target(row):
    """Factor on a method's work that brings its phi and b errors to the targets
    (lib.study.frictionmethods.target_factor: errors falling as 1/sqrt(averaging time))."""
    return frictionmethods.target_factor(row["phi_err"], row["b_err"])


def _chi2_dof(f):
    return f["chi2"] / f["dof"] if f["dof"] > 0 else math.nan


def methods(pts, fits, costs, z_steady):
    """The friction-law methods compared (:func:`method_rows`), one row per mixture and
    method: points, slopes (deg), work and wall time (core-min), phi and b, chi^2/dof, z of
    phi and b against the slow ramp (method a: 0, the reference), the largest |z| of the
    ramp's windows against the steady runs (method c: 0, the reference), b with I_D taken as
    exact, and the work that would reach the targets (core-min).
    summary: choice and why (lib.study.frictionmethods.choose; choice None: none yet)."""
    rows = method_rows(pts, fits, costs, z_steady)
    best, why = frictionmethods.choose(rows)
    return Table(
        (C("mixture"), C("method"), C("points"), C("slopes"), C("work_min", ".0f"),
         C("wall_min", ".0f"), C("phi"), C("b"), C("chi2_dof", ".2f"), C("z_phi", "+.1f"),
         C("z_b", "+.1f"), C("z_steady", ".1f"), C("b_exact", ".3f"), C("to_targets_min", ".0f")),
        [(params.mixture_name(*r["key"]), r["method"], r["fit"]["n"], tuple(r["slopes"]),
          r["cost"] / 60, r["wall"] / 60, Measured(r["fit"]["phi"], r["fit"]["phi_err"]),
          Measured(r["fit"]["b"], r["fit"]["b_err"]), _chi2_dof(r["fit"]), r["z_phi"], r["z_b"],
          r["z_steady"], r["b_exact"], r["cost"] * to_target(r) / 60) for r in rows],
        dict(choice=best, why=why))


def campaign_laws(pts, fits, costs, left=None):
    """Every mixture's law by the campaign's method (lib.study.frictionmethods.CAMPAIGN):
    points, slopes (deg), phi, b, chi^2/dof, whether its phi and b errors meet the targets
    (lib.study.frictionmethods.TARGET), the work its law runs took
    (lib.study.frictionmethods.marginal_cost, core-min at the unloaded rate) and, for a law
    that misses them, the jobs not run yet that would bring it there and their work
    (core-min, at most): ``left`` {mixture key: [work in core-seconds of each]},
    lib.study.laws.target_plan (none left: all have run; None for a law that meets them).
    summary: missing (laws that miss the targets), todo_jobs, todo_hours (their jobs left)."""
    method, t, left = frictionmethods.CAMPAIGN, frictionmethods.TARGET, left or {}
    rows, missing, todo = [], 0, []
    for f in (r for r in fits if r["kind"] == method):
        key = (f["Dr"], f["Sr"])
        spent = {m: v for (k, m), v in costs.items() if k == key}
        phi_ok, b_ok = f["phi_err"] <= t["phi_err"], f["b_err"] <= t["b_err"]
        jobs = None
        if not (phi_ok and b_ok):
            missing += 1
            jobs = left.get(key, [])
            todo += jobs
        rows.append((params.mixture_name(*key), f["n"], tuple(slopes_of(pts, key, method)),
                     Measured(f["phi"], f["phi_err"]), Measured(f["b"], f["b_err"]), _chi2_dof(f),
                     phi_ok, b_ok, frictionmethods.marginal_cost(method, spent)[1] / 60,
                     None if jobs is None else len(jobs),
                     None if jobs is None else sum(jobs) / 60))
    return Table((C("mixture"), C("points"), C("slopes"), C("phi"), C("b"), C("chi2_dof", ".2f"),
                  C("phi_meets"), C("b_meets"), C("work_min", ".0f"), C("jobs_left"),
                  C("left_min", ".0f")), rows,
                 dict(missing=missing, todo_jobs=len(todo), todo_hours=sum(todo) / 3600))


def targets_left(cat, folder, table):
    """{mixture key: [work in core-seconds, at most, of each job not run yet]} of what brings
    each law of the campaign ``table``'s sources in the results ``folder`` (its catalogue ``cat``,
    lib.study.catalogue) to the targets (lib.study.laws.target_plan; a job has run when its
    result is in the folder)."""
    sources = []
    for path in batch.table_sources(table, folder):
        try:
            e = cat.by_name(os.path.basename(path))
        except KeyError:
            continue                    # not finished
        if e.steady:
            sources.append((path, e.attrs))
    plan = laws.target_plan(sources, cat, batch.result_name)
    return {key: [cost.job_cost(batch.job_params(batch.table_row(j.params)))[2] for j in jobs
                  if not os.path.exists(os.path.join(folder, j.out))]
            for key, jobs in plan.items()}
