"""The tables of docs/study.md as data (lib.reports.datatable): which runs each table holds and
the numbers it shows, computed from the study's catalogue entries (lib.study.catalogue) and
the friction-law fits (lib.study.laws.fit_groups); analysis/study_docs.py only renders them.

Units: lengths d_s, times t0 = sqrt(d_s / g), velocities sqrt(g d_s), slopes deg, costs as
each function says. "z" is a difference in combined standard errors,
z = (x1 - x2) / sqrt(e1^2 + e2^2), ~ N(0, 1) when the errors are honest. Paper: Rognon et
al., Phys. Fluids 19, 058101 (2007); claims: its section 4 (lib.physics.claims).
"""
from __future__ import annotations

import dataclasses
import math
import os

import numpy as np

from lib.physics import claims, errors, params, rheology
from lib.run import runfiles, summary
from lib.study import benchmark, cost, frictionmethods, replicas
from lib.reports.datatable import Column as C, Measured, Table

__all__ = ["THETA", "PAPER_DR", "PAPER_SR", "PAPER_L", "PAPER_TARGET_CORE_HOURS", "PAPER_PARTS",
           "HALVES", "POINT_QUANTITIES", "UNSTEADY_WINDOW", "start_of", "z_score", "measured",
           "comparable", "mixtures", "two_starts", "Claim", "verdict", "collapses", "claims_of", "halves",
           "extensions", "relaxation", "unsteady", "cell", "costs"]

THETA = params.THETA0        #: deg, the slope of the profiles and Figs. 2b, 3a
#: the paper's mixtures (section 2): D_r x S_r
PAPER_DR, PAPER_SR = (2, 3, 4, 6, 8), (0.25, 0.5, 0.75)
PAPER_L = params.defaults()["L"]        #: d_s, the paper's cell length (period 50 d_s)
#: the budget for the whole paper (the mixtures' profiles and every law), core-hours
PAPER_TARGET_CORE_HOURS = 6.0
#: the cost table's parts that are the paper itself (not comparisons, replicas, other starts)
PAPER_PARTS = ("profiles", "friction laws")
#: quantities of the halves check (few large grains): the flow's level, the large grains'
#: height (the slowest to settle with few of them) and the mean velocity
HALVES = ("I_D", "y_large", "vx_mean")
#: the flow-summary quantities a law's points are made of (lib.study.laws.points)
POINT_QUANTITIES = ("I_D", "mu_star")
UNSTEADY_WINDOW = 200.0     #: t0, the windows of :func:`unsteady` (the detector's default window)
#: the flow-summary quantities that say two runs are in the same segregated state
STATE = ("I_D", "D_central", "y_large")


def z_score(s1, s2, q):
    """The difference of quantity ``q`` between two flow summaries (lib.run.summary) in their
    combined errors: (s1[q] - s2[q]) / hypot(s1[q_err], s2[q_err])."""
    return (s1[q] - s2[q]) / math.hypot(s1[q + "_err"], s2[q + "_err"])


def measured(s, q):
    """Quantity ``q`` of the flow summary (or fit) ``s`` with its error, a Measured."""
    return Measured(float(s[q]), float(s[q + "_err"]))


def _chi2_bound(n):
    """The 95 % upper bound of sum(z^2)/n for n values of z ~ N(0, 1) (chi^2 with n dof)."""
    return float(replicas.sps.chi2.ppf(0.975, n) / n)


def _count(x):
    """An int from a count attribute (the large grains N_l), None if not recorded."""
    return int(x) if math.isfinite(x) else None


def start_of(e):
    """How the run of the catalogue entry ``e`` started, by its role (lib.study.catalogue): its
    deposit, 'continued' (a profile run continued), 'extended' (a point averaged longer), or
    the steady state of another slope it was started from (a friction-law run; 'continued,
    from 17°' for one continued at its slope, lib.study.frictionmethods.continuation)."""
    a = e.attrs
    if not a.get("init"):
        return "graded" if a.get("graded") else ("layered" if a.get("layered") else "random")
    if e.role == "extension":
        return "extended"
    if e.role == "continued":
        return "continued"
    if e.role == "law-continued":
        return f"continued, from {runfiles.deposit_theta(a):g}°"
    th = float(a.get("init_theta", math.nan))
    return f"from {th:g}°" if math.isfinite(th) else "from a steady state"


def comparable(keys, runs, theta):
    """The mixtures of ``keys`` whose run (``runs`` {key: Run}) is at ``theta`` (deg): only
    those can be compared with the quasi-monodisperse layer at that slope (ratios, collapse)."""
    return [k for k in keys if abs(runs[k].attrs["theta"] - theta) < 1e-6]


def _campaign_laws(fits):
    """{mixture key: fit} of the laws by the campaign's method
    (lib.study.frictionmethods.CAMPAIGN)."""
    return {(f["Dr"], f["Sr"]): f for f in fits or [] if f["kind"] == frictionmethods.CAMPAIGN}


def mixtures(cat, fits):
    """The paper's mixtures at THETA, the quasi-monodisperse layer first: per mixture of the
    catalogue ``cat`` its row (lib.study.catalogue.Catalogue.profile_row): start, state,
    steady from / end (t0), the flow summary (lib.run.summary.of; H in d_s, velocities in
    sqrt(g d_s), y_large in d_s), the law's phi and b (``fits``, the campaign's method) and its
    wall time in core-minutes. A mixture not run has state 'not yet run' and no numbers.
    summary: have (mixtures of the paper in the results), mono (the layer is), core_hours."""
    by_key = {k: row for k in cat.mixtures() for row in [cat.profile_row(k, THETA)]
              if row is not None}
    fit_of = _campaign_laws(fits)
    keys = [(1.0, 0.0)] + [(float(d), s) for d in PAPER_DR for s in PAPER_SR]
    rows, minutes = [], 0.0
    for key in keys:
        row = by_key.get(key)
        if row is None:
            rows.append(key + (None, "not yet run") + (None,) * 14)
            continue
        a, s, fit = row.attrs, summary.of(row.run), fit_of.get(key)
        at = "" if abs(a["theta"] - THETA) < 1e-6 else f", at {a['theta']:g}°"
        minutes += a["wall_time"] / 60
        rows.append(key + (start_of(row) + at, a["steady"], float(a.get("t_steady", math.nan)),
                           float(a["t_reached"]))
                    + tuple(measured(s, q) for q in ("I_D", "I", "mu_star", "D_central",
                                                     "nu_bulk"))
                    + (float(s["H_measured"]),)
                    + tuple(measured(s, q) for q in ("vx_surface", "vx_slip", "y_large"))
                    + tuple(measured(fit, q) if fit else None for q in ("phi", "b"))
                    + (a["wall_time"] / 60,))
    return Table(
        (C("Dr"), C("Sr"), C("start"), C("state"), C("t_steady", ".0f"), C("t_end", ".0f"),
         C("I_D"), C("I"), C("mu_star"), C("D_central"), C("nu"), C("H", ".1f"),
         C("vx_surface"), C("vx_slip"), C("y_large"), C("phi"), C("b"), C("cost_min", ".0f")),
        rows, dict(have=sum(1 for k in keys[1:] if k in by_key), mono=(1.0, 0.0) in by_key,
                   core_hours=minutes / 60))


def _steady_mixture_from_deposit(e):
    """True for the catalogue entry ``e`` of a measured steady flow of a bidisperse mixture at
    THETA from a deposit (role profile or replica, not a run from another's state): what the
    starts and the halves checks compare."""
    return (e.mixture[1] > 0 and e.role in ("profile", "replica")
            and abs(e.theta - THETA) < 1e-6 and e.steady)


def two_starts(runs):
    """{(mixture key, other start): (z of <I_D>, of central D, of y_large)}: every steady run
    (catalogue entries ``runs``) at THETA from another deposit than the campaign's
    (lib.study.catalogue.Entry.own_start) against the campaign's run of the same mixture and
    seed, in combined honest errors."""
    own, other = {}, []
    for e in runs:
        if not _steady_mixture_from_deposit(e):
            continue
        key = (e.mixture, e.seed)
        if not e.own_start:
            other.append((key, start_of(e), e.run))
        else:
            own[key] = e.run
    return {(key[0], start): tuple(z_score(summary.of(run), summary.of(own[key]), q)
                                   for q in STATE)
            for key, start, run in other if key in own}


@dataclasses.dataclass(frozen=True)
class Claim:
    """One claim of the paper measured: ``name`` ('i' ... 'ix', 'viii-trend'), ``values``
    {mixture key: tuple of what it measures there}, ``holds`` {mixture key: bool} and its
    ``verdict`` ('confirmed', 'refuted', 'partly', 'not measured', 'not significant');
    ``extra``: what the claim measures beyond the mixtures (a reference law, a trend)."""

    name: str
    values: dict
    holds: dict
    verdict: str
    extra: dict = dataclasses.field(default_factory=dict)

    @property
    def failed(self):
        """The mixtures where the claim does not hold."""
        return [k for k, v in self.holds.items() if not v]


def verdict(holds):
    """A claim's verdict from where it holds ({mixture: bool}): confirmed (holds everywhere),
    refuted (nowhere), partly, or not measured (no mixture)."""
    held = [k for k, v in holds.items() if v]
    failed = [k for k, v in holds.items() if not v]
    return ("confirmed" if held and not failed else "refuted" if failed and not held
            else "partly" if held else "not measured")


def collapses(i_d_ratio, i_ratio):
    """Claim (vii) holds on one mixture: I_D / I_mono (Measured) is within max(2 sigma, 0.15)
    of 1 and closer to 1 than I / I_mono (Measured), both at equal pressure
    (lib.physics.rheology.collapse)."""
    d = abs(i_d_ratio.value - 1)
    return d <= max(2 * i_d_ratio.err, 0.15) and d < abs(i_ratio.value - 1)


def _claim(name, values, holds, **extra):
    return Claim(name, values, holds, verdict(holds), extra)


def claims_of(by_key, fits=None, all_runs=None):
    """The paper's claims (section 4) measured on the mixtures' profile runs ``by_key``
    {mixture key: Run}; ``fits``: the friction-law fits (lib.study.laws.fit_groups) for claim
    (viii), ``all_runs`` the chute runs' catalogue entries for claim (ix) (other starts).
    A list of :class:`Claim`; what each measures:

    (i) layers small / mixed / large (d_s, lib.physics.claims.layers), the three present;
    (ii) D of the lowest and highest dense bins: holds if |D_bed - 1| < 0.25, D_top > 0.75 D_r;
    (iii) nu of the central part (Measured): holds within 0.03 of 0.8 (the mono layer shown);
    (iv) (max |P/P_w - 1|, sum tau / sum P, tan theta) (lib.physics.claims.weight_balance):
    holds below 0.05 and with the stress ratio within 2 % of tan theta;
    (v) (shear-rate ratio small over large layer, D_r, the layers' D ratio)
    (lib.physics.claims.shear_ratio): holds within 30 % of D_r (Bagnold scaling, eq. 6);
    (vi) (basal over central shear rate, that over the mono layer's; lib.physics.claims.basal_shear):
    strong (more than twice the mono layer's) exactly where S_r >= 3/4 and D_r >= 4;
    (vii) (I_D / I_mono, I / I_mono, beta) at equal pressure (lib.physics.rheology.collapse,
    ratio errors by lib.physics.errors.honest_ratio_error): holds where :func:`collapses`;
    (viii) (phi, b, z_phi, z_b) of each law against the mono one (lib.physics.claims.law_difference):
    differs beyond 2 sigma; 'viii-trend' the plane of b through the mixtures
    (lib.physics.claims.b_trend): confirmed if both slopes are below -2 sigma;
    (ix) the z of <I_D>, central D, y_large of each other start (:func:`two_starts`): the
    same state within 2 sigma.
    """
    mono = by_key.get((1.0, 0.0))
    bi = {k: r for k, r in sorted(by_key.items()) if k != (1.0, 0.0)}
    out = []
    lay = {k: claims.layers(r.profiles, k[0]) for k, r in bi.items()}
    out.append(_claim("i", {k: (v.small, v.mixed, v.large) for k, v in lay.items()},
                      {k: v.three_layers for k, v in lay.items()}))
    out.append(_claim("ii", {k: (v.D_bed, v.D_top) for k, v in lay.items()},
                      {k: abs(v.D_bed - 1) < 0.25 and v.D_top > 0.75 * k[0]
                       for k, v in lay.items()}))
    nus = {k: measured(summary.of(r), "nu_bulk") for k, r in by_key.items()}
    out.append(_claim("iii", {k: (v,) for k, v in nus.items()},
                      {k: abs(v.value - 0.8) < 0.03 for k, v in nus.items() if k != (1.0, 0.0)}))
    wb = {k: claims.weight_balance(r.profiles, r.attrs["theta"]) for k, r in by_key.items()}
    out.append(_claim("iv", wb, {k: v[0] < 0.05 and abs(v[1] / v[2] - 1) < 0.02
                                 for k, v in wb.items() if k != (1.0, 0.0)}))
    sh = {k: claims.shear_ratio(r.profiles, k[0]) for k, r in bi.items()}
    sh = {k: (v[0], k[0], v[1]) for k, v in sh.items() if math.isfinite(v[0])}
    out.append(_claim("v", sh, {k: abs(v[0] / k[0] - 1) < 0.3 for k, v in sh.items()}))
    bs = {k: claims.basal_shear(r.profiles) for k, r in by_key.items()}
    mono_bs = bs.get((1.0, 0.0))
    out.append(_claim(
        "vi", {k: (v, v / mono_bs if mono_bs and k != (1.0, 0.0) else None) for k, v in bs.items()},
        {k: (v / mono_bs > 2) == (k[1] >= 0.75 and k[0] >= 4) for k, v in bs.items()
         if k != (1.0, 0.0) and mono_bs}))
    col = {}
    if mono is not None:
        for k in comparable(list(bi), bi, mono.attrs["theta"]):
            c = rheology.collapse(bi[k].profiles, k[0], mono.profiles)
            col[k] = (Measured(c.I_D_ratio, errors.honest_ratio_error(
                          c.I_D_ratio, c.I_D_ratio_err, "I_D", "I")),
                      Measured(c.I_ratio, errors.honest_ratio_error(
                          c.I_ratio, c.I_ratio_err, "I", "I")),
                      Measured(c.beta, c.beta_err))
    out.append(_claim("vii", col, {k: collapses(d, i) for k, (d, i, _) in col.items()},
                      mono=mono is not None))
    laws = _campaign_laws(fits)
    mono_law = laws.pop((1.0, 0.0), None)
    zs = ({k: claims.law_difference(f, mono_law) for k, f in sorted(laws.items())}
          if mono_law is not None else {})
    out.append(_claim("viii", {k: (measured(laws[k], "phi"), measured(laws[k], "b")) + z
                               for k, z in zs.items()},
                      {k: max(abs(z[0]), abs(z[1])) > 2 for k, z in zs.items()},
                      mono=(measured(mono_law, "phi"), measured(mono_law, "b"))
                      if mono_law is not None else None))
    trend = claims.b_trend(list(laws.values()))
    if trend is None:
        trend_verdict = "not measured"
    else:
        signs = [c / e for c, e in trend]
        trend_verdict = ("confirmed" if all(z < -2 for z in signs) else
                         "refuted" if any(z > 2 for z in signs) else
                         "partly" if any(z < -2 for z in signs) else "not significant")
    out.append(Claim("viii-trend", {}, {}, trend_verdict, dict(
        laws=len(laws), c_Dr=Measured(*trend[0]) if trend else None,
        c_Sr=Measured(*trend[1]) if trend else None)))
    starts = two_starts(all_runs or [])
    out.append(_claim("ix", starts, {k: bool(np.nanmax(np.abs(z)) < 2) for k, z in starts.items()}))
    return out


def halves(runs):
    """Are a single run's errors honest with few large grains? Each steady mixture run at
    THETA from a deposit (every seed, catalogue entries ``runs``) cut into the two halves of
    its averaging window (lib.study.benchmark.sub_window, as benchmarks/averaging.py does), the
    halves' difference in their combined stated errors (the within-run errors, before the
    seed-to-seed floor) for each quantity of :data:`HALVES`.

    Returns (per run, pooled): per run its result's file name, the mixture, seed, large
    grains, window (t0) and the z of each quantity; pooled per group (D_r >= 6, the paper's
    new ground with 6 to 31 large grains, and D_r <= 4) and quantity: runs, sum(z^2)/n and
    its 95 % upper bound."""
    rows, pooled = [], {}
    for e in runs:
        if not _steady_mixture_from_deposit(e):
            continue
        run, a = e.run, e.attrs
        n = len(run.profiles.blocks["nu"])
        half = n // 2
        if half < 2:
            continue
        s1, s2 = (summary.flow_summary(benchmark.sub_window(run, first, half), honest=False)
                  for first in (0, n - half))
        z = {q: z_score(s1, s2, q) for q in HALVES}
        group = "D_r ≥ 6" if a["Dr"] >= 6 else "D_r ≤ 4"
        for q in HALVES:
            if math.isfinite(z[q]):
                pooled.setdefault((group, q), []).append(z[q])
        rows.append((e.name, params.mixture_name(a["Dr"], a["Sr"]), int(a["seed"]),
                     _count(a.get("N_l", math.nan)), float(s1["t_from"]), float(s2["t_to"]))
                    + tuple(z[q] for q in HALVES))
    per_run = Table((C("result"), C("mixture"), C("seed"), C("large_grains"),
                     C("t_from", ".0f"), C("t_to", ".0f"))
                    + tuple(C(f"z_{q}", "+.1f") for q in HALVES), rows)
    return per_run, Table(
        (C("group"), C("quantity"), C("runs"), C("chi2_per_n", ".2f"), C("bound_95", ".2f")),
        [(g, q, len(zs), float(np.mean(np.square(zs))), _chi2_bound(len(zs)))
         for (g, q), zs in sorted(pooled.items())])


def extensions(runs):
    """Each law point and its extension (role 'extension' of the catalogue entries ``runs``:
    the same flow averaged longer, a window after the point's): windows (t0), <I_D> and <mu*>
    of both with the errors the fit takes (lib.run.summary.of), their z; a pair whose
    extension is not steady has only its state. Returns (pairs, pooled): pooled per quantity
    of :data:`POINT_QUANTITIES` sum(z^2)/n, its 95 % upper bound and the mean z with its
    standard error (a drift between the windows; None for one pair)."""
    by_name = {os.path.basename(e.path): e for e in runs}
    rows, pooled = [], {q: [] for q in POINT_QUANTITIES}
    for e in runs:
        point = by_name.get(e.start)
        if e.role != "extension" or point is None:
            continue
        a = e.attrs
        name, theta = params.mixture_name(a["Dr"], a["Sr"]), float(a["theta"])
        if not (e.steady and point.steady):
            rows.append((name, theta, a["steady"]) + (None,) * 8)
            continue
        s0, s1 = summary.of(point.run), summary.of(e.run)
        z = {q: z_score(s1, s0, q) for q in POINT_QUANTITIES}
        for q in POINT_QUANTITIES:
            if math.isfinite(z[q]):
                pooled[q].append(z[q])
        p0 = point.attrs
        rows.append((name, theta, a["steady"], p0["t_reached"] - p0["t_avg_from"],
                     a["t_reached"] - a["t_avg_from"],
                     measured(s0, "I_D"), measured(s1, "I_D"), z["I_D"],
                     measured(s0, "mu_star"), measured(s1, "mu_star"), z["mu_star"]))
    pairs = Table((C("mixture"), C("theta"), C("state"), C("window_point", ".0f"),
                   C("window_extension", ".0f"), C("I_D_point"), C("I_D_extension"),
                   C("z_I_D", "+.1f"), C("mu_star_point"), C("mu_star_extension"),
                   C("z_mu_star", "+.1f")), rows)
    out = []
    for q, zs in pooled.items():
        if zs:
            n = len(zs)
            drift = (Measured(float(np.mean(zs)), float(np.std(zs, ddof=1) / math.sqrt(n)))
                     if n > 1 else None)
            out.append((q, n, float(np.mean(np.square(zs))), _chi2_bound(n), drift))
    return pairs, Table((C("quantity"), C("pairs"), C("chi2_per_n", ".2f"),
                         C("bound_95", ".2f"), C("drift")), out)


def relaxation(runs):
    """Does a law run's average hold the end of its relaxation? Every steady law run that the
    detector started from a steady neighbour (the roles 'law' and 'below' of the catalogue
    entries ``runs``: up from a gentler slope or down from a steeper one; not extensions,
    which average whole): its first averaging block's <I_D> against the mean of its other
    blocks (lib.physics.rheology.block_points), first = I_D[0] / mean(I_D[1:]) - 1, and what
    that block moves the point's mean by, first / nBlocks.

    One row per group that has runs: runs, steady from and block length (t0, medians), the
    first block's difference and the move (%, mean ± standard error over the runs), the
    points' relative error (%, median; lib.run.summary.of, what the fit takes) and the move in
    those errors. A run written before ``init_theta`` was recorded takes its start's slope."""
    by_name = {os.path.basename(e.path): e for e in runs}
    groups = {"up from a gentler slope": [], "down from a steeper slope": []}
    for e in runs:
        a = e.attrs
        start = by_name.get(e.start)
        from_theta = float(a.get("init_theta", start.theta if start is not None else math.nan))
        if not e.steady or e.role not in ("law", "below") or not int(a.get("detectSteady", 1)):
            continue
        group = ("up from a gentler slope" if from_theta < e.theta - 1e-6 else
                 "down from a steeper slope" if from_theta > e.theta + 1e-6 else None)
        per = rheology.block_points(e.run.profiles, a["Dr"]) if group else None
        if per is None or len(per["I_D"]) < 4:
            continue
        i_d = per["I_D"]
        first = i_d[0] / np.mean(i_d[1:]) - 1
        s = summary.of(e.run)
        groups[group].append((first, first / len(i_d), s["I_D_err"] / s["I_D"],
                              a["t_steady"], (a["t_reached"] - a["t_avg_from"]) / len(i_d)))
    rows = []
    for name, got in groups.items():
        if not got:
            continue
        g = np.array(got, float)
        m = g.mean(axis=0)
        se = (g.std(axis=0, ddof=1) / np.sqrt(len(g)) if len(g) > 1
              else np.full(g.shape[1], np.nan))
        rows.append((name, len(g), float(np.median(g[:, 3])), float(np.median(g[:, 4])),
                     Measured(100 * m[0], 100 * se[0]), Measured(100 * m[1], 100 * se[1]),
                     100 * float(np.median(g[:, 2])), float(m[1] / np.median(g[:, 2]))))
    return Table((C("group"), C("runs"), C("t_steady", ".0f"), C("block", ".0f"),
                  C("first_block_pct"), C("mean_moved_pct"), C("point_err_pct", ".1f"),
                  C("move_in_errors", "+.2f")), rows)


def unsteady(runs):
    """Each complete run of the catalogue entries ``runs`` that is not steady by its cap (a
    profile run, its continuation, a friction-law run, a run in a longer cell): its mixture,
    seed, slope, start (:func:`start_of`), L (d_s), end (t0), the mean velocity (sqrt(g d_s))
    and the large grains' height (d_s) (lib.run.h5schema.TIMESERIES vx_mean, y_large) over
    successive windows of :data:`UNSTEADY_WINDOW` t0 (NaN: a window without samples), and
    what its continuation at its slope (``init=`` it: the roles 'continued', 'law-continued'
    and 'extension') found: its status, state, steady from / end (t0) and <I_D> (None
    without a continuation)."""
    continued = {e.start: e for e in runs if e.role in ("continued", "law-continued", "extension")}
    rows = []
    for e in runs:
        a, ts = e.attrs, e.run.timeseries
        if a["status"] != "complete" or a["steady"] != "not steady":
            continue
        t = ts["t"]
        edges = UNSTEADY_WINDOW * np.arange(int(round(a["t_reached"] / UNSTEADY_WINDOW)) + 1)
        series = {q: [] for q in ("vx_mean", "y_large")}
        for t0, t1 in zip(edges[:-1], edges[1:]):
            sel = (t >= t0) & (t < t1)
            for q in series:
                series[q].append(float(np.mean(ts[q][sel])) if sel.any() else math.nan)
        cont = continued.get(os.path.basename(e.path))
        then = (None,) * 5
        if cont is not None:
            c = cont.attrs
            then = (c["status"], c["steady"], float(c.get("t_steady", math.nan)),
                    float(c["t_reached"]), measured(summary.of(cont.run), "I_D"))
        rows.append((params.mixture_name(a["Dr"], a["Sr"]), int(a["seed"]), float(a["theta"]),
                     start_of(e), float(a["L"]), float(a["t_reached"]), len(edges) - 1,
                     tuple(series["vx_mean"]), tuple(series["y_large"])) + then)
    return Table((C("mixture"), C("seed"), C("theta"), C("start"), C("L"), C("t_end", ".0f"),
                  C("windows"), C("vx_mean", ".2f"), C("y_large", ".1f"), C("then_status"),
                  C("then_state"), C("then_t_steady", ".0f"), C("then_t_end", ".0f"),
                  C("then_I_D")), rows, dict(window=UNSTEADY_WINDOW))


def cell(cell_runs, steady):
    """Each run in a longer cell (``cell_runs``: catalogue entries, campaigns/cell.table) after
    its mixture's profile run of the paper's cell (``steady`` {mixture key: Run}): L (d_s),
    large grains, state, steady from / end (t0), the layers of claims (i) and (ii)
    (lib.physics.claims.layers: thicknesses in d_s, three present, D at the bed and the top)
    and <I_D>, central D, y_large (d_s); for a steady longer cell beside a paper's run, its z
    against it (:data:`STATE`; None otherwise). ``run`` names each row's role: the paper's
    'profile' run first, then the longer cell's runs, a continuation after the run it
    continues."""
    rows = []
    by_key = {}
    for e in cell_runs:
        by_key.setdefault(e.mixture, []).append(e)
    for key in sorted(by_key):
        ref = steady.get(key)               # a profile run, a measured steady flow
        mine = sorted(by_key[key], key=lambda e: (e.L, e.role == "continued", e.name))
        for r, usable, role in ([(ref, True, "profile")] if ref is not None else []) + [
                (e.run, e.steady, e.role) for e in mine]:
            a, s = r.attrs, summary.of(r)
            lay = claims.layers(r.profiles, key[0]) if r.profiles is not None else None
            z = None
            if r is not ref and ref is not None and usable:
                z = tuple(z_score(s, summary.of(ref), q) for q in STATE)
            rows.append((params.mixture_name(*key), float(a["L"]), role,
                         _count(a.get("N_l", math.nan)),
                         a["steady"], float(a.get("t_steady", math.nan)), float(a["t_reached"]))
                        + ((lay.small, lay.mixed, lay.large, lay.three_layers, lay.D_bed,
                            lay.D_top) if lay else (None,) * 6)
                        + tuple(measured(s, q) for q in STATE) + (z,))
    return Table((C("mixture"), C("L"), C("run"), C("large_grains"), C("state"), C("t_steady", ".0f"),
                  C("t_end", ".0f"), C("small", ".0f"), C("mixed", ".0f"), C("large", ".0f"),
                  C("three_layers"), C("D_bed", ".2f"), C("D_top", ".2f"), C("I_D"),
                  C("D_central"), C("y_large"), C("z", "+.1f")), rows)


def _part(e, campaign):
    """The part of the study the chute run of the catalogue entry ``e`` is for (its role and
    cell; ``campaign``: the names of the scenes' campaign runs and the runs they continue)."""
    if e.L != PAPER_L:
        return f"cell length: the mixtures with fewest large grains in L = {e.L:g}"
    if e.role in ("extension", "below"):
        return ("friction laws: to the targets, runs below the start and extensions "
                "(campaigns/friction --to-targets)")
    if e.role in ("law", "law-continued"):
        return f"friction laws: method c steady runs from a {THETA:g}° state"
    if e.role in ("profile", "replica") and not e.own_start:
        return "claim (ix): other starts of a mixture (campaigns/starts.table)"
    if e.name in campaign:
        return "profiles: each scene's campaign run"
    return "replicas: further seeds of a scene (docs/benchmark.md)"


def costs(cat, cell_runs=()):
    """The measured cost of the results of the catalogue ``cat`` and of the runs in a longer
    cell ``cell_runs`` (catalogue entries), by what they are for (their role): per part the
    results and the wall time (``wall_time``) of those single-threaded jobs in core-hours. A
    scene's campaign run is its row (Catalogue.profile_row) with the runs that row continues;
    the other runs from a deposit are replicas or other starts.

    summary: results, core_hours (all); paper_results, paper_wall_hours, paper_work_hours (the
    parts :data:`PAPER_PARTS`; work: each run's particle-steps at the unloaded rate,
    lib.study.cost.work_seconds, to the time it reached; None without such parts); and of the
    wall time over the cost model's estimate (lib.study.cost.job_cost) of every chute run:
    ratio_runs, ratio_quartiles (25, 50, 75 %; None without runs)."""
    parts, work = {}, {}
    for e in cat.ramps():
        part = ("friction-law comparison: method "
                f"{frictionmethods.method_of('ramp', e.attrs) or '?'} ramps")
        parts.setdefault(part, []).append(float(e.attrs.get("wall_time", math.nan)))
    runs = cat.runs() + list(cell_runs)
    campaign = {c.name for e in runs if e.role in ("profile", "replica", "continued")
                and e.own_start for row in [cat.profile_row(e.mixture, e.theta)]
                if row is not None for c in cat.chain(row)}
    for e in runs:
        part = _part(e, campaign)
        parts.setdefault(part, []).append(float(e.attrs.get("wall_time", math.nan)))
        if math.isfinite(e.t_reached):      # machine-independent work, at the unloaded rate
            work.setdefault(part, []).append(cost.work_seconds(e.attrs, cost.RATE))
    rows = [(p, len(parts[p]), float(np.nansum(parts[p]) / 3600)) for p in sorted(parts)]
    paper = [p for p in parts if p.startswith(PAPER_PARTS)]
    ratio = [float(e.attrs["wall_time"]) / cost.job_cost(params.defaults(e.attrs))[2]
             for e in runs if np.isfinite(float(e.attrs.get("wall_time", math.nan)))]
    return Table((C("part"), C("results"), C("core_hours", ".2f")), rows, dict(
        results=sum(len(v) for v in parts.values()),
        core_hours=float(sum(np.nansum(v) for v in parts.values()) / 3600),
        paper_results=sum(len(parts[p]) for p in paper) if paper else None,
        paper_wall_hours=float(sum(np.nansum(parts[p]) for p in paper) / 3600) if paper else None,
        paper_work_hours=float(sum(np.sum(work.get(p, [])) for p in paper) / 3600)
        if paper else None,
        ratio_runs=len(ratio),
        ratio_quartiles=tuple(float(q) for q in np.percentile(ratio, [25, 50, 75]))
        if ratio else None))
