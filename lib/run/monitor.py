"""Watching a run: per-sample scalars, numerical health and progress lines.

Pure functions of a :class:`lib.physics.profiles.Snapshot` or of time series (reduced units).
"""
from __future__ import annotations

import numpy as np

from lib.physics.profiles import Snapshot

__all__ = ["frame_scalars", "health_problem", "progress_line", "eta_text"]


def frame_scalars(snap: Snapshot):
    """The time-series values of one frame (see lib.run.h5schema.DATASETS['timeseries/...']).

    ekin = sum m v^2 / 2 + I omega^2 / 2 with the disk inertia I = m r^2 / 2;
    h_flow = 2 <y>_mass, the height of a uniform layer with the same mass centre.
    """
    m = snap.mass
    mtot = m.sum()
    ekin = 0.5 * np.sum(m * np.sum(snap.vel ** 2, axis=1)) \
        + 0.5 * np.sum(0.5 * m * snap.radius ** 2 * snap.omega ** 2)
    large = snap.large.astype(bool)
    y_large = (np.sum(m[large] * snap.pos[large, 1]) / m[large].sum()) if large.any() else np.nan
    ov = snap.c_overlap
    return {
        "t": float(snap.t),
        "vx_mean": float(np.sum(m * snap.vel[:, 0]) / mtot),
        "ekin": float(ekin),
        "n_contacts": float(len(ov)),
        "max_overlap": float(ov.max()) if len(ov) else 0.0,
        "mean_overlap": float(ov.mean()) if len(ov) else 0.0,
        "h_flow": float(2 * np.sum(m * snap.pos[:, 1]) / mtot),
        "y_large": float(y_large),
    }


def health_problem(snap: Snapshot, bed_y, y_top_max, overlap_max):
    """None if the frame is sound, else a one-line reason to stop the run.

    bed_y : y of the bed disks' centres; a grain centre below it has passed through the bed.
    y_top_max : highest allowed grain top (below the periodic image of the bed), d_s.
    overlap_max : largest tolerated overlap, d_s (beyond it the step is too large for kn), of a
        contact between small grains; a contact between two larger bodies tolerates it times
        the smaller diameter d_min of the pair (snap.c_dmin, d_s): at the same kn and step,
        its contact lasts d_min times longer (t_c ~ sqrt(m / kn), m ~ d^2) and reaches d_min
        times the overlap at the same impact speed (v sqrt(m / kn)), equally well resolved.
    """
    for name in ("pos", "vel", "omega", "c_force"):
        a = getattr(snap, name)
        if not np.all(np.isfinite(a)):
            return f"non-finite {name} at t={snap.t:.4g} (numerical blow-up: lower dtFrac or raise kn)"
    if len(snap.c_overlap):
        scale = np.ones_like(snap.c_overlap) if snap.c_dmin is None else np.maximum(snap.c_dmin, 1.0)
        worst = int(np.argmax(snap.c_overlap / scale))
        ov, s = snap.c_overlap[worst], scale[worst]
        if ov > overlap_max * s:
            where, limit = ("", f"{overlap_max:g}") if s == 1.0 else (
                f" between bodies of d >= {s:.3g}", f"{overlap_max:g} x {s:.3g}")
            return (f"overlap {ov:.3g} d_s{where} > overlapMax={limit} at t={snap.t:.4g} "
                    f"(contacts too soft or dt too large)")
    low = snap.pos[:, 1].min()
    if low < bed_y:
        return f"a grain passed below the bed (y={low:.3g} < {bed_y:g}) at t={snap.t:.4g}"
    top = np.max(snap.pos[:, 1] + snap.radius)
    if top > y_top_max:
        return (f"a grain reached y={top:.4g} d_s, the periodic image of the bed (limit "
                f"{y_top_max:.4g}) at t={snap.t:.4g}: the flow is too dilute for this cell")
    return None


def _duration(seconds):
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}h{m:02d}m{s:02d}s" if h else f"{m}m{s:02d}s"


def eta_text(t, t_end, wall, t_start, t_stop=None, cap=False):
    """The ETA of a progress line: the wall time left at the rate since the run's last start, with what it
    aims at: ``(tEnd)``, the run's fixed end; ``(cap)``, tEnd as a bound when the run stops on
    its precision rule (``cap``); and, before it, ``(precision)`` for ``t_stop`` (t0), the
    end the rule leads to (lib.run.runpolicy.RunPolicy.expected_end), once it is known:
    ``ETA 12m00s (precision) / 1h26m51s (cap)``."""
    rate = (t - t_start) / wall if wall > 0 else 0.0

    def left(t_to):
        eta = (t_to - t) / rate if rate > 0 else float("nan")
        return _duration(max(eta, 0.0)) if np.isfinite(eta) else "?"
    end = f"{left(t_end)} ({'cap' if cap else 'tEnd'})"
    if t_stop is not None and t_stop < t_end:
        return f"ETA {left(t_stop)} (precision) / {end}"
    return f"ETA {end}"


def progress_line(t, t_end, wall, t_start, vx_mean, max_overlap, t_stop=None, cap=False):
    """One progress line: simulated time, % done (of tEnd), wall time, ETA (:func:`eta_text`),
    mean v_x, max overlap.

    ``t_start`` is the simulated time at the run's last start, where ``wall`` began (resumed runs);
    ``t_stop`` (t0) the expected end of a run that stops on its precision rule, ``cap`` whether
    tEnd is only its bound.
    """
    done = t / t_end
    return (f"t={t:.5g}/{t_end:g} ({100 * done:5.1f}%) wall {_duration(wall)} "
            f"{eta_text(t, t_end, wall, t_start, t_stop, cap)} "
            f"vx_mean={vx_mean:.4g} max_overlap={max_overlap:.3g}")
