"""One row per run: what a campaign table of results holds (parameters, status, flow summary).

``summarise(run)`` turns an h5schema.Run into a flat dict; ``COLUMNS`` lists the columns in
order, with units. The table is written as CSV and as HDF5 (h5schema.write_table).
"""
from __future__ import annotations

import math

import numpy as np

from lib.study import csvtable
from lib.run import summary

__all__ = ["COLUMNS", "summarise", "write_csv", "read_csv", "combine_replicas"]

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

#: the columns taken from the flow summary (lib.run.summary, names and units of h5schema.SUMMARY)
FLOW_COLUMNS = ("n_samples", "H_measured", "nu_bulk", "nu_bulk_err", "I_D", "I_D_err", "mu_star",
                "mu_star_err", "I", "I_err", "D_central", "D_central_err", "vx_mean", "vx_mean_err",
                "tau_vx", "err_factor", "vx_surface", "vx_surface_err", "vx_slip", "vx_slip_err",
                "y_large", "y_large_err")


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
    """``rows`` as CSV, numbers at the precision they carry (lib.study.csvtable); empty where missing."""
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
    (lib.study.replicas.scene_key on the parameter columns): R, the seeds, and each flow quantity's
    mean and honest combined error (lib.study.replicas.combine). Only complete steady runs count."""
    from lib.study import replicas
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
