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

The same covariance predicts what averaging the points longer would give
(:func:`extended_errors`) and which averaging brings a law's errors to targets at the least
cost (:func:`extension_design`: a c-optimal design for a straight line).
"""
from __future__ import annotations

import dataclasses
import warnings

import numpy as np

from lib.physics import stats

__all__ = ["LineFit", "fit_friction_law", "line_covariance", "extended_errors",
           "extension_design", "window_errors", "offset"]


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


def _york(x, y, sx, sy, max_iter=100):
    """York's line through the (n,) points (x, y) with standard errors (sx, sy), sy > 0:
    (b, phi, w, xa, z, scale): w (n,) York's weights 1 / (sy^2 + b^2 sx^2) at the fitted b, xa
    (n,) the fitted points' x (York's adjusted abscissae), z (n,) the normalised residuals and
    scale the factor on the covariance, chi^2 / dof when it exceeds 1 (scatter larger than
    the stated errors), else 1 (also with no degree of freedom)."""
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
    z = (y - phi - b * x) * np.sqrt(w)
    dof = len(x) - 2
    scale = max(float(np.sum(z ** 2)) / dof, 1.0) if dof > 0 else 1.0
    return b, phi, w, xa, z, scale


def line_covariance(xa, w):
    """(2, 2) covariance of (phi, b) of the weighted least-squares line through abscissae
    ``xa`` (n,) with weights ``w`` (n,, 1 / variance of each point along mu): the inverse of
    the information matrix sum_i w_i (1, x_i)^T (1, x_i), in its centred closed form
    (var b = 1 / sum w (x - x_w)^2, var phi = 1 / sum w + x_w^2 var b, cov = -x_w var b,
    x_w the weighted mean: York et al. 2004, section III). The information is linear in w: an
    independent point added at x_i with variance v adds 1/v to w_i."""
    xa_m = np.sum(w * xa) / w.sum()
    var_b = 1.0 / np.sum(w * (xa - xa_m) ** 2)
    return np.array([[1.0 / w.sum() + xa_m ** 2 * var_b, -xa_m * var_b],
                     [-xa_m * var_b, var_b]])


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
    b, phi, w, xa, z, scale = _york(x, y, sx, sy, max_iter)
    chi2 = float(np.sum(z ** 2))
    dof = len(x) - 2
    if mu_err is None:                  # unweighted: errors from the scatter alone
        scale = chi2 / dof if dof > 0 else np.nan
    if serial:
        scale *= stats.serial_factor(z) ** 2
    cov = line_covariance(xa, w) * scale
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


def _design_inputs(i_d, i_err, mu, mu_err, t_avg, extra=None, cost=None):
    """The checked (n,) float arrays of an extension design; ValueError in one line."""
    arrays = {"i_d": i_d, "i_err": i_err, "mu": mu, "mu_err": mu_err, "t_avg": t_avg}
    if extra is not None:
        arrays["extra"] = extra
    if cost is not None:
        arrays["cost"] = cost
    a = {k: np.atleast_1d(np.asarray(v, float)) for k, v in arrays.items()}
    n = len(a["i_d"])
    for k, v in a.items():
        if v.shape != (n,):
            raise ValueError(f"extension design: {k} has shape {v.shape}, the points {(n,)}")
        if not np.all(np.isfinite(v)):
            raise ValueError(f"extension design: {k} has non-finite values: {v.tolist()}")
    if n < 2 or np.ptp(a["i_d"]) <= 0:
        raise ValueError(f"extension design: needs >= 2 points at distinct I_D, got "
                         f"{a['i_d'].tolist()}")
    for k, low in (("mu_err", 0.0), ("t_avg", 0.0), ("cost", 0.0)):
        if k in a and not np.all(a[k] > low):
            raise ValueError(f"extension design: {k} must be > 0, got {a[k].tolist()}")
    for k in ("i_err", "extra"):
        if k in a and not np.all(a[k] >= 0):
            raise ValueError(f"extension design: {k} must be >= 0, got {a[k].tolist()}")
    return a


def _extended_cov(xa, w, scale, gain):
    """(2, 2) covariance of (phi, b) with each point i joined by an independent point of the
    same flow averaged ``gain[i]`` times as long (variance / gain[i]): weights w (1 + gain)."""
    return scale * line_covariance(xa, w * (1.0 + gain))


def extended_errors(i_d, i_err, mu, mu_err, t_avg, extra):
    """(phi_err, b_err) that York's fit (:func:`fit_friction_law`, not serial) of the law's
    points is predicted to have once every point i has an extension averaged ``extra[i]`` t0
    (0: none): an independent point at the same I_D (the same steady flow) whose errors are
    the point's times sqrt(t_avg[i] / extra[i]), errors falling as 1 / sqrt(averaging time)
    (independent blocks once the window resolves the flow's correlation time). All (n,):
    ``i_d``, ``i_err``, ``mu``, ``mu_err`` the points as the fit takes them, ``t_avg`` their
    averaging times (t0). The line's weights and abscissae are the fit's (York's W_i and
    adjusted I_D at the fitted b) and its chi^2 / dof scale is kept: scatter beyond the stated
    errors is assumed to fall as they do (what the uniform factor assumes too). With
    ``extra`` 0 it returns the fit's own errors."""
    a = _design_inputs(i_d, i_err, mu, mu_err, t_avg, extra=extra)
    _, _, w, xa, _, scale = _york(a["i_d"], a["mu"], a["i_err"], a["mu_err"])
    cov = _extended_cov(xa, w, scale, a["extra"] / a["t_avg"])
    return float(np.sqrt(cov[0, 0])), float(np.sqrt(cov[1, 1]))


def extension_design(i_d, i_err, mu, mu_err, t_avg, cost, phi_target, b_target, shortest=0.0,
                     step=0.0):
    """(n,) extension averaging times dT_i >= 0 (t0) of a law's points that bring its
    predicted phi and b errors (:func:`extended_errors`) within ``phi_target`` and
    ``b_target`` at the least total cost sum_i cost[i] dT_i.

    Inputs (n,): ``i_d``, ``i_err``, ``mu``, ``mu_err`` the points as the fit takes them,
    ``t_avg`` their averaging times (t0), ``cost`` the cost of one t0 of each point's run
    (core-s per t0: the same within a mixture but for a different cell). ``shortest`` (scalar
    or (n,), t0): the shortest extension worth a job; dT_i is 0 (no job) or at least that;
    ``step`` (t0): every dT_i a whole multiple of it (rounded up, then each lowered by a step
    while the targets still hold). A law that meets the targets gets zeros.

    The design: in u_i = dT_i / t_avg[i] the information matrix of the line,
    M(u) = sum_i w_i (1 + u_i) (1, x_i)^T (1, x_i), is linear, and each target is a bound on
    c^T M(u)^-1 c (c = (1, 0) for phi, (0, 1) for b), a convex function of u (the matrix
    fractional function): a linear objective under two convex constraints, a two-functional
    c-optimal design for a straight line (Elfving 1952; Pukelsheim, Optimal Design of
    Experiments, ch. 2). Its solutions put the averaging where it constrains the short
    parameter: for b the ends of the I_D range, for phi the point nearest I_D = 0 and the far
    end (its lever); a point in the middle gets little or nothing. Solved by SLSQP
    (scipy.optimize) on the log of each variance against its target, analytic gradients
    (d var / d u_i = -w_i (M^-1 (1, x_i))_k^2), from a feasible start (the uniform factor,
    which is feasible: M scales with it); with ``shortest`` > 0 the choice of which points
    get a job is searched exactly over the subsets, the cheapest first by their least
    possible cost, each subset's optimum convex. Every returned design is checked feasible
    (scaled up if the solver stopped a hair outside).
    """
    from scipy import optimize

    a = _design_inputs(i_d, i_err, mu, mu_err, t_avg, cost=cost)
    n = len(a["i_d"])
    targets = np.array([phi_target, b_target], float)
    if not (np.all(np.isfinite(targets)) and np.all(targets > 0)):
        raise ValueError(f"extension design: targets must be > 0, got phi {phi_target!r}, "
                         f"b {b_target!r}")
    shortest = np.broadcast_to(np.asarray(shortest, float), (n,)).copy()
    step = float(step)
    if not (np.all(np.isfinite(shortest)) and np.all(shortest >= 0) and np.isfinite(step)
            and step >= 0):
        raise ValueError(f"extension design: shortest and step must be >= 0 t0, got "
                         f"{shortest.tolist()}, {step!r}")
    if n > 14:
        raise ValueError(f"extension design: {n} points, at most 14 for the exact search")
    if step > 0:
        shortest = step * np.ceil(shortest / step - 1e-9)
    _, _, w, xa, _, scale = _york(a["i_d"], a["mu"], a["i_err"], a["mu_err"])
    t, c = a["t_avg"], a["cost"] * a["t_avg"]     # u in units of each point's t_avg
    var_max = targets ** 2
    tol = 1e-9

    def variances(u):
        return np.diag(_extended_cov(xa, w, scale, u))

    def feasible(u):
        return bool(np.all(variances(u) <= var_max * (1 + tol)))

    def grow(u):
        """alpha * u with the least alpha >= 1 (bisection) that reaches the targets, or None."""
        if feasible(u):
            return u
        hi = 2.0
        while not feasible(u * hi):
            hi *= 2.0
            if hi > 1e12:
                return None
        lo = 1.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if feasible(u * mid) else (mid, hi)
        return u * hi

    zero = np.zeros(n)
    if feasible(zero):
        return zero
    lo_u = shortest / t

    def solve(on):
        """The cheapest feasible u with u_i >= lo_u on the points ``on`` (bool (n,)), 0
        elsewhere, or None if no u there reaches the targets."""
        idx = np.flatnonzero(on)
        base = np.zeros(n)
        base[idx] = np.maximum(lo_u[idx], 1.0)
        start = grow(base)
        if start is None:
            return None
        norm = float(c[idx] @ start[idx])

        def full(v):
            u = np.zeros(n)
            u[idx] = v
            return u

        def cons(v):
            return np.log(var_max) - np.log(variances(full(v)))

        def cons_jac(v):
            u = full(v)
            cov = _extended_cov(xa, w, scale, u)
            g = cov @ np.vstack([np.ones(n), xa])          # (2, n): M^-1 (1, x_i)
            dvar = -(g ** 2) * (w / scale)                  # d var_k / d u_i
            return -(dvar / np.diag(cov)[:, None])[:, idx]

        with warnings.catch_warnings():     # SLSQP clips its steps to the bounds: harmless
            warnings.simplefilter("ignore", RuntimeWarning)
            res = optimize.minimize(lambda v: float(c[idx] @ v) / norm, start[idx],
                                    jac=lambda v: c[idx] / norm, method="SLSQP",
                                    bounds=[(lo_u[i], None) for i in idx],
                                    constraints=[{"type": "ineq", "fun": cons, "jac": cons_jac}],
                                    options={"ftol": 1e-12, "maxiter": 500})
        best = start
        if np.all(np.isfinite(res.x)):
            u = grow(full(np.maximum(res.x, lo_u[idx])))
            if u is not None and c @ u < c @ best:
                best = u
        return best

    if np.any(shortest > 0):
        subsets = []
        for mask in range(1, 2 ** n):
            on = np.array([(mask >> i) & 1 for i in range(n)], bool)
            subsets.append((float(c[on] @ lo_u[on]), mask, on))
        subsets.sort(key=lambda s: (s[0], s[1]))
    else:
        subsets = [(0.0, 0, np.ones(n, bool))]
    best = None
    for bound, _, on in subsets:
        if best is not None and bound >= c @ best:
            break                                    # no cheaper subset is left
        u = solve(on)
        if u is not None and (best is None or c @ u < c @ best):
            best = u
    u = np.where(best > 1e-9 * best.max(), best, 0.0)     # the solver's dust: no job
    dt = grow(u) * t
    if step > 0:
        dt = step * np.ceil(dt / step - 1e-9)
        for i in np.argsort(-a["cost"]):              # the dearest point first
            while dt[i] > 0:
                trial = dt.copy()
                trial[i] -= step
                if 0 < trial[i] < shortest[i] or not feasible(trial / t):
                    break
                dt = trial
    return dt + 0.0
