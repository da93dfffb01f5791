"""Consistent coarse-graining: one kernel for the mass density, the contact stress and the
kinetic stress, so that the momentum balance holds bin by bin at any grain size.

With a kernel K(y') of unit integral centred near y, averaged over x along the period L
(Goldhirsch, Granular Matter 12, 239 (2010); Weinhart, Thornton, Luding & Bokhove, Granular
Matter 14, 289 (2012), "MercuryCG"):

    rho(y)     = (1/L) sum_i m_i K(y_i)                          mass of the centres
    rho V(y)   = (1/L) sum_i m_i v_i K(y_i)
    sigma_kin  = (1/L) sum_i m_i (v_i - V)(v_i - V) K(y_i)
    sigma_con  = -(1/L) sum_c F_c (x) l_c int_0^1 K(y_1c + s l_cy) ds     along the branch

(F_c the force on body 1 of contact c, l_c the branch from body 1 to body 2; compressive
positive). Because int_0^1 l_cy K(y_1c + s l_cy) ds = B(y_2c) - B(y_1c), with B(y) = int_-inf^y K
the share of the kernel below y, the contact stress is a sum over bodies of their net contact
force: sigma_con_{a y} = (1/L) sum_i f_ia B(y_i) once the kernel clears the bed disks' centres.
A steady layer on a slope theta has f_i = m_i (a_i - g) with g = (sin theta, -cos theta), so its
time average is exactly

    P(y) + rho V_y V_y = g cos(theta) W(y),   tau(y) = g sin(theta) W(y),
    W(y) = (1/L) sum_i m_i B(y_i)        the weight of the centres above y, seen by the kernel,

up to the change of the layer's momentum over the window divided by its length and the
sampling error of the accelerations (lib.physics.claims.weight_balance measures it).

The run adds, per frame, sums over fine slabs of width :data:`BIN` (a top-hat kernel: a centre
counts in its slab, a branch by the fraction of its length in the slab, lib.physics.slabs), and
:data:`BELOW`-type sums of the share of each slab below every centre. Any kernel made of those
slabs, K = sum_j g_j T_j with sum_j g_j = 1, is then exact for all fields at once: each is linear
in the kernel. :func:`kernel_weights` builds a Gaussian of standard deviation w (d_s) sampled on
the slabs and cut at 3 w (MercuryCG's Gaussian), :func:`consistent` applies it.

The paper's nu(y) is another field, each disk spread over its area (lib.physics.profiles); it stays what
the solid fractions and D(y) (eq. 4) are made of. Velocities and stresses come from this module.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from lib.physics import slabs, stats
from lib.physics.scene import BED_Y

__all__ = ["BIN", "WIDTH", "BOTTOM", "CUT", "SUMS", "CGSums", "fine_edges", "frame_sums", "mean_sums",
           "kernel_weights", "clears_bed", "fields", "consistent"]

#: width of the fine slabs the run sums over (d_s): a quarter of a small grain
BIN = 0.25
#: standard deviation (d_s) of the kernel a run's own profiles and summary use: one small grain.
#: Any other width can be applied to a result afterwards (:func:`consistent`): the sums serve all
WIDTH = 1.0
#: lowest slab edge (d_s): below the bed disks' centres (lib.physics.scene.BED_Y = -1/2), so that every
#: branch to the bed lies inside the slabs
BOTTOM = -1.0
#: the Gaussian kernel is cut at CUT standard deviations
CUT = 3.0
#: per-frame sums and their shape after the slab axis
SUMS = {"mass": (), "mom": (2,), "mvv": (2, 2), "fl": (2, 2), "below": ()}


@dataclasses.dataclass(frozen=True)
class CGSums:
    """Time-averaged fine-slab sums, per frame and per unit length L (``fields`` turns them into
    fields on any kernel).

    edges (m+1,): slab edges, d_s
    mass (m,): (1/L) sum m_i over the centres in each slab, rho d_s
    mom (m, 2): the same of m_i v_i, rho d_s sqrt(g d_s)
    mvv (m, 2, 2): the same of m_i v_i v_i, rho g d_s^2
    fl (m, 2, 2): -(1/L) sum_c F_c (x) l_c times the fraction of the branch in the slab, rho g d_s^2
    below (m,): (1/L) sum_i m_i times the share of the slab below y_i, rho d_s
    blocks: dict name -> (n_blocks, m, ...) of the same per averaging block (or None)
    """

    edges: np.ndarray
    mass: np.ndarray
    mom: np.ndarray
    mvv: np.ndarray
    fl: np.ndarray
    below: np.ndarray
    blocks: dict | None = None


def fine_edges(coarse_edges):
    """The fine slabs from :data:`BOTTOM` up to the top of the profile bins, (m+1,) d_s."""
    top = float(np.asarray(coarse_edges)[-1])
    n = int(np.ceil((top - BOTTOM) / BIN - 1e-9))
    return BOTTOM + BIN * np.arange(n + 1)


def frame_sums(snap, edges):
    """One frame's fine-slab sums {name: (m, ...)} (:data:`SUMS`), not yet divided by L.

    ``snap``: a lib.physics.profiles.Snapshot; ``edges``: :func:`fine_edges`. A centre outside the
    slabs counts in no slab (and in ``below`` fully above or below)."""
    edges = np.asarray(edges, float)
    m = len(edges) - 1
    y = snap.pos[:, 1]
    k = np.searchsorted(edges, y, side="right") - 1
    inside = (k >= 0) & (k < m)
    ki, mi, vi = k[inside], snap.mass[inside], snap.vel[inside]
    out = {"mass": np.bincount(ki, weights=mi, minlength=m),
           "mom": np.stack([np.bincount(ki, weights=mi * vi[:, a], minlength=m)
                            for a in range(2)], axis=1),
           "mvv": np.stack([np.stack([np.bincount(ki, weights=mi * vi[:, a] * vi[:, b],
                                                  minlength=m) for b in range(2)], axis=1)
                            for a in range(2)], axis=1)}
    share = np.clip((y[:, None] - edges[None, :-1]) / np.diff(edges)[None, :], 0.0, 1.0)
    out["below"] = snap.mass @ share
    if len(snap.c_force):
        y1 = snap.c_pos1[:, 1]
        g = slabs.segment_fractions(y1, y1 + snap.c_branch[:, 1], edges)        # (M, m)
        out["fl"] = -np.einsum("ck,ca,cb->kab", g, snap.c_force, snap.c_branch)
    else:
        out["fl"] = np.zeros((m, 2, 2))
    return out


def mean_sums(edges, packs, counts, length, slices):
    """:class:`CGSums` of summed frames ``packs`` {name: (P, m, ...)}, each pack the sum of
    ``counts`` (P,) frames, over a period ``length`` (d_s); blocks are the packs' ``slices``."""
    counts = np.asarray(counts, float)

    def mean(s):
        return {k: np.asarray(v[s], float).sum(axis=0) / (counts[s].sum() * length)
                for k, v in packs.items()}

    tot = mean(slice(0, len(counts)))
    per = [mean(s) for s in slices]
    return CGSums(edges=np.asarray(edges, float), **tot,
                  blocks={k: np.array([b[k] for b in per]) for k in SUMS})


def kernel_weights(edges, y, width):
    """(n, m) weights g_kj of a Gaussian kernel of standard deviation ``width`` (d_s) centred at
    each y_k, sampled at the slab centres, cut at :data:`CUT` widths and normalised (each row
    sums to 1, so each row is a kernel of unit integral made of the slabs)."""
    edges = np.asarray(edges, float)
    bin_ = float(np.min(np.diff(edges)))
    if not np.isfinite(width) or width < bin_:
        raise ValueError(f"the coarse-graining width must be at least the slab width {bin_:g} "
                         f"d_s, got {width!r}")
    c = 0.5 * (edges[1:] + edges[:-1])
    u = (c[None, :] - np.asarray(y, float)[:, None]) / width
    g = np.where(np.abs(u) <= CUT, np.exp(-0.5 * u ** 2), 0.0)
    s = g.sum(axis=1, keepdims=True)
    return np.divide(g, s, out=np.zeros_like(g), where=s > 0)


def clears_bed(y, width):
    """(n,) bool: whether the kernel of ``width`` (d_s) centred at each y lies wholly above the
    bed disks' centres (lib.physics.scene.BED_Y), where the balance P = g cos(theta) W is exact; a
    kernel that reaches them also sees part of the bed's support."""
    return np.asarray(y, float) - CUT * width - BIN / 2 >= BED_Y - 1e-12


def fields(sums, weights):
    """Fields on the kernels ``weights`` (:func:`kernel_weights`) from sums {name: (m, ...)}
    (per unit length): dict of rho (n,) rho, vx (n,) sqrt(g d_s) (NaN where rho = 0),
    sigma (n, 2, 2) and sigma_kin (n, 2, 2) rho g d_s, weight W (n,) rho d_s (module
    docstring). The slabs must be of one width."""
    w = weights / BIN
    rho = w @ sums["mass"]
    mom = w @ sums["mom"]
    mvv = np.einsum("kj,jab->kab", w, sums["mvv"])
    con = np.einsum("kj,jab->kab", w, sums["fl"])
    with np.errstate(invalid="ignore", divide="ignore"):
        v = np.where(rho[:, None] > 0, mom / rho[:, None], 0.0)
    kin = mvv - rho[:, None, None] * np.einsum("ka,kb->kab", v, v)
    return {"rho": rho, "vx": np.where(rho > 0, v[:, 0], np.nan), "sigma": con + kin,
            "sigma_kin": kin, "weight": weights @ sums["below"]}


def consistent(profiles, width):
    """``profiles`` (lib.physics.profiles.Profiles carrying ``cg`` sums) with velocity, stress and their
    blocks and errors from the kernel of standard deviation ``width`` (d_s) at the bin centres,
    and the weight of the centres above each bin (``weight``; blocks["weight"]). nu, nu_s, nu_l
    (the paper's solid fractions) are unchanged. Errors are block errors times
    ``profiles.err_factor``."""
    cg = profiles.cg
    if cg is None:
        raise ValueError("these profiles carry no coarse-graining sums (written before they "
                         "were recorded)")
    g = kernel_weights(cg.edges, profiles.y, width)
    names = ("mass", "mom", "mvv", "fl", "below")
    tot = fields({k: getattr(cg, k) for k in names}, g)
    blocks = dict(profiles.blocks or {})
    errs = {}
    if cg.blocks is not None:
        per = [fields({k: cg.blocks[k][i] for k in names}, g) for i in range(len(cg.blocks["mass"]))]
        for k in ("vx", "sigma", "weight"):
            blocks[k] = np.array([b[k] for b in per])
        if len(per) >= 2:
            errs = {k + "_err": stats.block_error([b[k] for b in per]) * profiles.err_factor
                    for k in ("vx", "sigma")}
    return dataclasses.replace(profiles, vx=tot["vx"], sigma=tot["sigma"],
                               sigma_kin=tot["sigma_kin"], weight=tot["weight"],
                               blocks=blocks or None, cg_width=float(width), **errs)
