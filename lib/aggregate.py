"""One row per run: what a campaign table of results holds (parameters, status, flow summary).

``summarise(run)`` turns an h5schema.Run into a flat dict; ``COLUMNS`` lists the columns in
order, with units. The table is written as CSV and as HDF5 (h5schema.write_table).
"""
from __future__ import annotations

import math

import numpy as np

from . import csvtable, frictionmethods, summary

__all__ = ["COLUMNS", "summarise", "write_csv", "read_csv", "why_unusable", "deposit_theta",
           "continues_at_its_slope", "is_extension", "is_run_below", "is_run_up", "is_continuation", "is_own_start", "profile_rank"]

PARAM_COLUMNS = ("Dr", "Sr", "theta", "H", "L", "kn", "dtFrac", "e", "mu", "seed", "detectSteady")

#: column -> unit (after the parameters)
COLUMNS = {
    "name": "", **{c: "" for c in PARAM_COLUMNS},
    "status": "", "steady": "", "vx_drift": "1", "t_steady": "t0", "t_avg_from": "t0", "t_reached": "t0",
    "n_samples": "1", "H_measured": "d_s", "nu_bulk": "1", "nu_bulk_err": "1",
    "I_D": "1", "I_D_err": "1", "mu_star": "1", "mu_star_err": "1", "I": "1", "I_err": "1",
    "D_central": "1", "D_central_err": "1", "vx_mean": "sqrt(g d_s)", "vx_mean_err": "sqrt(g d_s)",
    "tau_vx": "t0", "err_factor": "1", "N_s": "1", "N_l": "1", "overlap_max_avg": "d_s", "wall_time": "s",
    "particle_steps_per_s": "1/s",
    "vx_surface": "sqrt(g d_s)", "vx_surface_err": "sqrt(g d_s)", "vx_slip": "sqrt(g d_s)",
    "vx_slip_err": "sqrt(g d_s)", "y_large": "d_s", "y_large_err": "d_s",
}

#: the columns taken from the flow summary (lib.summary, names and units of h5schema.SUMMARY)
FLOW_COLUMNS = ("n_samples", "H_measured", "nu_bulk", "nu_bulk_err", "I_D", "I_D_err", "mu_star",
                "mu_star_err", "I", "I_err", "D_central", "D_central_err", "vx_mean", "vx_mean_err",
                "tau_vx", "err_factor", "vx_surface", "vx_surface_err", "vx_slip", "vx_slip_err",
                "y_large", "y_large_err")


def why_unusable(attrs, has_profiles=True):
    """'' if a result is a measured steady flow (complete, 'steady', with profiles), else why
    not: the one filter of every analysis that takes mixture points from chute results."""
    if attrs.get("status") != "complete":
        return f"status {attrs.get('status')!r}"
    if attrs.get("steady") != "steady":
        return f"flow {attrs.get('steady')!r}"
    if not has_profiles:
        return "no profiles"
    return ""


def deposit_theta(attrs):
    """The slope (deg) of the run from a deposit that a chain of ``init=`` runs began with:
    the run's own ``theta`` without init, else its recorded ``deposit_theta``, else (written
    before that was recorded) its ``init_theta``, NaN if it has neither."""
    if not attrs.get("init"):
        return float(attrs["theta"])
    return float(attrs.get("deposit_theta", attrs.get("init_theta", math.nan)))


def continues_at_its_slope(attrs):
    """True for a run started (``init=``) from a result at its own ``theta`` (recorded as
    ``init_theta``): more of the same flow, whether a profile run's (:func:`is_continuation`)
    or a friction-law run's (lib.frictionmethods.continuation). False for runs written before
    ``init_theta`` was recorded."""
    return bool(attrs.get("init")) and abs(float(attrs.get("init_theta", math.nan))
                                            - float(attrs["theta"])) < 1e-6


def is_extension(attrs):
    """True for a run that averages a steady flow longer (lib.frictionmethods.extension): it
    continues a result at its slope (:func:`continues_at_its_slope`) and averages from its
    start (detectSteady=0). A point of a friction law of its own, never a profile run."""
    return continues_at_its_slope(attrs) and not int(attrs.get("detectSteady", 1))


def _start_above(attrs):
    """deg: how much steeper the ``init=`` result a run started from was (``init_theta`` less
    the run's slope; negative if gentler), NaN without init or without ``init_theta``."""
    if not attrs.get("init"):
        return math.nan
    return float(attrs.get("init_theta", math.nan)) - float(attrs["theta"])


def is_run_below(attrs):
    """True for a run started (``init=``) from a result at a steeper slope (recorded as
    ``init_theta``): the run under a law's start slope (lib.frictionmethods.below). Law runs
    go up from their start, continuations stay at their slope."""
    return _start_above(attrs) > 1e-6


def is_run_up(attrs):
    """True for a run started (``init=``) from a result at a gentler slope (``init_theta``): a
    law run above its start (lib.frictionmethods.law_run), the counterpart of
    :func:`is_run_below`."""
    return _start_above(attrs) < -1e-6


def is_continuation(attrs):
    """True for a run that continues a profile run at its own slope
    (:func:`continues_at_its_slope`) in a chain that began from a deposit at that slope
    (:func:`deposit_theta`): a profile run like its init (Dr 3 Sr 1/4, not steady by its
    2000 t0 cap). Not one: runs with ``init=`` at another slope (friction-law runs), the
    continuation of such a run (lib.frictionmethods.plan: a law run not steady by its cap),
    extensions (:func:`is_extension`), and those written before ``init_theta`` was recorded."""
    return (continues_at_its_slope(attrs) and not is_extension(attrs)
            and abs(deposit_theta(attrs) - float(attrs["theta"])) < 1e-6)


def is_own_start(attrs):
    """True for a run from the campaign's own deposit (campaigns/paper.table): the graded one
    for a mixture, the random one for the quasi-monodisperse layer (Sr = 0)."""
    return bool(attrs.get("graded")) == (float(attrs["Sr"]) > 0) and not attrs.get("layered")


def profile_rank(attrs, theta, has_profiles=True):
    """The rule that picks a mixture's profile run at slope ``theta`` (its row in the study's
    table and figures) among its results: a sort key (lowest first), or None if the result
    cannot be it.

    Candidates are runs from a deposit and their continuations (:func:`is_continuation`; not
    the ``init=`` runs at other slopes) at ``theta`` or, at the campaign's slope, at any slope
    its methods may start from (lib.frictionmethods.is_start_slope: a mixture that stops at
    17 deg is shown where it flows): a measured steady flow (:func:`why_unusable`) first, then
    the lowest slope, then a run from a deposit before a continuation, then the campaign's own
    start (:func:`is_own_start`), then the lowest seed (a campaign row; other seeds are its
    replicas).
    """
    th = float(attrs["theta"])
    at_theta = abs(th - theta) < 1e-6
    campaign = abs(theta - frictionmethods.THETA0) < 1e-6 and frictionmethods.is_start_slope(th)
    continued = is_continuation(attrs)
    if (attrs.get("init") and not continued) or not (at_theta or campaign):
        return None
    return (bool(why_unusable(attrs, has_profiles)), round(th, 6), continued,
            not is_own_start(attrs), int(attrs["seed"]))


def summarise(run, name=""):
    """Flat dict of :data:`COLUMNS` for one run (NaN where a value does not exist)."""
    a = run.attrs
    row = {"name": name}
    for c in PARAM_COLUMNS:
        row[c] = a.get(c, math.nan)
    for c in ("status", "steady", "vx_drift", "t_steady", "t_avg_from", "t_reached", "N_s",
              "N_l", "overlap_max_avg", "wall_time", "particle_steps_per_s"):
        row[c] = a.get(c, math.nan)
    fs = summary.of(run)
    row.update({c: fs[c] for c in FLOW_COLUMNS})
    return row


def write_csv(path, rows):
    """``rows`` as CSV, numbers at the precision they carry (lib.csvtable); empty where missing."""
    csvtable.write(path, rows, list(COLUMNS))


def read_csv(path):
    """Rows as dicts, numbers converted."""
    fields, rows = csvtable.read(path)
    out = []
    for r in rows:
        row = {}
        for k, v in zip(fields, r):
            try:
                row[k] = float(v)
            except ValueError:
                row[k] = v
        out.append(row)
    return out


def combine_replicas(rows):
    """One row per scene of ``rows`` (summarise()'s) whose runs differ only in their seed
    (lib.replicas.scene_key on the parameter columns): R, the seeds, and each flow quantity's
    mean and honest combined error (lib.replicas.combine). Only complete steady runs count."""
    from . import replicas
    groups = {}
    for r in rows:
        if r.get("status") != "complete" or r.get("steady") != "steady":
            continue
        key = tuple((c, r[c]) for c in PARAM_COLUMNS if c != "seed")
        groups.setdefault(key, []).append(r)
    out = []
    for key, members in groups.items():
        row = dict(key, R=len(members), seeds=" ".join(f"{m['seed']:g}" for m in members))
        for q in ("I_D", "I", "mu_star", "nu_bulk", "D_central", "vx_mean", "vx_surface",
                  "vx_slip", "y_large"):
            row[q], row[q + "_err"] = replicas.combine([m[q] for m in members],
                                                       [m[q + "_err"] for m in members])
        out.append(row)
    return out
