"""Normal contact of two disks: the linear spring-dashpot of the paper, as YADE integrates it.

The normal force on a contact of overlap delta and approach velocity u is (paper, section 2)

    N = kn * delta + cn * u,

and YADE's ``Law2_ScGeom_ViscElPhys_Basic`` sets N = 0 whenever it would be attractive. The paper's
damping, calibrated for a small-small collision of reduced mass m/2 without that cut-off,

    zeta = sqrt(2 m kn) * (-ln e) / sqrt(pi^2 + ln^2 e)                    (paper, section 2)

then gives a restitution well above e (about 0.25 for e = 0.1), because the cut-off ends the
contact early. Here cn is instead *calibrated*: we solve the head-on collision

    m_eff * delta'' = -N(delta, delta'),   delta(0) = 0, delta'(0) = u0 > 0,

(i) exactly in continuous time (matrix exponential) and (ii) with YADE's own time stepping
(leap-frog: forces from positions at step n and velocities at n - 1/2), averaged over the phase
at which the contact begins inside a step. Both are linear in u0, so e does not depend on it.

Masses are areal: m = rho * pi d^2 / 4 with rho = 1 (reduced units); a fixed bed disk has
infinite mass, so a grain-bed collision has m_eff = m_grain.
"""
from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
from scipy.linalg import expm
from scipy.optimize import brentq

from lib.physics.params import SPEC, ParamError

#: the least dtFrac a run takes (lib.physics.params): the lower end of every dtFrac range said here
DT_FRAC_MIN = next(s.lo for s in SPEC if s.name == "dtFrac")

__all__ = ["disk_mass", "reduced_mass", "zeta_paper", "collide_exact", "collide_discrete",
           "restitution_over_phases", "calibrate", "Calibration", "PAIR_KINDS", "pair_masses",
           "CalibrationError", "calibration_limits", "checked_calibration"]

#: Entry phases used when averaging the discrete restitution over where a contact begins.
N_PHASES = 64


def disk_mass(d):
    """Areal mass of a disk of diameter ``d`` (rho = 1): pi d^2 / 4, in rho d_s^2."""
    return math.pi * np.asarray(d, dtype=float) ** 2 / 4


def reduced_mass(m1, m2):
    """m1 m2 / (m1 + m2); ``m2 = inf`` (a fixed body) gives m1."""
    if math.isinf(m2):
        return float(m1)
    return m1 * m2 / (m1 + m2)


def zeta_paper(e, m, kn):
    """The paper's damping coefficient for restitution ``e`` of two grains of mass ``m``
    (section 2): sqrt(2 m kn) (-ln e) / sqrt(pi^2 + ln^2 e). Valid without the force cut-off."""
    le = math.log(e)
    return math.sqrt(2 * m * kn) * (-le) / math.sqrt(math.pi ** 2 + le ** 2)


def collide_exact(kn, cn, m_eff):
    """Continuous-time head-on collision with the attractive-force cut-off.

    Returns ``(e, t_c)``: restitution -u(t_c)/u0 and contact duration t_c (in t0), where t_c is
    the first time the normal force kn*delta + cn*u falls to zero (the grains then separate
    freely, since the force stays cut off while delta decreases at constant u < 0).
    """
    a = np.array([[0.0, 1.0], [-kn / m_eff, -cn / m_eff]])   # d/dt (delta, u) = a @ (delta, u)

    def force(t):
        delta, u = expm(a * t) @ np.array([0.0, 1.0])
        return kn * delta + cn * u

    # The force is positive just after impact; bracket its first zero by stepping through
    # fractions of the undamped half period (the damped contact is always shorter than that).
    t_half = math.pi * math.sqrt(m_eff / kn)
    t_lo, step = 0.0, t_half / 64
    while force(t_lo + step) > 0:
        t_lo += step
        if t_lo > 4 * t_half:
            raise RuntimeError("collision did not end: check kn, cn, m_eff")
    t_c = brentq(force, t_lo, t_lo + step, xtol=1e-14 * t_half)
    u_end = (expm(a * t_c) @ np.array([0.0, 1.0]))[1]
    return -u_end, t_c


def collide_discrete(kn, cn, m_eff, dt, phase):
    """Head-on collision stepped exactly as YADE steps it; returns the restitution -u_out/u_in.

    ``phase`` in (0, 1] places the first overlapping position (1 - phase) * u0 * dt inside the
    contact, i.e. where within a time step the contact begins. Each step n: the force uses
    delta_n and the velocity u_{n-1/2} (NewtonIntegrator runs after the InteractionLoop), is cut
    to zero when negative, then u_{n+1/2} = u_{n-1/2} - N_n dt / m_eff, delta_{n+1} = delta_n +
    u_{n+1/2} dt. The contact (and the YADE interaction) ends when delta < 0.
    """
    u0 = 1.0
    u = u0
    delta = (1.0 - phase) * u0 * dt
    for _ in range(100000):
        if delta < 0:
            return -u / u0
        n = max(kn * delta + cn * u, 0.0)
        u -= n * dt / m_eff
        delta += u * dt
    raise RuntimeError(f"collision did not end after 1e5 steps (dt={dt} too small for kn={kn}?)")


def restitution_over_phases(kn, cn, m_eff, dt, n_phases=N_PHASES):
    """Discrete restitution averaged over uniformly spaced entry phases.

    Returns ``(mean, std, minimum, maximum)`` over the phases (i + 1/2) / n_phases.
    """
    e = np.array([collide_discrete(kn, cn, m_eff, dt, (i + 0.5) / n_phases)
                  for i in range(n_phases)])
    return float(e.mean()), float(e.std()), float(e.min()), float(e.max())


#: Head-on pair kinds reported by ``restitution.py``, as (name, d1, d2) with d in d_s;
#: ``None`` is a fixed bed disk of the small grains' nominal size. ``Dr`` fills in the large size.
PAIR_KINDS = ("small-small", "small-large", "large-large", "grain-bed")


def pair_masses(kind, dr):
    """(m1, m2) of the nominal disks of a pair kind; a fixed bed disk has m2 = inf."""
    m_s, m_l = float(disk_mass(1.0)), float(disk_mass(dr))
    return {"small-small": (m_s, m_s), "small-large": (m_s, m_l),
            "large-large": (m_l, m_l), "grain-bed": (m_s, math.inf)}[kind]


@dataclasses.dataclass(frozen=True)
class Calibration:
    """Contact constants of a run (reduced units).

    kn, ks, cn : contact stiffness (rho g d_s), tangential stiffness, normal damping (rho sqrt(g) d_s^(3/2))
    t_c : small-small contact duration in continuous time with the calibrated damping (t0)
    dt : time step dtFrac * t_c (t0)
    cn_paper : the paper's zeta(e), kept for comparison
    e_mean, e_std, e_min, e_max : dict pair kind -> discrete restitution over entry phases at dt
    """

    kn: float
    ks: float
    cn: float
    t_c: float
    dt: float
    cn_paper: float
    e_mean: dict
    e_std: dict
    e_min: dict
    e_max: dict


class CalibrationError(ParamError):
    """``e`` cannot be calibrated at ``dtFrac``; the message gives both calibratable ranges."""


#: largest damping tried, in units of the critical damping 2 sqrt(kn m_eff) of the pair
CN_MAX_OVER_CRITICAL = 20.0


def calibrate(e, kn, ktkn, dt_frac, dr, tol=1e-4):
    """Damping cn giving a phase-averaged small-small restitution ``e`` at the run's own dt.

    1. cn_exact: continuous-time calibration (``collide_exact``), which fixes t_c;
    2. dt = dt_frac * t_c;
    3. cn: root of mean_phase(e_discrete(cn)) = e, started from cn_exact.
    All four pair kinds are then evaluated with that cn (as in the paper, where zeta is fixed by
    the small grains, restitution differs between pair kinds).

    Raises :class:`CalibrationError` naming e and dtFrac, their values and the ranges in which
    they can be calibrated (:func:`calibration_limits`) when no cn gives ``e``.
    """
    try:
        return _calibrate(e, kn, ktkn, dt_frac, dr, tol)
    except ValueError:
        pass
    except RuntimeError:            # a collision of more steps than collide_discrete follows
        raise CalibrationError(f"dtFrac={dt_frac:g} is too small to calibrate e={e:g}: a "
                               f"collision lasts over 1e5 steps; dtFrac must be at least {DT_FRAC_MIN:g}") from None
    e_lo, dt_hi = calibration_limits(e, dt_frac, kn, dr)
    if dt_hi is None:
        floor = calibration_limits(e, dt_frac, kn, dr, floor_only=True)[0]
        raise CalibrationError(
            f"e={e:g} is outside [{floor:.3g}, 1), the restitutions this contact law reaches "
            f"(damping up to {CN_MAX_OVER_CRITICAL:g} times critical); at dtFrac={dt_frac:g}, "
            f"e must be in [{e_lo:.3g}, 1)")
    raise CalibrationError(
        f"e={e:g} at dtFrac={dt_frac:g} cannot be calibrated (the damping needed makes the "
        f"explicit step unstable): at dtFrac={dt_frac:g}, e must be in [{e_lo:.3g}, 1); "
        f"for e={e:g}, dtFrac must be in [{DT_FRAC_MIN:g}, {dt_hi:.3g}]")


def calibration_limits(e, dt_frac, kn=1e5, dr=1.0, floor_only=False):
    """(e_min, dtFrac_max): the least restitution calibratable at ``dt_frac``, and the largest
    dtFrac at which ``e`` is calibratable (None if at none: e below the continuous-time floor).

    Both depend on (e, dtFrac) alone (kn and the mass drop out in reduced variables); found by
    bisection to 1e-3 relative, a second or so: used for refusals only. ``floor_only`` returns
    (the continuous-time floor of e, None).
    """
    m_ss = reduced_mass(*pair_masses("small-small", dr))
    floor = collide_exact(kn, CN_MAX_OVER_CRITICAL * 2 * math.sqrt(kn * m_ss), m_ss)[0]
    if floor_only:
        return floor, None

    def feasible(e_, dt_frac_):
        try:
            _calibrate(e_, kn, 0.5, dt_frac_, dr, 1e-2)
            return True
        except (ValueError, RuntimeError):
            return False

    lo, hi = math.log(floor * (1 + 1e-6)), math.log(1 - 1e-9)      # bisection in log e
    while hi - lo > 1e-3:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if feasible(math.exp(mid), dt_frac) else (mid, hi)
    e_min = math.exp(hi)
    if e <= floor:
        return e_min, None
    lo, hi = 0.0, 1.0
    while hi - lo > 1e-3 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if feasible(e, mid) else (lo, mid)
    return e_min, lo


@functools.lru_cache(maxsize=256)
def checked_calibration(e, kn, ktkn, dt_frac, dr):
    """:func:`calibrate`, cached: a campaign table checks every row before any job runs, and
    lib.study.cost.job_cost prices every result of a folder (docs regeneration: 236 calls, 20 s)."""
    return calibrate(e, kn, ktkn, dt_frac, dr)


def _calibrate(e, kn, ktkn, dt_frac, dr, tol):
    m_ss = reduced_mass(*pair_masses("small-small", dr))
    cn_crit = 2 * math.sqrt(kn * m_ss)                      # critical damping of the pair

    def miss_exact(cn):
        return collide_exact(kn, cn, m_ss)[0] - e

    cn_exact = brentq(miss_exact, 0.0, CN_MAX_OVER_CRITICAL * cn_crit, xtol=1e-12 * cn_crit)
    t_c = collide_exact(kn, cn_exact, m_ss)[1]
    dt = dt_frac * t_c

    def miss_discrete(cn):
        return restitution_over_phases(kn, cn, m_ss, dt)[0] - e

    # Bracket around the continuous value; e_discrete decreases with cn.
    lo, hi = 0.5 * cn_exact, 1.5 * cn_exact
    while miss_discrete(lo) < 0:
        lo *= 0.5
    while miss_discrete(hi) > 0:
        hi *= 1.5
        if hi * dt / m_ss > 1.0:
            raise ValueError(f"e={e} cannot be reached at dtFrac={dt_frac}: the damping needed "
                             f"makes the explicit step unstable; lower dtFrac")
    cn = brentq(miss_discrete, lo, hi, xtol=tol * 1e-3 * cn_exact)
    stats = {}
    for kind in PAIR_KINDS:
        m_eff = reduced_mass(*pair_masses(kind, dr))
        stats[kind] = restitution_over_phases(kn, cn, m_eff, dt)
    return Calibration(
        kn=kn, ks=ktkn * kn, cn=cn, t_c=t_c, dt=dt,
        cn_paper=zeta_paper(e, float(disk_mass(1.0)), kn),
        e_mean={k: s[0] for k, s in stats.items()}, e_std={k: s[1] for k, s in stats.items()},
        e_min={k: s[2] for k, s in stats.items()}, e_max={k: s[3] for k, s in stats.items()})
