"""The flow summary of one chute run: the one rule that turns a result into its scalars.

Every reader that needs a run's <I_D>, <mu*>, <v_x>, ... takes them from :func:`of` (the
``/summary`` group of a schema-2 file, else computed here from the stored profiles and time
series). The names, units and meanings are ``lib.run.h5schema.SUMMARY``.

Central-part values (I_D, I, mu_star, D_central, nu_bulk) are lib.physics.rheology.flow_point's:
means over margin <= y <= H - margin (lib.physics.rheology.CENTRAL_MARGIN = 5 d_s, paper,
section 3). The surface velocity is v_x of the highest bin whose solid fraction is at least
half the bulk one; the basal slip
is v_x of the lowest bin (0 <= y < binWidth: the grains touching the bed); y_large is the
large grains' mass centre. Errors are block errors widened for the flow's correlation
(lib.physics.errors.widen), then by the floors of the error model
:data:`ERROR_MODEL` (lib.physics.errors).
"""
from __future__ import annotations

import math

import numpy as np

from lib.physics import errors, rheology, stats

__all__ = ["flow_summary", "of", "precision_error", "averaging_window", "ERROR_MODEL"]

ERROR_MODEL = errors.MODEL


def averaging_window(attrs, profiles=None):
    """(t_from, t_to) of a run's averaging window (t0): the profiles' own window if there are
    profiles, else the recorded ``t_avg_from`` (older files: the last ``tAvg`` before tEnd) up
    to the time reached."""
    if profiles is not None:
        return float(profiles.t_first), float(profiles.t_last)
    t_to = float(attrs.get("t_reached", attrs["tEnd"]))
    t_from = attrs.get("t_avg_from")
    if t_from is None or not math.isfinite(float(t_from)):
        t_from = attrs["tEnd"] - attrs["tAvg"]
    return float(t_from), t_to


def _series_mean(t, x, t_from, t_to, n_blocks, factor):
    """(mean, widened block error) of the time series ``x`` over [t_from, t_to]; NaN if fewer
    than two samples per block."""
    t = np.asarray(t, float)
    w = np.asarray(x, float)[(t >= t_from - 1e-9) & (t <= t_to + 1e-9)]
    w = w[np.isfinite(w)]
    if len(w) < 2 * n_blocks:
        return math.nan, math.nan
    return float(w.mean()), factor * float(stats.block_error(stats.block_means(w, n_blocks)))


def _bin_values(profiles, k):
    """(value, block error) of v_x in bin ``k`` (widened like every profile error)."""
    if k is None:
        return math.nan, math.nan
    v = float(profiles.vx[k])
    if profiles.blocks is None or len(profiles.blocks["vx"]) < 2:
        return v, math.nan
    return v, float(stats.block_error(profiles.blocks["vx"][:, k])) * profiles.err_factor


def flow_summary(run, honest=True) -> dict:
    """The scalars of ``lib.run.h5schema.SUMMARY`` for an ``h5schema.Run`` (NaN where a value does
    not exist: no profiles, no large grains, too few samples), errors through the error model
    (lib.physics.errors.honest) unless ``honest`` is False (the correlation-widened block errors)."""
    a, pr, ts = run.attrs, run.profiles, run.timeseries
    pr = errors.widen(pr, ts)       # as every reader sees them (idempotent: read_run widened)
    t_from, t_to = averaging_window(a, pr)
    n_blocks = int(a["nBlocks"])
    factor = pr.err_factor if pr is not None else 1.0
    out = dict.fromkeys(("H_measured", "nu_bulk", "nu_bulk_err", "I_D", "I_D_err", "I", "I_err",
                         "mu_star", "mu_star_err", "D_central", "D_central_err",
                         "vx_surface", "vx_surface_err", "vx_slip", "vx_slip_err", "tau_vx"),
                        math.nan)
    out.update(t_from=t_from, t_to=t_to, n_samples=0, n_central=0, err_factor=factor)
    out["vx_mean"], out["vx_mean_err"] = _series_mean(ts["t"], ts["vx_mean"], t_from, t_to,
                                                      n_blocks, factor)
    out["y_large"], out["y_large_err"] = _series_mean(ts["t"], ts["y_large"], t_from, t_to,
                                                      n_blocks, factor)
    if pr is not None:
        fp = rheology.flow_point(pr, a["Dr"])
        out.update(H_measured=fp.H, nu_bulk=fp.nu_bulk, nu_bulk_err=fp.nu_bulk_err,
                   I_D=fp.I_D, I_D_err=fp.I_D_err, I=fp.I, I_err=fp.I_err, mu_star=fp.mu,
                   mu_star_err=fp.mu_err, D_central=fp.D, D_central_err=fp.D_err,
                   n_central=fp.n_central, n_samples=pr.n_samples, tau_vx=pr.tau_vx)
        dense = np.flatnonzero(pr.nu >= 0.5 * fp.nu_bulk) if np.isfinite(fp.nu_bulk) else []
        out["vx_surface"], out["vx_surface_err"] = _bin_values(pr, dense[-1] if len(dense) else None)
        out["vx_slip"], out["vx_slip_err"] = _bin_values(pr, 0)
    return errors.honest(out) if honest else out


def of(run) -> dict:
    """A run's flow summary: the stored ``/summary`` group if the file has one made under the
    error model in force, else :func:`flow_summary` (older files, or a model changed since)."""
    stored = getattr(run, "summary", None)
    if stored and stored.get("error_model") == ERROR_MODEL:
        return dict(stored)
    return dict(flow_summary(run), error_model=ERROR_MODEL)


def precision_error(quantity, value, err):
    """The error a precision stop judges (``precision`` of <I_D>): the honest one
    (lib.physics.errors.honest_error), so that "2 %" means 2 % of the run-to-run scatter too."""
    return errors.honest_error(quantity, value, err)
