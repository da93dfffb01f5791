"""Is the friction law local? One law mu* = phi + b I_D per mixture (paper, eq. 7) for steady
flows of every height H, against one law per height.

The paper measures its law on layers of 10 <= H/d_s <= 50 and calls it local: the same phi and b
whatever H. A law per height has 2 (n_H - 1) more parameters than one law for all heights; if
the law is local, the drop in chi^2 they buy is chi^2-distributed with that many degrees of
freedom (the likelihood-ratio test of nested linear fits with known errors). A height measured
at one slope only has no line of its own: its point is judged by its distance, in standard
errors, from the law of the other heights.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy import stats as sps

from lib.physics import lawfit

__all__ = ["Point", "Law", "Locality", "SIGNIFICANCE", "fit", "implied_b", "locality", "large_layers"]

#: probability below which the common law is rejected
SIGNIFICANCE = 0.05


@dataclasses.dataclass(frozen=True)
class Point:
    """One steady flow's summary: mixture key (Dr, Sr), target height H (d_s), slope theta
    (deg), <I_D> and <mu*> over the central part with their errors, and ``consistent``: its
    stresses balance the weight of the centres (lib.physics.cg), else the mixed fields."""

    key: tuple
    H: float
    theta: float
    I_D: float
    I_D_err: float
    mu: float
    mu_err: float
    consistent: bool = True


@dataclasses.dataclass(frozen=True)
class Law:
    """A line through points: lib.physics.lawfit.LineFit's phi, b, errors, chi^2 (unscaled), dof, n."""

    phi: float
    phi_err: float
    b: float
    b_err: float
    chi2: float
    dof: int
    n: int


@dataclasses.dataclass(frozen=True)
class Locality:
    """One mixture: ``one``, its law over all heights; ``per``, {H: Law} for heights with at
    least two slopes; ``alone``, {H: z} for heights with one point (its distance in standard
    errors from the law of the other heights, which it does not pull); ``p``, the probability that a local law leaves the chi^2 drop of the
    per-height laws (NaN when fewer than two heights have a line); ``local``: not rejected at
    :data:`SIGNIFICANCE` (and no single point beyond 3 sigma), None when it cannot be tested;
    ``implied_b``, {H: (b, err)} for the heights with one point: the b their point gives with
    the phi of the other heights (:func:`implied_b`)."""

    key: tuple
    heights: tuple
    one: Law | None
    per: dict
    alone: dict
    p: float
    local: bool | None
    implied_b: dict = dataclasses.field(default_factory=dict)


def fit(points) -> Law | None:
    """The law (eq. 7) through ``points`` (York fit with errors in I_D and mu*,
    lib.physics.lawfit), None for fewer than two slopes. chi^2 is the fit's own, before any scaling."""
    if len({round(p.theta, 6) for p in points}) < 2:
        return None
    f = lawfit.fit_friction_law([p.I_D for p in points], [p.mu for p in points],
                                  [p.mu_err for p in points], [p.I_D_err for p in points])
    return Law(phi=f.phi, phi_err=f.phi_err, b=f.b, b_err=f.b_err, chi2=f.chi2, dof=f.dof, n=f.n)


def _z(point, law):
    """Distance of ``point`` from ``law`` in standard errors (both coordinates' errors)."""
    r = point.mu - law.phi - law.b * point.I_D
    return float(r / math.hypot(point.mu_err, law.b * point.I_D_err))


def implied_b(point, law):
    """(b, err): the slope of eq. (7) through ``point`` with ``law``'s phi, b = (mu* - phi)/I_D,
    errors of mu*, phi and I_D propagated (phi and b's anticorrelation ignored: phi held)."""
    b = (point.mu - law.phi) / point.I_D
    err = math.sqrt((point.mu_err ** 2 + law.phi_err ** 2) / point.I_D ** 2
                    + (b / point.I_D) ** 2 * point.I_D_err ** 2)
    return float(b), float(err)


def locality(points) -> list:
    """:class:`Locality` of each mixture among ``points`` (:class:`Point`), sorted by key."""
    out = []
    for key in sorted({p.key for p in points}):
        mine = [p for p in points if p.key == key]
        heights = tuple(sorted({p.H for p in mine}))
        one = fit(mine)
        per, alone, implied = {}, {}, {}
        for h in heights:
            at = [p for p in mine if p.H == h]
            law = fit(at)
            if law is not None:
                per[h] = law
                continue
            others = fit([p for p in mine if p.H != h])     # the law it is to be judged by
            if others is not None:
                alone[h] = _z(at[0], others) if len(at) == 1 else float("nan")
                implied[h] = implied_b(at[0], others) if len(at) == 1 else (math.nan, math.nan)
        p, local = float("nan"), None
        if one is not None and len(per) >= 2:
            drop = one.chi2 - sum(law.chi2 for law in per.values())
            extra = 2 * (len(per) - 1)
            p = float(sps.chi2.sf(max(drop, 0.0), extra))
        if one is not None and (math.isfinite(p) or alone):
            local = bool((not math.isfinite(p) or p >= SIGNIFICANCE)
                         and all(abs(z) <= 3 for z in alone.values() if math.isfinite(z)))
        out.append(Locality(key=key, heights=heights, one=one, per=per, alone=alone, p=p,
                            local=local, implied_b=implied))
    return out


def large_layers(H, sr, dr):
    """Number of layers of large grains in a layer of height H (d_s): H S_r / D_r."""
    return float(H) * float(sr) / float(dr) if float(dr) > 0 else float("nan")
