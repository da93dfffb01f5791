"""Time-averaged profiles across the flow: solid fractions, velocity and the 2x2 stress tensor.

For slabs k of width w_k (edges[k] <= y < edges[k+1]) spanning the period L, with A_k = L w_k and
a_ik the exact area of disk i inside slab k (``slabs.slab_areas``), f_ik = a_ik / (pi r_i^2):

    nu_k      = sum_i a_ik / A_k                      (nu_s, nu_l: the same over small / large)
    vx_k      = sum_i m_i f_ik v_i / sum_i m_i f_ik   (mass-weighted)
    sigma_k   = sigma_kin + sigma_con, compressive positive, in rho g d_s:
    sigma_kin = sum_i m_i f_ik (v_i - vbar_k)(v_i - vbar_k) / A_k
    sigma_con = -sum_c g_ck F_c (x) l_c / A_k

where F_c is the force on body 1 of contact c, l_c the branch vector from body 1 to body 2 and
g_ck the fraction of the branch inside slab k (``slabs.segment_fractions``). The velocity
fluctuations are taken about vbar_k, the *time-averaged* mass-weighted velocity of the slab, so
the kinetic stress of a steady flow is the Reynolds-like stress of its fluctuations; this is
exact with running sums: sum m v v - (sum m v)(sum m v) / sum m. P = sigma_yy and, because x
points down the slope and sigma is compressive positive, the down-slope shear stress is
tau = -sigma_xy (lib.rheology.pressure_shear), so that eq. (3) of the paper reads
tau = rho g sin(theta) int_y^inf nu dy' > 0.

Samples are kept per frame so that errors come from block averaging (``stats``).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from . import slabs, stats

__all__ = ["Snapshot", "Profiles", "ProfileAccumulator", "widen_errors"]


@dataclasses.dataclass(frozen=True)
class Snapshot:
    """The scene at one instant, in reduced units (copied out of YADE by yade_scripts/state.py).

    t : float, t0; length : float, d_s (period along x)
    pos (N, 2), vel (N, 2), omega (N,) angular velocity about z (1/t0), radius (N,), mass (N,),
    large (N,) bool: the flowing grains (disks: moment of inertia m r^2 / 2)
    c_pos1 (M, 2): centre of body 1 of each contact (a grain or a bed disk), d_s
    c_branch (M, 2): branch vector from body 1 to body 2 (periodic shift included), d_s
    c_force (M, 2): force on body 1 from body 2, rho g d_s^2
    c_overlap (M,): overlap, d_s
    c_dmin (M,) or None: the smaller diameter of the two bodies of each contact, d_s
    """

    t: float
    length: float
    pos: np.ndarray
    vel: np.ndarray
    omega: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    large: np.ndarray
    c_pos1: np.ndarray
    c_branch: np.ndarray
    c_force: np.ndarray
    c_overlap: np.ndarray
    c_dmin: np.ndarray | None = None


@dataclasses.dataclass(frozen=True)
class Profiles:
    """Time-averaged profiles on n bins, with block-averaging standard errors (``*_err``).

    edges (n+1,), y (n,) bin centres: d_s above the bed reference
    nu, nu_s, nu_l (n,): areal solid fractions; vx (n,): sqrt(g d_s), NaN where no grain was seen
    sigma (n, 2, 2): stress, rho g d_s, compressive positive, [[xx, xy], [yx, yy]]
    sigma_kin (n, 2, 2): its kinetic part
    n_samples, t_first, t_last: frames averaged and their time span (t0)
    blocks : dict name -> (n_blocks, n, ...) per-block values of nu, nu_s, nu_l, vx, sigma, from
        which errors of derived quantities (I_D, mu*) follow by block averaging; None if unknown
    err_factor: the factor the ``*_err`` carry over plain block errors, and by which errors
        derived from ``blocks`` must be widened (:func:`widen_errors`; 1 = plain block errors)
    tau_vx: correlation time (t0) of the mean velocity over the window (NaN if not measured)
    """

    edges: np.ndarray
    y: np.ndarray
    nu: np.ndarray
    nu_s: np.ndarray
    nu_l: np.ndarray
    vx: np.ndarray
    sigma: np.ndarray
    sigma_kin: np.ndarray
    nu_err: np.ndarray
    nu_s_err: np.ndarray
    nu_l_err: np.ndarray
    vx_err: np.ndarray
    sigma_err: np.ndarray
    n_samples: int
    t_first: float
    t_last: float
    blocks: dict | None = None
    err_factor: float = 1.0
    tau_vx: float = float("nan")


_ERR_FIELDS = ("nu_err", "nu_s_err", "nu_l_err", "vx_err", "sigma_err")


def widen_errors(profiles, t, vx_mean):
    """``profiles`` with errors widened for the correlation of the flow over their window.

    Block errors assume blocks longer than the correlation time; the chute's slow drifts
    (~100 t0, docs/benchmark.md) are as long as the blocks of a few-hundred-t0 average. The
    mean-velocity record ``vx_mean`` (sqrt(g d_s), sampled at times ``t``, t0) over
    [t_first, t_last] gives the factor (lib.stats.error_factor, about 1.3-1.7 in chute runs),
    applied to every ``*_err`` and recorded in ``err_factor`` (so derived errors follow, and
    widening twice does not compound). Unchanged if there are no blocks or too few samples.
    """
    if profiles.blocks is None:
        return profiles
    n_blocks = len(profiles.blocks["nu"])
    t = np.asarray(t, float)
    sel = (t >= profiles.t_first - 1e-9) & (t <= profiles.t_last + 1e-9)
    w = np.asarray(vx_mean, float)[sel]
    if len(w) < 2 * n_blocks:
        return profiles
    tau, factor = stats.error_factor(w, float(np.median(np.diff(t[sel]))), n_blocks)
    rescale = factor / profiles.err_factor
    return dataclasses.replace(profiles, err_factor=factor, tau_vx=tau,
                               **{k: getattr(profiles, k) * rescale for k in _ERR_FIELDS})


#: profiles kept per block (Profiles.blocks)
BLOCK_FIELDS = ("nu", "nu_s", "nu_l", "vx", "sigma")

#: per-frame sums kept by the accumulator, with their shape after the bin axis
_FIELDS = {"area_s": (), "area_l": (), "mass": (), "mom": (2,), "mvv": (2, 2), "fl": (2, 2)}


class ProfileAccumulator:
    """Accumulate frames, then conclude: ``acc.add(snap)`` per sample, ``acc.result(n_blocks)``.

    edges : (n_bins + 1,) increasing bin edges, d_s.
    """

    def __init__(self, edges):
        self.edges = np.asarray(edges, float)
        if self.edges.ndim != 1 or len(self.edges) < 2 or np.any(np.diff(self.edges) <= 0):
            raise ValueError("edges must be a 1-D increasing array of at least two values")
        self.frames = {name: [] for name in _FIELDS}
        self.times = []

    @property
    def n_samples(self):
        return len(self.times)

    def add(self, snap: Snapshot):
        """Add one frame (no normalising here)."""
        frame = frame_sums(snap, self.edges)
        for name in _FIELDS:
            self.frames[name].append(frame[name])
        self.times.append(float(snap.t))
        self.length = float(snap.length)

    def state(self):
        """Everything needed to rebuild this accumulator (for checkpoints): dict of arrays."""
        out = {"edges": self.edges, "times": np.asarray(self.times)}
        nb = len(self.edges) - 1
        for name, shape in _FIELDS.items():
            out[name] = (np.asarray(self.frames[name]) if self.frames[name]
                         else np.zeros((0, nb) + shape))
        out["length"] = np.asarray(getattr(self, "length", np.nan))
        return out

    @classmethod
    def from_state(cls, st):
        acc = cls(st["edges"])
        acc.times = list(np.asarray(st["times"], float))
        for name in _FIELDS:
            acc.frames[name] = list(np.asarray(st[name]))
        if np.isfinite(st["length"]):
            acc.length = float(st["length"])
        return acc

    def drop_before(self, t):
        """Forget frames sampled before time ``t`` (t0)."""
        keep = int(np.searchsorted(np.asarray(self.times), t - 1e-9))
        self.times = self.times[keep:]
        for name in self.frames:
            self.frames[name] = self.frames[name][keep:]

    def result(self, n_blocks, trim=True, t_from=None) -> Profiles:
        """Average the frames (those at t >= ``t_from`` if given); errors from ``n_blocks``
        contiguous blocks of frames.

        With ``trim``, bins above the highest bin any grain ever reached are dropped.
        """
        first = 0 if t_from is None else int(np.searchsorted(np.asarray(self.times), t_from - 1e-9))
        times = self.times[first:]
        if not times:
            raise RuntimeError("no samples were added: call add() before result()")
        arrays = {name: np.asarray(v[first:]) for name, v in self.frames.items()}
        total = _derive({k: v.sum(axis=0) for k, v in arrays.items()}, len(times),
                        self.edges, self.length)
        blocks = [_derive({k: v[s].sum(axis=0) for k, v in arrays.items()}, s.stop - s.start,
                          self.edges, self.length)
                  for s in stats.block_slices(len(times), n_blocks)]
        err = {k: stats.block_error([b[k] for b in blocks]) for k in total}
        nb = len(self.edges) - 1
        if trim:
            seen = np.flatnonzero(arrays["mass"].sum(axis=0) > 0)
            nb = int(seen[-1]) + 1 if len(seen) else 1
        cut = slice(0, nb)
        edges = self.edges[: nb + 1]
        return Profiles(
            edges=edges, y=0.5 * (edges[1:] + edges[:-1]),
            nu=total["nu"][cut], nu_s=total["nu_s"][cut], nu_l=total["nu_l"][cut],
            vx=total["vx"][cut], sigma=total["sigma"][cut], sigma_kin=total["sigma_kin"][cut],
            nu_err=err["nu"][cut], nu_s_err=err["nu_s"][cut], nu_l_err=err["nu_l"][cut],
            vx_err=err["vx"][cut], sigma_err=err["sigma"][cut],
            n_samples=len(times), t_first=times[0], t_last=times[-1],
            blocks={k: np.array([b[k][cut] for b in blocks]) for k in BLOCK_FIELDS})


def frame_sums(snap: Snapshot, edges):
    """Per-bin sums of one frame: areas of small and large grains, mass, momentum (2,),
    sum m v (x) v (2, 2) and the contact sum -sum g F (x) l (2, 2)."""
    r = snap.radius
    area = slabs.slab_areas(snap.pos[:, 1], r, edges)                 # (N, nb)
    frac = area / (np.pi * r[:, None] ** 2)
    mf = frac * snap.mass[:, None]                                    # m_i f_ik
    large = snap.large.astype(bool)
    out = {
        "area_s": area[~large].sum(axis=0),
        "area_l": area[large].sum(axis=0),
        "mass": mf.sum(axis=0),
        "mom": mf.T @ snap.vel,
        "mvv": np.einsum("ik,ia,ib->kab", mf, snap.vel, snap.vel),
    }
    if len(snap.c_force):
        y1 = snap.c_pos1[:, 1]
        g = slabs.segment_fractions(y1, y1 + snap.c_branch[:, 1], edges)   # (M, nb)
        out["fl"] = -np.einsum("ck,ca,cb->kab", g, snap.c_force, snap.c_branch)
    else:
        out["fl"] = np.zeros((len(edges) - 1, 2, 2))
    return out


def _derive(s, n_frames, edges, length):
    """Profiles from sums over ``n_frames`` frames (see the module docstring)."""
    slab = length * np.diff(edges) * n_frames                          # A_k times frames
    nu_s = s["area_s"] / slab
    nu_l = s["area_l"] / slab
    with np.errstate(invalid="ignore", divide="ignore"):
        vbar = s["mom"] / s["mass"][:, None]
    has = s["mass"] > 0
    kin = s["mvv"] - np.einsum("ka,kb->kab", np.where(has[:, None], s["mom"], 0.0),
                               np.where(has[:, None], vbar, 0.0))
    sigma_kin = kin / slab[:, None, None]
    sigma = sigma_kin + s["fl"] / slab[:, None, None]
    return {"nu": nu_s + nu_l, "nu_s": nu_s, "nu_l": nu_l, "vx": np.where(has, vbar[:, 0], np.nan),
            "sigma": sigma, "sigma_kin": sigma_kin}
