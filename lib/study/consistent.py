"""The weight balance of the consistent fields (lib.physics.cg) as data (lib.study.datatable):
per result, how closely the load follows the weight of the centres, and how ⟨I_D⟩ and the
balance move with the kernel width. analysis/locality_tables.py renders them.

Paper, eq. (3): in a steady uniform layer P(y) = g cos(theta) W(y), W the weight above y; with
the consistent fields this holds bin by bin (lib.physics.rheology.momentum_balance). Stresses
in rho g d_s, lengths (H, kernel widths w) in d_s, slopes in deg.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from lib.physics import cg, params, rheology
from lib.run import summary
from lib.study.datatable import Column as C, Measured, Table

__all__ = ["WIDTHS", "consistent_runs", "balance", "balances", "widths", "spread"]

#: kernel widths (d_s) at which the fields are compared: half a small grain to half the largest
WIDTHS = (0.5, 1.0, 2.0, 4.0)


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
