"""Quantities derived from time-averaged profiles (paper, eqs. 1, 3, 4 and 6).

All inputs are per-bin arrays on the same bins (bins first); lengths in d_s, stresses in
rho g d_s, shear rates in 1/t0.

The flow's summary (:func:`flow_point`) follows the paper: I_D(y) = gamma_dot D d_s sqrt(rho/P)
(eq. 6) and mu*(y) = tau/P are averaged over the central part of the layer
(:func:`central_part`, the one home of that rule), where I_D is flat; H is the measured height
(:func:`flow_height`). Errors come from the same computation repeated on each averaging block
(``Profiles.blocks``) and block averaging.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from lib.physics import stats

#: The central part's margin, in d_s: the bins margin <= y <= H - margin are the central part
#: of a layer (:func:`central_part`). The paper keeps ``<I_D>`` over 5 <= y/d_s <= H - 5
#: (section 3, after eq. 6) because I_D diverges in the top layer, where P tends to 0, and
#: rises near the bed, where the grains are layered. Every ``margin`` default is this value.
CENTRAL_MARGIN = 5.0

__all__ = ["CENTRAL_MARGIN", "mean_diameter", "weight_above", "weight_load", "flow_height", "shear_rate", "pressure_shear",
           "inertial_number", "local_rheology", "FlowPoint", "central_part", "balance_bins", "flow_point",
           "block_points",
           "Collapse", "mono_inertial_at", "ratios_to_mono", "collapse", "Balance",
           "momentum_balance"]


def mean_diameter(nu_s, nu_l, dr):
    """Mass-average diameter over d_s, D(y) = (nu_s + Dr nu_l) / nu (paper, eq. 4).

    NaN where nu = 0.
    """
    nu_s = np.asarray(nu_s, float)
    nu_l = np.asarray(nu_l, float)
    nu = nu_s + nu_l
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(nu > 0, (nu_s + dr * nu_l) / nu, np.nan)


def weight_above(edges, nu, theta_deg):
    """Normal and shear load of the material above each bin centre, per unit area (eq. 3):

    (P, tau)(y) = rho g (cos theta, sin theta) * integral_y^inf nu(y') dy'

    with nu piecewise constant on the bins. edges (n+1,), nu (n,) -> two (n,) arrays.
    """
    w = np.diff(np.asarray(edges, float))
    mass = np.asarray(nu, float) * w
    above = np.cumsum(mass[::-1])[::-1] - mass / 2          # half of the own bin
    th = np.radians(theta_deg)
    return above * np.cos(th), above * np.sin(th)


def weight_load(profiles, theta_deg, block=None):
    """(P_w, tau_w)(y), the load of the material above each bin centre that P and tau balance
    in a steady uniform layer (eq. 3), two (n,) arrays in rho g d_s.

    With consistent fields (``profiles.weight``, lib.physics.cg) it is g (cos, sin) theta times the
    weight of the centres seen by the stresses' own kernel, which balances them exactly; for
    profiles recorded without it, :func:`weight_above` of nu (another coarse-graining than the
    branch stress: they agree only for grains small against the bins). ``block``: the same for
    one averaging block (``profiles.blocks``)."""
    if profiles.weight is not None:
        w = profiles.weight if block is None else profiles.blocks["weight"][block]
        th = np.radians(theta_deg)
        return np.asarray(w) * np.cos(th), np.asarray(w) * np.sin(th)
    nu = profiles.nu if block is None else profiles.blocks["nu"][block]
    return weight_above(profiles.edges, nu, theta_deg)


def flow_height(edges, nu):
    """Measured flow height and bulk solid fraction from a nu profile.

    nu_bulk is the mean nu over the bins whose centres lie in [H0/4, 3 H0/4], where
    H0 = 2 <y>_nu is the height of a uniform layer with the same centroid; then
    H = integral nu dy / nu_bulk (the height of a uniform layer at nu_bulk holding the same
    grains). Returns (H in d_s, nu_bulk).
    """
    edges = np.asarray(edges, float)
    nu = np.asarray(nu, float)
    y = 0.5 * (edges[1:] + edges[:-1])
    w = np.diff(edges)
    total = np.sum(nu * w)
    if total <= 0:
        return np.nan, np.nan
    h0 = 2 * np.sum(nu * w * y) / total
    core = (y >= h0 / 4) & (y <= 3 * h0 / 4)
    if not core.any():
        return np.nan, np.nan
    nu_bulk = float(np.sum(nu[core] * w[core]) / np.sum(w[core]))
    return float(total / nu_bulk), nu_bulk


def pressure_shear(sigma):
    """(P, tau) from the stress profile (n, 2, 2) (compressive positive, x down the slope).

    P = sigma_yy (eq. 3). The down-slope shear stress that the layer above exerts on the
    layer below is tau = -sigma_xy: with the compressive-positive sign convention the
    off-diagonal component of a down-slope shear is negative. Using the symmetric part,
    tau = -(sigma_xy + sigma_yx) / 2.
    """
    sigma = np.asarray(sigma, float)
    return sigma[:, 1, 1], -0.5 * (sigma[:, 0, 1] + sigma[:, 1, 0])


def shear_rate(y, vx):
    """Shear rate dv_x/dy on the bin centres (1/t0), by second-order finite differences
    (central inside, one-sided at the ends: numpy.gradient). y, vx : (n,) -> (n,)."""
    return np.gradient(np.asarray(vx, float), np.asarray(y, float), edge_order=2)


def inertial_number(gamma_dot, diameter, pressure):
    """I = gamma_dot d sqrt(rho / P) (eq. 1, rho = 1); with d = D(y) d_s this is I_D (eq. 6).

    NaN where P <= 0.
    """
    p = np.asarray(pressure, float)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(p > 0, np.asarray(gamma_dot) * np.asarray(diameter) / np.sqrt(np.abs(p)),
                        np.nan)


def local_rheology(y, nu_s, nu_l, vx, sigma, dr):
    """Local rheology profiles: dict of (n,) arrays D (eq. 4), gamma_dot, P, tau,
    mu = tau/P, I (eq. 1 with d = d_s) and I_D (eq. 6)."""
    d = mean_diameter(nu_s, nu_l, dr)
    d = np.where(np.isfinite(d), d, 1.0)
    gd = shear_rate(y, vx)
    p, tau = pressure_shear(sigma)
    with np.errstate(invalid="ignore", divide="ignore"):
        mu = np.where(p > 0, tau / p, np.nan)
    return {"D": d, "gamma_dot": gd, "P": p, "tau": tau, "mu": mu,
            "I": inertial_number(gd, 1.0, p), "I_D": inertial_number(gd, d, p)}


@dataclasses.dataclass(frozen=True)
class FlowPoint:
    """One flow's summary over its central part (values and block-averaging errors).

    H (d_s), nu_bulk; I_D, mu, I: means of I_D(y), mu*(y), I(y) over :func:`central_part`;
    D: mean of D(y) there; vx_surface: v_x at the highest central bin (sqrt(g d_s));
    n_central: bins averaged. ``*_err`` are NaN when the profiles carry no blocks.
    """

    H: float
    nu_bulk: float
    I_D: float
    I_D_err: float
    mu: float
    mu_err: float
    I: float
    I_err: float
    D: float
    D_err: float
    nu_bulk_err: float
    n_central: int


def central_part(profiles, margin=CENTRAL_MARGIN):
    """The central part of a layer, the one rule every script uses: margin <= y <= H - margin
    with margin = :data:`CENTRAL_MARGIN` = 5 d_s (paper).

    Returns (H, nu_bulk, mask): H (d_s) and nu_bulk from :func:`flow_height`, mask (n,) bool of
    the bins margin <= y <= H - margin; layers thinner than 4 margins
    (H < 20 d_s) keep their central half, H/4 <= y <= 3H/4. The mask is all False when there
    is no layer."""
    h, nu_bulk = flow_height(profiles.edges, profiles.nu)
    if np.isfinite(h):
        margin = min(margin, h / 4)
    y = profiles.y
    central = (y >= margin) & (y <= h - margin) if np.isfinite(h) else np.zeros(len(y), bool)
    return h, nu_bulk, central


def balance_bins(profiles, margin=CENTRAL_MARGIN):
    """(n,) bool: the bins of :func:`central_part` where eq. (3) is checked bin by bin. With
    consistent fields (``profiles.weight``), those whose kernel clears the bed disks' centres
    (lib.physics.cg.clears_bed: there the balance is exact; a kernel reaching the bed also sees part of
    its support); all central bins otherwise."""
    _, _, central = central_part(profiles, margin)
    if profiles.weight is None:
        return central
    from lib.physics.cg import clears_bed
    return central & clears_bed(profiles.y, profiles.cg_width)


def _central_means(y, central, dr, nu, nu_s, nu_l, vx, sigma):
    """{I_D, mu, I, D, nu}: means over the ``central`` bins where I_D(y) is defined (NaN if none)."""
    loc = local_rheology(y, nu_s, nu_l, vx, sigma, dr)
    c = central & np.isfinite(loc["I_D"])
    if not c.any():
        return dict(I_D=np.nan, mu=np.nan, I=np.nan, D=np.nan, nu=np.nan)
    return dict(I_D=np.mean(loc["I_D"][c]), mu=np.mean(loc["mu"][c]), I=np.mean(loc["I"][c]),
                D=np.mean(loc["D"][c]), nu=np.mean(nu[c]))


def block_points(profiles, dr, margin=CENTRAL_MARGIN):
    """The flow's summary block by block: {name: (n_blocks,) array} for I_D, mu, I, D and nu,
    each the mean over :func:`central_part` (of the whole window, so that every block averages
    the same bins) of one averaging block's profiles (``profiles.blocks``); None without
    blocks. Their spread is what :func:`flow_point`'s errors come from; their order is time's
    (a trend inside the window, such as a relaxation not quite over, shows in them)."""
    b = profiles.blocks
    if b is None or len(b["nu"]) == 0:
        return None
    _, _, central = central_part(profiles, margin)
    names = ("nu", "nu_s", "nu_l", "vx", "sigma")
    per = [_central_means(profiles.y, central, dr, *(b[k][i] for k in names))
           for i in range(len(b["nu"]))]
    return {k: np.array([q[k] for q in per], float) for k in per[0]}


def flow_point(profiles, dr, margin=CENTRAL_MARGIN) -> FlowPoint:
    """Summarise a ``Profiles`` (see the module docstring); ``margin`` in d_s (:data:`CENTRAL_MARGIN`).

    Errors are block errors of :func:`block_points` times ``profiles.err_factor``
    (lib.physics.errors.widen: blocks shorter than the flow's correlation time understate
    them). The central part is :func:`central_part`'s.
    """
    h, nu_bulk, central = central_part(profiles, margin)
    tot = _central_means(profiles.y, central, dr, profiles.nu, profiles.nu_s, profiles.nu_l,
                         profiles.vx, profiles.sigma)
    err = {k: np.nan for k in tot}
    per = block_points(profiles, dr, margin)
    if per is not None and len(per["nu"]) >= 2:
        err = {k: float(stats.block_error(v)) * profiles.err_factor for k, v in per.items()}
    return FlowPoint(H=h, nu_bulk=nu_bulk, I_D=float(tot["I_D"]), I_D_err=err["I_D"],
                     mu=float(tot["mu"]), mu_err=err["mu"], I=float(tot["I"]), I_err=err["I"],
                     D=float(tot["D"]), D_err=err["D"], nu_bulk_err=err["nu"],
                     n_central=int(central.sum()))


@dataclasses.dataclass(frozen=True)
class Collapse:
    """A mixture's central part against the quasi-monodisperse flow at the same slope (paper,
    Fig. 3a), bin by bin at equal pressure (same load above, whatever the two heights).

    I_D_ratio, I_ratio: means over the central bins of I_D(y) / I_mono(P(y)) and of
    I(y) / I_mono(P(y)); 1 means the profile collapses onto the quasi-monodisperse I.
    beta: exponent of the grain length d_s D^beta whose inertial number collapses best, from a
    least-squares line through log(I / I_mono) against log D (I d^beta = I_mono); the paper's
    I_D is beta = 1, the small grains' diameter beta = 0. D_lo, D_hi: the range of D(y) over
    the bins used; n: the bins. ``*_err``: block errors widened by the mixture's err_factor, the
    ratios' with the quasi-monodisperse mean's relative error added in quadrature; beta is NaN
    when D(y) spans less than 10 % (log D_hi/D_lo < 0.1), too little to fit a slope.
    """

    I_D_ratio: float
    I_D_ratio_err: float
    I_ratio: float
    I_ratio_err: float
    beta: float
    beta_err: float
    D_lo: float
    D_hi: float
    n: int


def mono_inertial_at(mono, pressure, margin=CENTRAL_MARGIN):
    """The quasi-monodisperse I(y) of Profiles ``mono`` over its central part, interpolated
    (linearly) at ``pressure`` (rho g d_s, any shape): NaN outside its central pressures."""
    _, _, central = central_part(mono, margin)
    lm = local_rheology(mono.y, mono.nu_s, mono.nu_l, mono.vx, mono.sigma, 1.0)
    ok = central & np.isfinite(lm["I"]) & (lm["P"] > 0)
    by_p = np.argsort(lm["P"][ok])
    return np.interp(pressure, lm["P"][ok][by_p], lm["I"][ok][by_p], left=np.nan, right=np.nan)


def _ratios_to_mono(y, central, nu_s, nu_l, vx, sigma, dr, mono, margin):
    loc = local_rheology(y, nu_s, nu_l, vx, sigma, dr)
    with np.errstate(invalid="ignore"):
        r_i = loc["I"] / mono_inertial_at(mono, loc["P"], margin)
        use = central & np.isfinite(r_i) & (r_i > 0)
    d = loc["D"][use]
    return d, r_i[use] * d, r_i[use]


def ratios_to_mono(profiles, dr, mono, margin=CENTRAL_MARGIN):
    """(D, I_D / I_mono, I / I_mono), (k,) arrays over the central bins that :func:`collapse`
    uses: the quasi-monodisperse I of ``mono`` taken at each bin's pressure
    (:func:`mono_inertial_at`); bins outside its pressures are left out."""
    _, _, central = central_part(profiles, margin)
    return _ratios_to_mono(profiles.y, central, profiles.nu_s, profiles.nu_l, profiles.vx,
                           profiles.sigma, dr, mono, margin)


def collapse(profiles, dr, mono, margin=CENTRAL_MARGIN) -> Collapse:
    """Compare ``profiles`` (a mixture of size ratio ``dr``) with ``mono`` (Profiles of the
    quasi-monodisperse flow at the same slope) over the mixture's central part
    (:func:`central_part`); the quasi-monodisperse I is interpolated in P over its own central
    part, bins outside its pressure range are left out. See :class:`Collapse`."""
    _, _, central = central_part(profiles, margin)

    def one(nu_s, nu_l, vx, sigma):
        d, r_id, r_i = _ratios_to_mono(profiles.y, central, nu_s, nu_l, vx, sigma, dr, mono,
                                       margin)
        if not len(d):
            return dict(I_D=np.nan, I=np.nan, beta=np.nan), d
        beta = np.nan
        if len(d) >= 3 and np.log(d.max() / d.min()) >= 0.1:
            beta = -np.polyfit(np.log(d), np.log(r_i), 1)[0]
        return dict(I_D=np.mean(r_id), I=np.mean(r_i), beta=beta), d

    tot, d = one(profiles.nu_s, profiles.nu_l, profiles.vx, profiles.sigma)
    err = {k: np.nan for k in tot}
    b = profiles.blocks
    if b is not None and len(b["nu"]) >= 2:
        per = [one(*(b[k][i] for k in ("nu_s", "nu_l", "vx", "sigma")))[0]
               for i in range(len(b["nu"]))]
        err = {k: float(stats.block_error([q[k] for q in per])) * profiles.err_factor
               for k in tot}
    mono_rel = flow_point(mono, 1.0, margin)
    rel = mono_rel.I_err / mono_rel.I if mono_rel.I > 0 else np.nan
    for k in ("I_D", "I"):
        err[k] = float(np.hypot(err[k], tot[k] * rel)) if np.isfinite(rel) else err[k]
    return Collapse(I_D_ratio=float(tot["I_D"]), I_D_ratio_err=err["I_D"],
                    I_ratio=float(tot["I"]), I_ratio_err=err["I"],
                    beta=float(tot["beta"]), beta_err=err["beta"],
                    D_lo=float(d.min()) if len(d) else np.nan,
                    D_hi=float(d.max()) if len(d) else np.nan, n=int(len(d)))


@dataclasses.dataclass(frozen=True)
class Balance:
    """Momentum balance of a steady uniform layer (eq. 3) over a set of bins, rho g d_s: the one
    reading of eq. (3) (claim iv, lib.physics.claims.weight_balance, and analysis/check_run.py
    take theirs from :func:`momentum_balance`).

    dP, dtau: means over the bins of P(y) - P_w(y) and tau(y) - tau_w(y), (P_w, tau_w) the
    weight of the material above (:func:`weight_load`); 0 in a steady uniform flow.
    dP_err, dtau_err: their block errors times ``profiles.err_factor`` (NaN without blocks).
    P_w, tau_w: the means of the weight over the same bins (the scale); n: the bins.
    rel: (n,) P(y) / P_w(y) - 1 on the bins, bed up; rel_max: the largest |rel| (claim iv);
    rel_err: (n,) the block error of P(y) - P_w(y) over P_w(y), likewise (NaN without blocks).
    mu, mu_err: sum tau / sum P over the bins, its block error likewise; tan_theta: what mu
    balances (eq. 3: tau / P = tan theta in a steady uniform layer).
    All NaN (rel empty) when there are no bins.
    """

    dP: float
    dP_err: float
    dtau: float
    dtau_err: float
    P_w: float
    tau_w: float
    n: int
    rel: np.ndarray
    rel_max: float
    rel_err: np.ndarray
    mu: float
    mu_err: float
    tan_theta: float


def momentum_balance(profiles, theta_deg, mask, sigma=None) -> Balance:
    """:class:`Balance` of ``profiles`` on a slope of ``theta_deg`` over the bins ``mask`` (n,)
    (the claims use :func:`balance_bins`).

    ``sigma`` (n, 2, 2), default ``profiles.sigma``, is the stress profile checked; each block's
    stress is shifted by ``sigma - profiles.sigma``, so that a part of the stress (the contact
    part alone, say) is judged with the errors of the whole.
    """
    mask = np.asarray(mask, bool)
    tan_theta = float(np.tan(np.radians(theta_deg)))
    if not mask.any():
        nan = float("nan")
        return Balance(dP=nan, dP_err=nan, dtau=nan, dtau_err=nan, P_w=nan, tau_w=nan, n=0,
                       rel=np.zeros(0), rel_max=nan, rel_err=np.zeros(0), mu=nan, mu_err=nan,
                       tan_theta=tan_theta)
    shift = 0.0 if sigma is None else np.asarray(sigma, float) - profiles.sigma

    def deviation(block, sig):
        p, tau = pressure_shear(sig)
        p_w, tau_w = weight_load(profiles, theta_deg, block)
        return np.concatenate([[np.mean((p - p_w)[mask]), np.mean((tau - tau_w)[mask]),
                                np.sum(tau[mask]) / np.sum(p[mask])], (p - p_w)[mask]])

    d_p, d_tau, mu = deviation(None, profiles.sigma + shift)[:3]
    err = np.full(3 + int(mask.sum()), np.nan)
    b = profiles.blocks
    if b is not None and len(b["nu"]) >= 2:
        per = [deviation(i, b["sigma"][i] + shift) for i in range(len(b["nu"]))]
        err = stats.block_error(per) * profiles.err_factor
    p, _ = pressure_shear(profiles.sigma + shift)
    p_w, tau_w = weight_load(profiles, theta_deg)
    rel = p[mask] / p_w[mask] - 1
    return Balance(dP=float(d_p), dP_err=float(err[0]), dtau=float(d_tau),
                   dtau_err=float(err[1]), P_w=float(np.mean(p_w[mask])),
                   tau_w=float(np.mean(tau_w[mask])), n=int(mask.sum()), rel=rel,
                   rel_max=float(np.max(np.abs(rel))), rel_err=err[3:] / p_w[mask],
                   mu=float(mu), mu_err=float(err[2]),
                   tan_theta=tan_theta)
