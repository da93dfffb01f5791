"""Exact sharing of disks and contact branches between horizontal slabs.

A profile bin is the slab edges[k] <= y < edges[k+1] across the whole periodic length. A disk
contributes to a slab the exact area of their intersection (a large grain spans several bins),
and a contact's branch vector contributes to a slab the fraction of its length inside it (the
classical coarse-graining of the contact stress, e.g. Goldhirsch 2010 with a slab kernel).
"""
from __future__ import annotations

import numpy as np

__all__ = ["area_below", "slab_areas", "segment_fractions"]


def area_below(yc, r, y):
    """Area of each disk below the horizontal line(s) ``y``.

    With s = (y - yc)/r clipped to [-1, 1]: A = r^2 (arcsin s + s sqrt(1 - s^2) + pi/2), the
    circular-segment area (0 at s = -1, pi r^2 at s = 1). Shapes broadcast; d_s^2.
    """
    s = np.clip((y - yc) / r, -1.0, 1.0)
    return r ** 2 * (np.arcsin(s) + s * np.sqrt(1.0 - s ** 2) + np.pi / 2)


def slab_areas(yc, r, edges):
    """Exact area of each disk inside each slab.

    Parameters
    ----------
    yc : (N,) float, d_s              disk centres
    r : (N,) float, d_s               radii
    edges : (n_bins + 1,) float, d_s  increasing slab boundaries

    Returns
    -------
    (N, n_bins) float, d_s^2          rows sum to pi r^2 for disks inside [edges[0], edges[-1]]
    """
    yc = np.asarray(yc, float)[:, None]
    r = np.asarray(r, float)[:, None]
    below = area_below(yc, r, np.asarray(edges, float)[None, :])
    return np.diff(below, axis=1)


def segment_fractions(y1, y2, edges):
    """Fraction of each segment [y1, y2] (in y) lying inside each slab.

    A horizontal segment (y1 == y2) counts fully in the slab that contains it. Parts outside
    [edges[0], edges[-1]] are dropped, so rows sum to the fraction inside the binned range.

    y1, y2 : (M,) float, d_s; edges : (n_bins + 1,) float, d_s -> (M, n_bins) float
    """
    y1 = np.asarray(y1, float)
    y2 = np.asarray(y2, float)
    edges = np.asarray(edges, float)
    lo = np.minimum(y1, y2)[:, None]
    hi = np.maximum(y1, y2)[:, None]
    length = hi - lo
    inside = np.clip(np.minimum(hi, edges[None, 1:]) - np.maximum(lo, edges[None, :-1]), 0.0, None)
    flat = length[:, 0] <= 1e-12 * (1 + np.abs(lo[:, 0]))
    out = np.divide(inside, length, out=np.zeros_like(inside), where=~flat[:, None])
    if flat.any():
        k = np.searchsorted(edges, lo[flat, 0], side="right") - 1
        ok = (k >= 0) & (k < len(edges) - 1)
        rows = np.flatnonzero(flat)[ok]
        out[rows] = 0.0
        out[rows, k[ok]] = 1.0
    return out
