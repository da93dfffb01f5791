"""The chute's geometry as numpy arrays: grain sizes, rough bed, initial deposit, periodic cell.

Lengths in d_s. The profile reference y = 0 is the top of a nominal (d = d_s) bed disk: all bed
disks have their centres on the line y = -1/2 (``BED_Y``), so bed tops lie within
+-poly/2 of y = 0. x is along the flow, periodic with length L.

Grain counts follow from the target height H at the flowing solid fraction nu = 0.8 (paper):
the large grains cover an area Sr * nu * H * L, the small ones (1 - Sr) * nu * H * L, and
<d^2> = d_mean^2 (1 + poly^2 / 3) for d = d_mean * U[1 - poly, 1 + poly].
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from lib.physics.params import NU_FLOW

__all__ = ["BED_Y", "Grains", "Bed", "Cell", "grain_counts", "draw_grains", "make_bed",
           "deposit", "graded_fraction", "graded_bands", "Start", "make_cell", "y_top_limit",
           "profile_edges", "PERTURBATION", "perturbed"]

#: y of the bed disks' centres (d_s); y = 0 is the top of a nominal bed disk.
BED_Y = -0.5


@dataclasses.dataclass(frozen=True)
class Grains:
    """d : (N,) diameters (d_s); large : (N,) bool; pos : (N, 2) centres (d_s) or None."""

    d: np.ndarray
    large: np.ndarray
    pos: np.ndarray | None = None


@dataclasses.dataclass(frozen=True)
class Bed:
    """x : (n,) centres along the flow (d_s), on y = BED_Y; d : (n,) diameters summing to L."""

    x: np.ndarray
    d: np.ndarray


@dataclasses.dataclass(frozen=True)
class Cell:
    """Periodic cell sizes (d_s). ``y_top_max`` is the highest a grain's top may reach before
    the free surface would meet the periodic image of the bed (checked while running)."""

    lx: float
    ly: float
    lz: float
    y_top_max: float


@dataclasses.dataclass(frozen=True)
class Start:
    """A flowing state to start from instead of a deposit (another run's final scene).

    grains : Grains with pos; vel : (N, 2) velocities (sqrt(g d_s)); omega : (N,) angular
    velocities (1/t0); bed : the bed it flowed on; ly : that run's cell height (d_s).
    """

    grains: Grains
    vel: np.ndarray
    omega: np.ndarray
    bed: Bed
    ly: float


#: relative size of the velocity perturbation of :func:`perturbed`: far above round-off
#: (1e-16) and far below anything measured; in a dense flow it grows by collisions to the size
#: of the velocity fluctuations within tens of t0, after which the copies share only their
#: slow modes (the large grains' positions), which they forget over the correlation time
PERTURBATION = 1e-6


def perturbed(start, k):
    """A copy of the Start ``start`` whose velocities and spins are multiplied by
    1 + PERTURBATION xi, xi independent standard normals from numpy's Generator seeded ``k``
    (k >= 1): the same grains at the same places, a trajectory of its own."""
    if not (isinstance(k, (int, np.integer)) and k >= 1):
        raise ValueError(f"perturbed: k must be a whole number >= 1, got {k!r}")
    rng = np.random.default_rng(int(k))
    vel = start.vel * (1.0 + PERTURBATION * rng.standard_normal(start.vel.shape))
    omega = start.omega * (1.0 + PERTURBATION * rng.standard_normal(start.omega.shape))
    return dataclasses.replace(start, vel=vel, omega=omega)


def _mean_square(poly):
    return 1.0 + poly ** 2 / 3.0


def grain_counts(dr, sr, h, length, poly):
    """(n_small, n_large) for a layer of height ``h`` at nu = 0.8 on a length ``length``."""
    area = NU_FLOW * h * length
    n_l = int(round(sr * area / (math.pi / 4 * dr ** 2 * _mean_square(poly))))
    n_s = int(round((1 - sr) * area / (math.pi / 4 * _mean_square(poly))))
    if n_s + n_l == 0:
        raise ValueError("no grains: increase H or L")
    return n_s, n_l


def draw_grains(p, rng):
    """Diameters of all grains, large ones first: d_s U[1-poly, 1+poly] and Dr times that."""
    n_s, n_l = grain_counts(p["Dr"], p["Sr"], p["H"], p["L"], p["poly"])
    lo, hi = 1 - p["poly"], 1 + p["poly"]
    d = np.concatenate([p["Dr"] * rng.uniform(lo, hi, n_l), rng.uniform(lo, hi, n_s)])
    large = np.concatenate([np.ones(n_l, bool), np.zeros(n_s, bool)])
    return Grains(d=d, large=large)


def make_bed(length, poly, rng):
    """One row of contiguous disks with the small grains' size distribution, rescaled so that
    their diameters sum to ``length`` exactly (the row tiles the period with every neighbour,
    including the last and the first, just touching)."""
    n = max(int(round(length)), 3)
    d = rng.uniform(1 - poly, 1 + poly, n)
    d *= length / d.sum()
    x = np.cumsum(d) - d / 2
    return Bed(x=x, d=d)


def deposit(grains, length, nu_init, rng, y0=0.2, batch=64, max_batches=50, layered=False,
            graded=False):
    """Random sequential deposit without overlap or velocity, at solid fraction ~``nu_init``.

    Grains are placed in their order (large first, which lets the small ones fill the gaps) at
    uniform random positions in a periodic strip [0, length) x [y0, y0 + h), with h chosen for
    ``nu_init``. A grain that finds no free spot after ``max_batches`` batches of ``batch``
    candidates makes its strip 5 % taller (so nu_init is a target, not a guarantee).

    ``layered=True`` gives the fully segregated start instead (the state the flow segregates
    towards, paper section 3): the small grains fill a strip [y0, y0 + h_s) first, and the large
    ones a strip of height h_l above the small grains' highest top (at least y0 + h_s), each
    strip's height set by its own area at ``nu_init``. The random mixed deposit (``layered=False``) draws the same numbers as before
    the option existed.

    ``graded=True`` gives a start between the two (:func:`graded_fraction`): the large grains'
    share of the area rises linearly with height, from 0 to 1 over the deposit's height, clipped
    to [0, 1] and offset so that its mean is the mixture's. The deposit is cut into bands about
    one largest diameter high; each species is dealt out to the bands bottom-up by its
    cumulative area along that profile, and the bands are filled bottom-up (centres inside the
    band, uniform). The steady segregated states measured at 17 deg (docs/study.md) lie within
    about 1 d_s of this profile's large-grain mass centre for Sr = 1/4 ... 3/4. Without large
    (or small) grains it is the random deposit.

    Returns (Grains with pos (N, 2) in d_s, achieved solid fraction of the whole deposit).
    """
    d = grains.d
    r = d / 2
    large = np.asarray(grains.large, bool)
    if layered and graded:
        raise ValueError("deposit: layered and graded are exclusive")
    graded = graded and large.any() and not large.all()     # a single species: random
    if graded:
        h_all = np.pi * np.sum(r ** 2) / (nu_init * length)
        n_bands = max(1, int(h_all // np.max(d)))
        band_of = graded_bands(d, large, n_bands)
        order = np.argsort(band_of, kind="stable")          # bottom-up, large first in a band
        lo = list(y0 + h_all / n_bands * np.arange(n_bands))
        h = [h_all / n_bands] * n_bands
    elif layered:
        h_s = np.pi * np.sum(r[~large] ** 2) / (nu_init * length)
        h_l = np.pi * np.sum(r[large] ** 2) / (nu_init * length)
        order = np.concatenate([np.flatnonzero(~large), np.flatnonzero(large)])
        band_of = large.astype(int)                         # 0: small strip, 1: large strip
        lo, h = [y0, y0 + h_s], [h_s, h_l]
    else:
        order = np.arange(len(d))
        band_of = np.zeros(len(d), int)
        lo, h = [y0], [np.pi * np.sum(r ** 2) / (nu_init * length)]
    pos = np.empty((len(d), 2))
    for k, i in enumerate(order):
        done = order[:k]                                    # already placed
        band = band_of[i]
        if layered and band == 1 and k > 0 and not band_of[order[k - 1]]:
            lo[1] = max(lo[1], float(np.max(pos[done, 1] + r[done])))   # on the small strip's top
        placed = False
        while not placed:
            for _ in range(max_batches):
                if graded:                  # the centre in the band (bands ~ one d_max high)
                    y_lo = max(lo[band], y0 + r[i])
                    y_hi = max(lo[band] + h[band], y_lo)
                else:                       # the whole grain inside its strip
                    y_lo = lo[band] + r[i]
                    y_hi = max(lo[band] + h[band] - r[i], y_lo)
                cand = np.column_stack([rng.uniform(0, length, batch),
                                        rng.uniform(y_lo, y_hi, batch)])
                if k == 0:
                    pos[i] = cand[0]
                    placed = True
                    break
                dx = cand[:, None, 0] - pos[None, done, 0]
                dx -= length * np.round(dx / length)          # minimum image along x
                dy = cand[:, None, 1] - pos[None, done, 1]
                ok = np.all(dx ** 2 + dy ** 2 >= (r[i] + r[None, done] + 1e-6) ** 2, axis=1)
                if ok.any():
                    pos[i] = cand[np.argmax(ok)]
                    placed = True
                    break
            else:
                h[band] *= 1.05
    top = np.max(pos[:, 1] + r)
    nu = np.pi * np.sum(r ** 2) / (length * (top - y0))
    return dataclasses.replace(grains, pos=pos), float(nu)


def graded_fraction(zeta, s):
    """Large grains' share of the area at relative height ``zeta`` (0 bottom, 1 top) in the
    graded start: clip(zeta + c, 0, 1), a line of slope 1 whose mean over [0, 1] is ``s``, the
    large grains' share of the whole area (c = sqrt(2 s) - 1 for s <= 1/2, else
    1 - sqrt(2 (1 - s)): the areas of the clipped triangles)."""
    c = np.sqrt(2 * s) - 1 if s <= 0.5 else 1 - np.sqrt(2 * (1 - s))
    return np.clip(np.asarray(zeta, float) + c, 0.0, 1.0)


def graded_bands(d, large, n_bands, n_grid=2001):
    """Band index (0 = bottom) of every grain of diameters ``d`` (N,) in the graded start.

    Each species is dealt out bottom-up in its given order: a grain goes to the band holding
    the midpoint of its slice of the species' cumulative area, the cumulative area following
    graded_fraction (large) or 1 - graded_fraction (small) over the height. -> (N,) int.
    """
    area = d ** 2
    s = area[large].sum() / area.sum()
    zeta = np.linspace(0.0, 1.0, n_grid)
    f_l = graded_fraction(zeta, s)
    band = np.empty(len(d), int)
    for sel, f in ((large, f_l), (~large, 1.0 - f_l)):
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(zeta))])
        a = area[sel]
        mid = (np.cumsum(a) - a / 2) / a.sum() * cum[-1]
        z = np.interp(mid, cum, zeta)                  # cum is non-decreasing
        band[sel] = np.minimum((z * n_bands).astype(int), n_bands - 1)
    return band

def make_cell(length, grains, verlet_dist):
    """Periodic cell for a deposit: x = length; y tall enough that the free surface never meets
    the bed's periodic image; z thick enough that every bounding box (diameter + 2 verletDist)
    is under half the cell and no grain touches its own image.

    The deposit's top, plus as much again for dilation and saltation, plus ten of the largest
    diameters, must stay below the image of the bed (at BED_Y + ly minus a bed radius).
    """
    d_max = float(np.max(grains.d))
    top = float(np.max(grains.pos[:, 1] + grains.d / 2))
    ly = 2 * (top - BED_Y) + 10 * d_max
    lz = 2 * (d_max + 2 * verlet_dist) + 1.0
    return Cell(lx=float(length), ly=ly, lz=lz, y_top_max=y_top_limit(ly))


def y_top_limit(ly):
    """Highest grain top allowed in a cell of height ``ly``: below the lowest point of the bed's
    periodic image (bed centres at BED_Y + ly, radii at most 0.75 d_s for poly < 0.5)."""
    return BED_Y + ly - 1.0


def profile_edges(p):
    """Bin edges of the profiles, from y = 0 up to 1.5 H plus two large diameters (room for a
    dilated layer and its saltating surface), in steps of binWidth (d_s)."""
    n_bins = int(np.ceil((1.5 * p["H"] + 2 * p["Dr"] * (1 + p["poly"])) / p["binWidth"]))
    return np.arange(n_bins + 1) * p["binWidth"]


def bed_dips(bed, d=1.0):
    """Heights (d_s) above the bed's centre line at which a disk of diameter ``d`` rests in
    each of the bed's n gaps, between neighbours i and i+1 (periodic), (n,) array.

    Neighbouring bed disks touch (make_bed), so the resting disk's centre is the apex of a
    triangle with sides r_i + r, r_{i+1} + r and r_i + r_{i+1} (r = d/2); its height over the
    base follows from Heron's formula. Their spread measures the bed's roughness as a grain
    of size d sees it: a bed of equal disks d_b has a single height, sqrt(3)/2 (d_b + d)/2 when
    d = d_b.
    """
    r1 = np.asarray(bed.d, float) / 2
    r2 = np.roll(r1, -1)
    r = d / 2
    a, b, c = r1 + r, r2 + r, r1 + r2
    s = (a + b + c) / 2
    area = np.sqrt(np.maximum(s * (s - a) * (s - b) * (s - c), 0.0))
    return 2 * area / c
