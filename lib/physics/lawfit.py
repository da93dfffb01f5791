"""Fitting the friction law mu* = phi + b I_D (paper, eq. 7; eq. 2 for quasi-monodisperse flows).

Straight-line fit with errors in both coordinates: the least-squares line of York et al.
(Am. J. Phys. 72, 367, 2004: the iteration for b and the standard errors of their section III),
which minimises sum (y - phi - b x)^2 / (s_mu^2 + b^2 s_I^2) exactly. It matters for ramp
windows: a window's I_D scatters about the ramp's trend by a third of the whole range for
D_r = 8, and a line fitted to mu* as if I_D were exact is flattened by that scatter
(regression dilution: the slope shrinks by var(I_D true) / var(I_D measured)). Parameter errors
are York's, scaled by sqrt(chi^2 / dof) when chi^2 / dof > 1 (scatter larger than the stated
errors), and for points in time order (ramp windows, ``serial``) widened for the correlation
of successive windows. A ramp window's own errors understate its scatter about the ramp's
trend (by about 3 in I_D, 1.5 in mu*: the window's blocks are shorter than the flow's
correlation time): :func:`window_errors` scales them to that scatter before the fit.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from lib.physics import stats

__all__ = ["LineFit", "fit_friction_law", "window_errors", "offset"]


@dataclasses.dataclass(frozen=True)
class LineFit:
    """phi, b and their standard errors, their covariance, chi^2 and degrees of freedom."""

    phi: float
    b: float
    phi_err: float
    b_err: float
    cov: float
    chi2: float
    dof: int
    n: int


def fit_friction_law(i_d, mu, mu_err=None, i_err=None, serial=False, max_iter=100):
    """Fit mu = phi + b I_D to (n,) arrays with standard errors ``mu_err`` (None: equal
    weights, errors from the scatter) and ``i_err`` (None: I_D exact), York et al. (2004).

    ``serial``: the points are successive windows of one record (a ramp), whose noise is
    correlated from one to the next: phi_err and b_err are widened by lib.physics.stats.serial_factor
    of the normalised residuals in point order. Points with non-finite values are dropped; at
    least two must remain.
    """
    x = np.asarray(i_d, float)
    y = np.asarray(mu, float)
    sy = np.ones_like(y) if mu_err is None else np.asarray(mu_err, float)
    sx = np.zeros_like(x) if i_err is None else np.asarray(i_err, float)
    ok = np.isfinite(x) & np.isfinite(y) & np.isfinite(sy) & np.isfinite(sx) & (sy > 0)
    x, y, sy, sx = x[ok], y[ok], sy[ok], sx[ok]
    if len(x) < 2:
        raise ValueError(f"need at least two finite points to fit, got {len(x)}")
    vx, vy = sx ** 2, sy ** 2
    b = np.polyfit(x, y, 1)[0]

    def centre(b):
        w = 1.0 / (vy + b * b * vx)                       # York's W_i (uncorrelated errors)
        xm, ym = np.sum(w * x) / w.sum(), np.sum(w * y) / w.sum()
        u, v = x - xm, y - ym
        beta = w * (u * vy + b * v * vx)                  # York's beta_i
        return w, xm, ym, u, v, beta

    for _ in range(max_iter):
        w, xm, ym, u, v, beta = centre(b)
        b_new = np.sum(w * beta * v) / np.sum(w * beta * u)
        done = abs(b_new - b) <= 1e-12 * max(1.0, abs(b))
        b = b_new
        if done:
            break
    w, xm, ym, u, v, beta = centre(b)
    phi = ym - b * xm
    xa = xm + beta                                        # the fitted points' I_D
    xa_m = np.sum(w * xa) / w.sum()
    var_b = 1.0 / np.sum(w * (xa - xa_m) ** 2)
    cov = np.array([[1.0 / w.sum() + xa_m ** 2 * var_b, -xa_m * var_b], [-xa_m * var_b, var_b]])
    z = (y - phi - b * x) * np.sqrt(w)
    chi2 = float(np.sum(z ** 2))
    dof = len(x) - 2
    scale = max(chi2 / dof, 1.0) if dof > 0 else 1.0
    if mu_err is None:                  # unweighted: errors from the scatter alone
        scale = chi2 / dof if dof > 0 else np.nan
    if serial:
        scale *= stats.serial_factor(z) ** 2
    cov = cov * scale
    return LineFit(phi=float(phi), b=float(b), phi_err=float(np.sqrt(cov[0, 0])),
                   b_err=float(np.sqrt(cov[1, 1])), cov=float(cov[0, 1]), chi2=chi2, dof=dof,
                   n=len(x))


def window_errors(theta, value, err, degree=2):
    """A ramp's window errors of ``value`` scaled to the windows' scatter: (n,) -> (n,).

    The windows scatter about a smooth trend in the slope ``theta`` (deg; a polynomial of
    ``degree`` fitted with weights 1/err) by more than their stated errors ``err`` say; the
    factor is the rms of the normalised residuals (n - degree - 1 degrees of freedom), so the
    errors keep their relative sizes and come to the scatter the windows show. Windows with
    a non-finite value or error keep theirs.
    """
    theta, value, err = (np.asarray(a, float) for a in (theta, value, err))
    ok = np.isfinite(theta) & np.isfinite(value) & np.isfinite(err) & (err > 0)
    if ok.sum() <= degree + 2:
        raise ValueError(f"need more than {degree + 2} finite windows to measure their scatter, "
                         f"got {int(ok.sum())}")
    coef = np.polyfit(theta[ok], value[ok], degree, w=1.0 / err[ok])
    z = (value[ok] - np.polyval(coef, theta[ok])) / err[ok]
    k = np.sqrt(np.sum(z ** 2) / (ok.sum() - degree - 1))
    return np.where(ok, err * k, err)


def offset(mu, mu_err, i_d, i_err, fit):
    """How far a point (I_D, mu*) lies above the line ``fit`` (a LineFit or a mapping with
    phi, b, phi_err, b_err, cov): mu* - (phi + b I_D) and its standard error, from the point's
    errors and the fit's covariance (the law is known better inside its data than phi_err
    suggests: phi and b are anticorrelated)."""
    get = fit.get if isinstance(fit, dict) else lambda k: getattr(fit, k)
    phi, b = get("phi"), get("b")
    var_law = get("phi_err") ** 2 + i_d ** 2 * get("b_err") ** 2 + 2 * i_d * get("cov")
    err = np.sqrt(mu_err ** 2 + (b * i_err) ** 2 + max(var_law, 0.0))
    return float(mu - (phi + b * i_d)), float(err)

