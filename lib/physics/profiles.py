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
tau = -sigma_xy (lib.physics.rheology.pressure_shear), so that eq. (3) of the paper reads
tau = rho g sin(theta) int_y^inf nu dy' > 0.

Samples are kept per frame so that errors come from block averaging (``stats``).

These are the profiles of runs recorded before the consistent coarse-graining: nu is the right
field for the paper's solid fractions, but its weight (eq. 3) and the branch stress are two
coarse-grainings that agree only for grains small against the bins. An accumulator made with
``cg_width`` also sums over fine slabs (lib.physics.cg), and its velocity and stress come from one kernel
with the mass density, so that the weight of the centres (``weight``) balances them bin by bin.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from lib.physics import cg as cgmod, slabs, stats

__all__ = ["Snapshot", "Profiles", "ProfileAccumulator", "widen_errors", "frames_per_pack"]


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
    cg: lib.physics.cg.CGSums of the fine-slab sums, or None (results recorded without them)
    weight (n,) or None: the weight of the centres above each bin centre seen by the same kernel
        as vx and sigma (lib.physics.cg), rho d_s (times g cos theta: the load P balances); None when vx
        and sigma are the slab fields above (mixed coarse-graining)
    cg_width: standard deviation (d_s) of the kernel of vx, sigma and weight (NaN: slab fields)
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
    cg: cgmod.CGSums | None = None
    weight: np.ndarray | None = None
    cg_width: float = float("nan")


_ERR_FIELDS = ("nu_err", "nu_s_err", "nu_l_err", "vx_err", "sigma_err")


def widen_errors(profiles, t, vx_mean):
    """``profiles`` with errors widened for the correlation of the flow over their window.

    Block errors assume blocks longer than the correlation time; the chute's slow drifts
    (~100 t0, docs/benchmark.md) are as long as the blocks of a few-hundred-t0 average. The
    mean-velocity record ``vx_mean`` (sqrt(g d_s), sampled at times ``t``, t0) over
    [t_first, t_last] gives the factor (lib.physics.stats.error_factor, about 1.1-2.6 in chute runs),
    applied to every ``*_err`` and recorded in ``err_factor`` (so derived errors follow, and
    widening twice does not compound). Unchanged if there are no blocks or too few samples.
    Which record widens a run's errors is lib.physics.errors.widen's rule.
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


#: time (t0) one stored pack of frames spans in a run (:func:`frames_per_pack`)
PACK_TIME = 1.0


def frames_per_pack(sample_every, window, n_blocks):
    """Frames summed into one stored pack for samples every ``sample_every`` t0: a pack spans
    about :data:`PACK_TIME`, but the shortest averaging ``window`` (t0) keeps at least four
    packs in each of its ``n_blocks`` blocks (a window starts and ends on packs)."""
    fit = int(window / (sample_every * n_blocks * 4))
    return max(1, min(int(round(PACK_TIME / sample_every)), fit))


#: profiles kept per block (Profiles.blocks)
BLOCK_FIELDS = ("nu", "nu_s", "nu_l", "vx", "sigma")

#: per-frame sums kept by the accumulator, with their shape after the bin axis
_FIELDS = {"area_s": (), "area_l": (), "mass": (), "mom": (2,), "mvv": (2, 2), "fl": (2, 2)}


class ProfileAccumulator:
    """Accumulate frames, then conclude: ``acc.add(snap)`` per sample, ``acc.result(n_blocks)``.

    edges : (n_bins + 1,) increasing bin edges, d_s. cg_width : None (the slab fields alone), or
    the kernel width (d_s) of the consistent fields (lib.physics.cg): fine-slab sums are then kept too
    and the result's vx, sigma and weight come from them. pack : frames summed into one stored
    entry (a pack, time-stamped by its first and last frame), so that frequent samples cost no
    memory: the contact stress decorrelates within a few contact times, and sampling it often is
    what makes its time average precise. Windows and blocks start and end on packs.
    """

    def __init__(self, edges, cg_width=None, pack=1):
        self.edges = np.asarray(edges, float)
        if self.edges.ndim != 1 or len(self.edges) < 2 or np.any(np.diff(self.edges) <= 0):
            raise ValueError("edges must be a 1-D increasing array of at least two values")
        if int(pack) < 1:
            raise ValueError(f"pack must be a positive number of frames, got {pack!r}")
        self.pack = int(pack)
        self.cg_width = None if cg_width is None else float(cg_width)
        self.cg_edges = None if cg_width is None else cgmod.fine_edges(self.edges)
        self.frames = {name: [] for name in self._names()}
        self.times, self.ends, self.counts = [], [], []
        self._open = None                       # the pack being filled: (sums, first t, last t, n)

    def _names(self):
        return list(_FIELDS) + ([] if self.cg_edges is None else [f"cg_{k}" for k in cgmod.SUMS])

    @property
    def n_samples(self):
        return int(sum(self.counts)) + (self._open[3] if self._open else 0)

    def add(self, snap: Snapshot):
        """Add one frame (no normalising here)."""
        frame = frame_sums(snap, self.edges)
        if self.cg_edges is not None:
            frame.update({f"cg_{k}": v for k, v in cgmod.frame_sums(snap, self.cg_edges).items()})
        t = float(snap.t)
        if self._open is None:
            self._open = (frame, t, t, 1)
        else:
            sums, t0, _, n = self._open
            self._open = ({k: sums[k] + frame[k] for k in sums}, t0, t, n + 1)
        self.length = float(snap.length)
        if self._open[3] >= self.pack:
            self._close()

    def _close(self):
        if self._open is None:
            return
        sums, t0, t1, n = self._open
        for name in self.frames:
            self.frames[name].append(sums[name])
        self.times.append(t0)
        self.ends.append(t1)
        self.counts.append(n)
        self._open = None

    def state(self):
        """Everything needed to rebuild this accumulator (for checkpoints): dict of arrays.
        The pack being filled is closed first."""
        self._close()
        out = {"edges": self.edges, "times": np.asarray(self.times), "ends": np.asarray(self.ends),
               "counts": np.asarray(self.counts, int), "pack": np.asarray(self.pack)}
        shapes = dict(_FIELDS)
        nbs = dict.fromkeys(_FIELDS, len(self.edges) - 1)
        if self.cg_edges is not None:
            out["cg_width"] = np.asarray(self.cg_width)
            shapes.update({f"cg_{k}": v for k, v in cgmod.SUMS.items()})
            nbs.update(dict.fromkeys((f"cg_{k}" for k in cgmod.SUMS), len(self.cg_edges) - 1))
        for name, shape in shapes.items():
            out[name] = (np.asarray(self.frames[name]) if self.frames[name]
                         else np.zeros((0, nbs[name]) + shape))
        out["length"] = np.asarray(getattr(self, "length", np.nan))
        return out

    @classmethod
    def from_state(cls, st):
        width = float(st["cg_width"]) if "cg_width" in st else None
        acc = cls(st["edges"], cg_width=width, pack=int(st["pack"]) if "pack" in st else 1)
        acc.times = list(np.asarray(st["times"], float))
        acc.ends = list(np.asarray(st["ends"], float)) if "ends" in st else list(acc.times)
        acc.counts = (list(np.asarray(st["counts"], int)) if "counts" in st
                      else [1] * len(acc.times))
        for name in acc.frames:
            acc.frames[name] = list(np.asarray(st[name]))
        if np.isfinite(st["length"]):
            acc.length = float(st["length"])
        return acc

    def drop_before(self, t):
        """Forget the packs begun before time ``t`` (t0)."""
        self._close()
        keep = int(np.searchsorted(np.asarray(self.times), t - 1e-9))
        self.times, self.ends, self.counts = self.times[keep:], self.ends[keep:], self.counts[keep:]
        for name in self.frames:
            self.frames[name] = self.frames[name][keep:]

    def packs_from(self, t_from):
        """Stored packs begun at or after ``t_from`` (t0), the pack being filled closed first:
        how many averaging blocks a window from there can have."""
        self._close()
        return len(self.times) - int(np.searchsorted(np.asarray(self.times), t_from - 1e-9))

    def result(self, n_blocks, trim=True, t_from=None) -> Profiles:
        """Average the frames (the packs begun at t >= ``t_from`` if given); errors from
        ``n_blocks`` contiguous blocks of packs.

        With ``trim``, bins above the highest bin any grain ever reached are dropped.
        """
        self._close()
        first = 0 if t_from is None else int(np.searchsorted(np.asarray(self.times), t_from - 1e-9))
        times = self.times[first:]
        if not times:
            raise RuntimeError("no samples were added: call add() before result()")
        counts = np.asarray(self.counts[first:], int)
        arrays = {name: np.asarray(self.frames[name][first:]) for name in _FIELDS}
        slices = stats.block_slices(len(times), n_blocks)
        total = _derive({k: v.sum(axis=0) for k, v in arrays.items()}, int(counts.sum()),
                        self.edges, self.length)
        blocks = [_derive({k: v[s].sum(axis=0) for k, v in arrays.items()}, int(counts[s].sum()),
                          self.edges, self.length)
                  for s in slices]
        err = {k: stats.block_error([b[k] for b in blocks]) for k in total}
        nb = len(self.edges) - 1
        if trim:
            seen = np.flatnonzero(arrays["mass"].sum(axis=0) > 0)
            nb = int(seen[-1]) + 1 if len(seen) else 1
        cut = slice(0, nb)
        edges = self.edges[: nb + 1]
        pr = Profiles(
            edges=edges, y=0.5 * (edges[1:] + edges[:-1]),
            nu=total["nu"][cut], nu_s=total["nu_s"][cut], nu_l=total["nu_l"][cut],
            vx=total["vx"][cut], sigma=total["sigma"][cut], sigma_kin=total["sigma_kin"][cut],
            nu_err=err["nu"][cut], nu_s_err=err["nu_s"][cut], nu_l_err=err["nu_l"][cut],
            vx_err=err["vx"][cut], sigma_err=err["sigma"][cut],
            n_samples=int(counts.sum()), t_first=times[0], t_last=self.ends[-1],
            blocks={k: np.array([b[k][cut] for b in blocks]) for k in BLOCK_FIELDS})
        if self.cg_edges is None:
            return pr
        sums = cgmod.mean_sums(self.cg_edges, {k: np.asarray(self.frames[f"cg_{k}"][first:])
                                               for k in cgmod.SUMS}, counts, self.length, slices)
        return cgmod.consistent(dataclasses.replace(pr, cg=sums), self.cg_width)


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
