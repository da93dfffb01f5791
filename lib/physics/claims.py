"""The paper's claims about a steady bidisperse flow, measured on one run's profiles.

Each function takes a ``lib.physics.profiles.Profiles`` of a steady flow (and the mixture's D_r, the
slope) and returns plain numbers; ``docs/study.md``'s claims table is built from them
(analysis/paper_figures.py). Paper: Rognon et al., Phys. Fluids 19, 058101 (2007), section 4.

Layers (claim i): the large grains' share c(y) = nu_l/nu of the solid; a bin is in the
small-grain layer when c < :data:`PURE`, in the large-grain layer when c > 1 - PURE, mixed
otherwise. Only bins of the dense layer (nu >= nu_bulk / 2) count.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from lib.physics import rheology

__all__ = ["PURE", "Layers", "layers", "weight_balance", "shear_ratio", "basal_shear",
           "law_difference", "b_trend"]

#: share of the other species below which a bin counts as one species' layer
PURE = 0.2


@dataclasses.dataclass(frozen=True)
class Layers:
    """c_bed, c_top: large grains' share c = nu_l/nu of the lowest and highest dense bins;
    small, mixed, large: thickness of each layer (d_s); D_bed, D_top: D(y) (eq. 4) there;
    three_layers: the paper's order from the bed up (small, mixed, large), each present."""

    c_bed: float
    c_top: float
    small: float
    mixed: float
    large: float
    D_bed: float
    D_top: float
    three_layers: bool


def _dense(pr):
    h, nu_bulk = rheology.flow_height(pr.edges, pr.nu)
    return (pr.nu >= 0.5 * nu_bulk) if np.isfinite(nu_bulk) else np.zeros(len(pr.y), bool)


def layers(pr, dr) -> Layers:
    """Claim (i), three layers, and claim (ii), D rising from 1 at the bed to D_r at the top."""
    dense = _dense(pr)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.where(pr.nu > 0, pr.nu_l / pr.nu, np.nan)
    w = np.diff(pr.edges)
    cd, wd = c[dense], w[dense]
    d = rheology.mean_diameter(pr.nu_s, pr.nu_l, dr)[dense]
    if not len(cd):
        nan = float("nan")
        return Layers(nan, nan, nan, nan, nan, nan, nan, False)
    kind = np.where(cd < PURE, 0, np.where(cd > 1 - PURE, 2, 1))
    thick = [float(wd[kind == k].sum()) for k in (0, 1, 2)]
    ordered = bool(np.all(np.diff(kind) >= 0)) or _mostly_ordered(kind)
    return Layers(c_bed=float(cd[0]), c_top=float(cd[-1]), small=thick[0], mixed=thick[1],
                  large=thick[2], D_bed=float(d[0]), D_top=float(d[-1]),
                  three_layers=bool(ordered and all(t > 0 for t in thick)))


def _mostly_ordered(kind):
    """Order small < mixed < large from the bed up, allowing single stray bins (the bins are
    one d_s, a large grain spans D_r of them)."""
    first = {k: np.flatnonzero(kind == k) for k in (0, 1, 2)}
    if any(len(v) == 0 for v in first.values()):
        return False
    return np.median(first[0]) < np.median(first[1]) < np.median(first[2])


def weight_balance(pr, theta_deg, margin=rheology.CENTRAL_MARGIN):
    """Claim (iv), eq. (3): (largest |P/P_weight - 1| over the central part
    (lib.physics.rheology.balance_bins), sum tau / sum P there, tan theta), read from
    lib.physics.rheology.momentum_balance, the one reading of eq. (3). P_weight is
    lib.physics.rheology.weight_load's: the weight of the centres on the stresses' own kernel
    (consistent fields), or rho g cos(theta) times the integral of nu above (results recorded
    without them)."""
    b = rheology.momentum_balance(pr, theta_deg, rheology.balance_bins(pr, margin))
    return b.rel_max, b.mu, b.tan_theta


def shear_ratio(pr, dr, margin=rheology.CENTRAL_MARGIN):
    """Claim (v): (the ratio of gamma_dot / sqrt(P) in the small-grain layer to that in the
    large-grain layer, the ratio of their mean D), central part only. Bagnold scaling
    gamma_dot d / sqrt(P) = const (I_D collapsing, eq. 6) makes the two equal, and both D_r
    for pure layers; NaN if either layer has no central bin."""
    _, _, central = rheology.central_part(pr, margin)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.where(pr.nu > 0, pr.nu_l / pr.nu, np.nan)
    p, _ = rheology.pressure_shear(pr.sigma)
    gd = rheology.shear_rate(pr.y, pr.vx)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = gd / np.sqrt(np.where(p > 0, p, np.nan))
    small, large = central & (c < PURE), central & (c > 1 - PURE)
    if not small.any() or not large.any():
        return float("nan"), float("nan")
    d = rheology.mean_diameter(pr.nu_s, pr.nu_l, dr)
    return (float(np.nanmean(s[small]) / np.nanmean(s[large])),
            float(np.mean(d[large]) / np.mean(d[small])))


def basal_shear(pr, margin=rheology.CENTRAL_MARGIN, base=3.0):
    """Claim (vi): the mean shear rate in the lowest ``base`` d_s over that of the central
    part: about 1.3 for a 30 d_s Bagnold layer (gamma_dot ~ sqrt(P)); the paper reports a
    strong rise near the bed, a sliding layer, for S_r >= 3/4 and D_r >= 4."""
    _, _, central = rheology.central_part(pr, margin)
    gd = rheology.shear_rate(pr.y, pr.vx)
    low = (pr.y < base) & (pr.y > 0)
    if not central.any() or not low.any():
        return float("nan")
    return float(np.mean(gd[low]) / np.mean(gd[central]))


def law_difference(fit, ref):
    """(z_phi, z_b): how many combined standard errors a mixture's law (eq. 7) lies from the
    reference law (the quasi-monodisperse one, eq. 2). ``fit``, ``ref``: mappings with phi,
    phi_err, b, b_err (lib.physics.lawfit.LineFit fields)."""
    return tuple(float((fit[q] - ref[q]) / np.hypot(fit[q + "_err"], ref[q + "_err"]))
                 for q in ("phi", "b"))


def b_trend(fits):
    """Claim (viii), second half: the weighted least-squares plane b = c0 + c_Dr D_r + c_Sr S_r
    through the mixtures' b. ``fits``: [{Dr, Sr, b, b_err}] (at least 4 mixtures, spanning two
    D_r and two S_r). Returns ((c_Dr, err), (c_Sr, err)), errors scaled by sqrt(chi2/dof)
    when above 1, or None when the fits cannot determine the plane."""
    if len(fits) < 4:
        return None
    dr = np.array([f["Dr"] for f in fits], float)
    sr = np.array([f["Sr"] for f in fits], float)
    if len(np.unique(dr)) < 2 or len(np.unique(sr)) < 2:
        return None
    b = np.array([f["b"] for f in fits], float)
    w = 1.0 / np.array([f["b_err"] for f in fits], float) ** 2
    a = np.column_stack([np.ones_like(dr), dr, sr])
    cov = np.linalg.inv(a.T @ (w[:, None] * a))
    coef = cov @ (a.T @ (w * b))
    dof = len(b) - 3
    if dof > 0:
        chi2 = float(np.sum(w * (b - a @ coef) ** 2))
        cov = cov * max(chi2 / dof, 1.0)
    err = np.sqrt(np.diag(cov))
    return (float(coef[1]), float(err[1])), (float(coef[2]), float(err[2]))
