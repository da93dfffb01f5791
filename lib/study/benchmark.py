"""Error of a run against a reference run of the same scene, next to its statistical noise.

A cheaper run (softer contacts, longer time step, shorter averaging, ...) is judged by how far
its steady flow lies from a stiff, small-step, long-averaged reference of the same scene:

- scalars ``vx_mean`` (sqrt(g d_s)), ``nu_bulk``, ``I_D``, ``mu_star`` (lib.run.summary, without the
  seed-to-seed floor: both runs share their scene):
  relative deviation q / q_ref - 1 and its noise sqrt(err^2 + err_ref^2) / |q_ref|;
- profiles v_x(y) and D(y) (eq. 4) over the reference's central part (lib.physics.rheology.central_part,
  the one rule of the paper's central part, which keeps the central half of a thin layer):
  relative L2 distance ||f - f_ref|| / ||f_ref|| on the common bins, and its noise
  sqrt(sum(err^2 + err_ref^2)) / ||f_ref|| (the L2 distance two independent noisy copies of the
  same profile would show on average).

A deviation is a bias only where it clearly exceeds its noise (``significant``: more than
2 noise units). Cost is the run's wall time and particle-steps per second as recorded by
chute.py; wall-time ratios are only meaningful between runs of one benchmark sitting (the machine's load changes between sittings).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from lib.physics import errors, rheology, stats
from lib.run import summary
from lib.physics.profiles import Profiles

__all__ = ["SCALARS", "scalar_deviation", "profile_l2", "compare", "sub_window"]

SCALARS = ("vx_mean", "nu_bulk", "I_D", "mu_star")

#: a deviation counts as a bias beyond this many noise units
SIGNIFICANT = 2.0


def scalar_deviation(q, q_err, ref, ref_err):
    """(relative deviation, relative noise) of ``q`` against ``ref``; NaN if ref is 0 or NaN."""
    if not np.isfinite(ref) or ref == 0:
        return math.nan, math.nan
    return q / ref - 1.0, math.hypot(q_err, ref_err) / abs(ref)


def profile_l2(f, f_err, f_ref, f_ref_err, mask):
    """(relative L2 distance, its noise) of profile ``f`` against ``f_ref`` over bins ``mask``.

    All arrays (n,) on the same bins; bins where any value is non-finite are left out.
    """
    f, f_err, f_ref, f_ref_err = (np.asarray(a, float) for a in (f, f_err, f_ref, f_ref_err))
    m = np.asarray(mask, bool) & np.isfinite(f) & np.isfinite(f_ref)
    m &= np.isfinite(f_err) & np.isfinite(f_ref_err)
    norm = math.sqrt(float(np.sum(f_ref[m] ** 2)))
    if not m.any() or norm == 0:
        return math.nan, math.nan
    dist = math.sqrt(float(np.sum((f[m] - f_ref[m]) ** 2)))
    noise = math.sqrt(float(np.sum(f_err[m] ** 2 + f_ref_err[m] ** 2)))
    return dist / norm, noise / norm


def _diameter_profile(pr, dr):
    """D(y) (eq. 4) and its block-averaging error, (n,) each."""
    d = rheology.mean_diameter(pr.nu_s, pr.nu_l, dr)
    if pr.blocks is None:
        return d, np.full_like(d, np.nan)
    per = [rheology.mean_diameter(s, l, dr) for s, l in zip(pr.blocks["nu_s"], pr.blocks["nu_l"])]
    return d, stats.block_error(per) * pr.err_factor


def compare(run, ref, margin=rheology.CENTRAL_MARGIN):
    """Deviations of h5schema.Run ``run`` from ``ref`` (same scene and bin edges; the
    profiles' common bins of the reference's central part are compared, ``margin`` in d_s as
    in lib.physics.rheology.central_part).

    Returns a dict: ``dev_<q>`` and ``noise_<q>`` for q in :data:`SCALARS`, ``l2_vx``,
    ``l2_vx_noise``, ``l2_D``, ``l2_D_noise``, ``bias`` (names of the quantities whose
    deviation exceeds SIGNIFICANT noise units, ';'-joined), ``max_dev`` (largest |dev| of
    vx_mean and I_D), and the run's cost: ``wall_time`` (s), ``particle_steps_per_s``,
    ``t_reached`` (t0), ``steps``.
    """
    # the same scene (seed, bed, grains) on both sides: its own mean is shared, so the
    # seed-to-seed floor of lib.physics.errors does not enter a numerics comparison
    a, r = summary.flow_summary(run, honest=False), summary.flow_summary(ref, honest=False)
    out = {}
    bias = []
    for q in SCALARS:
        dev, noise = scalar_deviation(a[q], a[f"{q}_err"], r[q], r[f"{q}_err"])
        out[f"dev_{q}"], out[f"noise_{q}"] = dev, noise
        if np.isfinite(dev) and abs(dev) > SIGNIFICANT * noise:
            bias.append(q)
    pr, pf = run.profiles, ref.profiles
    # profiles are trimmed above the highest bin a grain reached: compare the common bins
    n = min(len(pr.y), len(pf.y)) if pr is not None and pf is not None else 0
    if n == 0 or not np.allclose(pr.y[:n], pf.y[:n]):
        raise ValueError("compare: runs without profiles or with different bins")
    mask = rheology.central_part(pf, margin)[2][:n]
    out["l2_vx"], out["l2_vx_noise"] = profile_l2(pr.vx[:n], pr.vx_err[:n], pf.vx[:n],
                                                  pf.vx_err[:n], mask)
    dr = float(ref.attrs["Dr"])
    d, d_err = _diameter_profile(pr, dr)
    d_ref, d_ref_err = _diameter_profile(pf, dr)
    out["l2_D"], out["l2_D_noise"] = profile_l2(d[:n], d_err[:n], d_ref[:n], d_ref_err[:n], mask)
    for q in ("vx", "D"):
        if np.isfinite(out[f"l2_{q}"]) and out[f"l2_{q}"] > SIGNIFICANT * out[f"l2_{q}_noise"]:
            bias.append(f"{q}(y)")
    out["bias"] = ";".join(bias)
    out["max_dev"] = max(abs(out["dev_vx_mean"]), abs(out["dev_I_D"]))
    for k in ("wall_time", "particle_steps_per_s", "t_reached", "steps"):
        out[k] = float(run.attrs.get(k, math.nan))
    return out


def sub_window(run, first, count):
    """The run as if it had averaged only over its blocks ``first`` ... ``first + count - 1``.

    The averaging window of ``run`` is cut into nBlocks equal blocks (``profiles.blocks``);
    the sub-window's profiles are the mean of the chosen blocks and its errors come from their
    spread (so ``count`` >= 2), widened by lib.physics.errors.widen over the sub-window; its
    time series keeps what precedes the sub-window's end, with ``t_avg_from`` at its start and
    nBlocks = ``count``. This measures the error of a
    shorter averaging time on one long run (the error against tAvg).
    """
    pr = run.profiles
    n_blocks = len(pr.blocks["nu"])
    if count < 2 or first < 0 or first + count > n_blocks:
        raise ValueError(f"sub_window: blocks {first}..{first + count - 1} of {n_blocks} "
                         f"(need at least 2)")
    sel = slice(first, first + count)
    mean = {k: v[sel].mean(axis=0) for k, v in pr.blocks.items()}
    err = {k: stats.block_error(v[sel]) for k, v in pr.blocks.items()}
    span = (pr.t_last - pr.t_first) / n_blocks
    t_from, t_to = pr.t_first + first * span, pr.t_first + (first + count) * span
    sub = Profiles(edges=pr.edges, y=pr.y, nu=mean["nu"], nu_s=mean["nu_s"], nu_l=mean["nu_l"],
                   vx=mean["vx"], sigma=mean["sigma"], sigma_kin=np.full_like(pr.sigma_kin, np.nan),
                   nu_err=err["nu"], nu_s_err=err["nu_s"], nu_l_err=err["nu_l"], vx_err=err["vx"],
                   sigma_err=err["sigma"], n_samples=int(round(pr.n_samples * count / n_blocks)),
                   t_first=t_from, t_last=t_to, blocks={k: v[sel] for k, v in pr.blocks.items()})
    t = np.asarray(run.timeseries["t"])
    keep = t <= t_to + 1e-9
    ts = {k: np.asarray(v)[keep] for k, v in run.timeseries.items()}
    sub = errors.widen(sub, ts)                           # the sub-window's own correlation
    attrs = dict(run.attrs, t_avg_from=t_from, nBlocks=count, tAvg=t_to - t_from)
    return dataclasses.replace(run, attrs=attrs, profiles=sub, timeseries=ts)
