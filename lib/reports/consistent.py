"""The consistent fields (lib.physics.cg) and the law across heights as data
(lib.reports.datatable): per result, how closely the load follows the weight of the centres, how
⟨I_D⟩ and the balance move with the kernel width, the paper's claims (iii), (iv) and (vii)
re-stated on these fields, and the points the law across heights is fitted to
(lib.physics.locality). analysis/locality_tables.py renders them.

Paper, eq. (3): in a steady uniform layer P(y) = g cos(theta) W(y), W the weight above y; with
the consistent fields this holds bin by bin (lib.physics.rheology.momentum_balance). Stresses
in rho g d_s, lengths (H, kernel widths w) in d_s, slopes in deg.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from lib.physics import cg, claims, locality, params, rheology
from lib.run import summary
from lib.study import stopping
from lib.reports import sections
from lib.reports.datatable import Column as C, Measured, Table

__all__ = ["WIDTHS", "consistent_runs", "balance", "balances", "widths", "spread", "claims_of",
           "points"]

#: kernel widths (d_s) at which the fields are compared: half a small grain to half the largest
WIDTHS = (0.5, 1.0, 2.0, 4.0)


#: the quasi-monodisperse layer's mixture key (lib.physics.params.mixture_key)
MONO = params.mixture_key(1, 0)


def consistent_runs(runs, steady=True):
    """The catalogue entries of ``runs`` whose profiles carry the coarse-graining sums: the
    usable steady ones, or with ``steady`` False every complete one (the balance holds in a
    slowly changing flow too: a drift of v_x by 0.5 over 500 t0 moves P by less than 0.1 %)."""
    return [e for e in runs if e.run.profiles is not None and e.run.profiles.cg is not None
            and (e.steady if steady else e.status == "complete")]


#: the columns that name a flow: its result's file name, mixture, H, slope, state
FLOW = (C("result"), C("mixture"), C("H"), C("theta"), C("state"))


def _flow(e):
    """The cells of :data:`FLOW` of the catalogue entry ``e``."""
    a = e.attrs
    return (e.name, params.mixture_name(a["Dr"], a["Sr"]), float(a["H"]), float(a["theta"]),
            str(a.get("steady")))


def balance(pr, theta):
    """Over the central bins where the balance is checked (lib.physics.rheology.balance_bins):
    (largest |P/P_w - 1|, median block error of P/P_w - 1, largest |P - P_w| in its block
    errors, central bins left out) of profiles ``pr`` (lib.physics.rheology.momentum_balance,
    weight_load's P_w); NaNs when no bin can be checked."""
    _, _, central = rheology.central_part(pr)
    c = rheology.balance_bins(pr)
    if not c.any():
        return math.nan, math.nan, math.nan, int(central.sum())
    b = rheology.momentum_balance(pr, theta, c)
    return (b.rel_max, float(np.median(b.rel_err)),
            float(np.max(np.abs(b.rel / b.rel_err))), int((central & ~c).sum()))


def balances(runs):
    """Per complete consistent result of the catalogue entries ``runs``: the flow, the samples
    averaged, the weight balance over the central part with the consistent fields (kernel of
    lib.physics.cg.WIDTH; :func:`balance`: largest |P/P_w - 1|, its median error, the largest
    z) and with the mixed ones of the same run (branch stress on slabs against the integral of
    nu, lib.physics.rheology.weight_above)."""
    rows = []
    for e in consistent_runs(runs, steady=False):
        pr, th = e.run.profiles, e.attrs["theta"]
        dev, err, z, _ = balance(pr, th)
        _, _, c = rheology.central_part(pr)
        p, _ = rheology.pressure_shear(pr.sigma)
        mixed_w, _ = rheology.weight_above(pr.edges, pr.nu, th)
        mixed = float(np.max(np.abs(p[c] / mixed_w[c] - 1))) if c.any() else math.nan
        rows.append(_flow(e) + (int(pr.n_samples), dev, err, z, mixed))
    return Table(FLOW + (C("samples"),
                  C("deviation", ".4f"), C("deviation_err", ".4f"), C("z_max", ".1f"),
                  C("mixed_deviation", ".3f")), rows)


def widths(runs, ws=WIDTHS):
    """Per complete consistent result of ``runs`` and kernel width w of ``ws`` (d_s): <I_D>
    with its error (lib.run.summary.flow_summary on lib.physics.cg.consistent(profiles, w)),
    the largest |P/P_w - 1| and the central bins the kernel pulls into the bed
    (:func:`balance`). A plateau is where they do not move with w."""
    rows = []
    for e in consistent_runs(runs, steady=False):
        r = e.run
        for w in ws:
            pr = cg.consistent(r.profiles, w)
            s = summary.flow_summary(dataclasses.replace(r, profiles=pr, summary=None))
            b = balance(pr, r.attrs["theta"])
            rows.append(_flow(e) + (w, Measured(s["I_D"], s["I_D_err"]), b[0], b[3]))
    return Table(FLOW + (C("w"), C("I_D"),
                  C("deviation", ".3f"), C("bins_at_bed")), rows)


def spread(table):
    """{result name: how far <I_D> moves over the kernel widths of :func:`widths`' ``table``
    whose kernel does not reach the bed (no central bin left out), in its errors}: (max - min
    of <I_D>) / the median of their errors; NaN with fewer than two such widths. At most 1:
    a plateau."""
    by_flow = {}
    for r in table.records():
        clear = by_flow.setdefault(r["result"], [])
        if not r["bins_at_bed"]:
            clear.append(r["I_D"])
    return {flow: (max(m.value for m in v) - min(m.value for m in v))
            / float(np.median([m.err for m in v])) if len(v) >= 2 else math.nan
            for flow, v in by_flow.items()}


def claims_of(runs, theta=params.THETA0):
    """Claims (iii), (iv) and (vii) of the paper re-stated with the consistent fields, from the
    consistent results of ``runs`` at ``theta`` (deg), per mixture and height H (d_s) the one
    averaged over the most samples: a list of lib.reports.sections.Claim whose values and
    verdicts (lib.reports.sections.verdict) are keyed by flow ((Dr, Sr), H), empty without such
    a result.

    (iii) (w, least, largest) solid fraction of the centres over the central part on a kernel
    of half the largest grain (w = D_r / 2, at least 1 d_s), which averages out the
    grain-scale layering of nu: holds within 0.05 of 0.8; (iv) (max |P/P_w - 1|,
    sum tau / sum P, tan theta) (lib.physics.claims.weight_balance): holds within 1 % in
    every central bin and with the stress ratio within 2 % of tan theta; (vii) (I_D / I_mono,
    I / I_mono) at equal pressure, against the quasi-monodisperse layer of the same height,
    both on the consistent fields: holds where lib.reports.sections.collapses; its
    ``extra['mono']`` lists the heights that have the mono layer."""
    at = {}
    for r in (e.run for e in consistent_runs(runs)):
        k = (params.mixture_key(r.attrs["Dr"], r.attrs["Sr"]), float(r.attrs["H"]))
        if (float(r.attrs["theta"]) == theta
                and (k not in at or r.profiles.n_samples > at[k].profiles.n_samples)):
            at[k] = r
    if not at:
        return []
    at = dict(sorted(at.items(), key=lambda kv: (kv[0][1], kv[0][0])))    # by height
    dens = {}
    for k, r in at.items():
        w = max(1.0, k[0][0] / 2)
        pr = cg.consistent(r.profiles, w)
        rho = cg.fields({q: getattr(pr.cg, q) for q in cg.SUMS},
                        cg.kernel_weights(pr.cg.edges, pr.y, w))["rho"]
        _, _, c = rheology.central_part(pr)
        dens[k] = (w, float(rho[c].min()), float(rho[c].max()))
    wb = {k: claims.weight_balance(r.profiles, r.attrs["theta"]) for k, r in at.items()}
    mono = {H: r for (key, H), r in at.items() if key == MONO}
    col = {}
    for (key, H), r in at.items():
        if key != MONO and H in mono:
            c = rheology.collapse(r.profiles, key[0], mono[H].profiles)
            col[key, H] = (Measured(c.I_D_ratio, c.I_D_ratio_err),
                           Measured(c.I_ratio, c.I_ratio_err))
    claim = lambda name, values, holds, **extra: sections.Claim(  # noqa: E731
        name, values, holds, sections.verdict(holds), extra)
    return [claim("iii", dens, {k: abs(lo - 0.8) <= 0.05 and abs(hi - 0.8) <= 0.05
                                for k, (_, lo, hi) in dens.items()}),
            claim("iv", wb, {k: v[0] <= 0.01 and abs(v[1] / v[2] - 1) < 0.02
                             for k, v in wb.items()}),
            claim("vii", col, {k: sections.collapses(*v) for k, v in col.items()},
                  mono=sorted(mono))]


def points(runs):
    """lib.physics.locality.Point of every usable steady run of the catalogue entries ``runs``
    (its flow summary, lib.run.summary.of; ``consistent`` when its profiles carry the
    centres' weight): what the law across heights is fitted to."""
    out = []
    for e in runs:
        if not e.steady or e.role == stopping.ROLE:     # a staircase step is no law point
            continue
        r, a, s = e.run, e.attrs, summary.of(e.run)
        out.append(locality.Point(key=params.mixture_key(a["Dr"], a["Sr"]), H=float(a["H"]),
                                  theta=float(a["theta"]), I_D=s["I_D"], I_D_err=s["I_D_err"],
                                  mu=s["mu_star"], mu_err=s["mu_star_err"],
                                  consistent=r.profiles.weight is not None))
    return out
