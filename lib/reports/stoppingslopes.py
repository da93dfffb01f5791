"""Where the layers stop, as data (lib.reports.datatable): per layer (mixture, H, L) the slope
it stops at and the one it flows at (lib.study.stopping.brackets), against the slope under
which a local law stops every layer, arctan(phi) (paper, eq. 7 at I_D = 0). analysis/
locality_tables.py renders it beside the law across heights.

A local law mu* = phi + b I_D lets a layer of any height flow where tan(theta) > phi. A layer
that stops at a slope whose tangent exceeds phi by more than twice phi's error stops where the
law says it flows: the stopping height of thin layers (Pouliquen 1999), a finite-size effect
that the local law, measured on flowing layers, does not hold. Slopes in deg, H and L in d_s.
"""
from __future__ import annotations

import math

from lib.physics import locality, params
from lib.reports.datatable import Column as C, Measured, Table
from lib.study import stopping

__all__ = ["Z_ABOVE", "arctan_deg", "stopping_slopes"]

#: standard errors of phi by which a stop must lie above the law's arctan(phi) to be called so
Z_ABOVE = 2.0


def arctan_deg(phi, phi_err=math.nan):
    """Measured (deg): the slope whose tangent is the friction coefficient ``phi``, its error
    from ``phi_err`` (d arctan(phi) / d phi = 1 / (1 + phi^2))."""
    return Measured(math.degrees(math.atan(phi)), math.degrees(phi_err / (1.0 + phi * phi)))


def _z(theta, law):
    """tan(theta) less the law's phi, in phi's errors."""
    return (math.tan(math.radians(theta)) - law.phi) / law.phi_err


def _verdict(b, law):
    """The stop of Bracket ``b`` against its ``law`` (lib.physics.locality.Law): where it
    stops above the law's arctan(phi) by more than Z_ABOVE of phi's errors, the layer stops
    where the law flows; where it flows that far below, it flows where the law stops; else its
    stop is the law's."""
    also = (f"; also stopped at {', '.join(f'{t:g}' for t in b.stopped_higher)}° from "
            f"another start" if b.stopped_higher else "")
    if math.isnan(b.stops):
        return "no stop seen" + also
    if law is None:
        return "no law" + also
    if _z(b.stops, law) > Z_ABOVE:
        return "stops where the law flows" + also
    if _z(b.flows, law) < -Z_ABOVE:
        return "flows where the law stops" + also
    return "at the law's stop" + also


def stopping_slopes(entries, points):
    """Table of every layer of the catalogue entries ``entries`` (chute runs: the staircases
    of campaigns/stopping and every other run of those layers) that flowed steadily: the
    lowest slope it flowed at, the highest it stopped at when started from a flow, the slopes
    between where it still flowed at its cap (not steady), the law's arctan(phi) (deg, with
    its error) at its height, or over all heights ('all') where the height has one slope
    (lib.physics.locality fits of the law points ``points``, its Point list), and the verdict. Layers whose mixture has no law points are left out; summary:
    ``layers`` with a stop seen, ``above`` those that stop where their height's law flows."""
    fits = {loc.key: loc for loc in locality.locality(points)}
    rows, seen, above = [], 0, 0
    for b in stopping.brackets(entries):
        loc = fits.get(b.key)
        if loc is None:
            continue
        law = loc.per.get(b.H) or loc.one
        verdict = _verdict(b, law)
        seen += not math.isnan(b.stops)
        above += verdict.startswith("stops where the law flows")
        rows.append((params.mixture_name(*b.key), b.H, b.L, b.flows,
                     None if math.isnan(b.stops) else b.stops, b.slowing,
                     arctan_deg(law.phi, law.phi_err) if law else None,
                     "H" if law is not None and b.H in loc.per else "all", verdict,
                     b.steady_name, b.stop_name))
    cols = (C("mixture"), C("H", "g"), C("L", "g"), C("flows_at", "g"), C("stops_at", "g"),
            C("slowing_at", "g"), C("arctan_phi"), C("law_of"), C("verdict"),
            C("steady_result"), C("stop_result"))
    return Table(cols, rows, {"layers": seen, "above": above})
