"""The replica blocks of docs/benchmark.md: seed-to-seed scatter of the committed replicas
against their stated errors, per replica its window and widening, the error model
(lib.physics.errors) fitted to them and tested out of sample. Each function takes the chute
runs' entries of the study's catalogue (lib.study.catalogue, analysis/study_docs.load) and
returns the markdown of lib.reports.replicareports' data."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from analysis.markdown import cells  # noqa: E402
from lib.reports import replicareports  # noqa: E402

__all__ = ["replica_table", "replica_scenes", "error_model_table", "crossval_table",
           "replica_diagnostics"]

replica_scenes = replicareports.replica_scenes


def _head(*labels):
    return ["| " + " | ".join(labels) + " |", "|" + "---|" * len(labels)]


def _rows(t, compose):
    """The markdown rows of table ``t``: ``compose`` (its cells of a record, {name: text}) gives
    each row's cells."""
    return ["| " + " | ".join(compose(cells(t, r))) + " |" for r in t.records()]


def replica_table(runs):
    """Markdown of lib.reports.replicareports.scatter: scene x quantity, before and after the
    error model, then the factor by which the stated errors fall short, pooled."""
    per_scene, pooled = replicareports.scatter(runs)
    lines = _head("scene", "quantity", "R", "mean", "scatter", "stated error before",
                  "ratio before (95 %)", "χ²/dof before (expected 95 %)", "stated error after",
                  "ratio after")
    lines += _rows(per_scene, lambda c: (
        c["scene"], c["quantity"], c["R"], c["mean"], c["scatter"], c["err_before"],
        f"{c['ratio_before']} ({c['ratio_lo']}–{c['ratio_hi']})",
        f"{c['chi2_dof']} ({c['chi2_lo']}–{c['chi2_hi']})", c["err_after"], c["ratio_after"]))
    lines += ["", "Pooled over the scenes (before the error model): the factor k = √(Σχ²/Σdof) "
              "by which the stated errors fall short, with its 95 % range:", ""]
    lines += _head("quantity", "scenes", "k", "95 % range")
    lines += _rows(pooled, lambda c: (c["quantity"], c["scenes"], c["k"],
                                      f"{c['k_lo']}–{c['k_hi']}"))
    return "\n".join(lines)


def error_model_table(runs):
    """Markdown of lib.reports.replicareports.error_model: per quantity the pooled χ²/dof of the
    replicas, its bound, the floor they call for and the one in force."""
    t = replicareports.error_model(runs)
    return "\n".join(_head("quantity", "scenes", "pooled χ²/dof", "95 % upper bound",
                           "floor from the replicas", "floor in force (lib/physics/errors.py)")
                     + _rows(t, lambda c: c.values()))


def crossval_table(runs):
    """Markdown of lib.reports.replicareports.crossval: the error model tested out of sample."""
    t = replicareports.crossval(runs)
    if t is None:
        return "Needs replicas of two scenes or more."
    return "\n".join(_head("scene left out", "quantity", "ratio, no floor", "floor in force",
                           "ratio", "floor from the other scenes", "ratio out of sample")
                     + _rows(t, lambda c: c.values()))


def replica_diagnostics(runs):
    """Markdown of lib.reports.replicareports.diagnostics: per replica its window, widening,
    blocking growth, slip and bed; then across each scene's replicas the correlations."""
    per_replica, corr = replicareports.diagnostics(runs)
    lines = _head("scene", "seed", "window (t0)", "tau_vx (t0)", "widening", "blocking growth",
                  "⟨I_𝒟⟩", "⟨v_x⟩", "basal slip", "bed dip (d_s)")
    lines += _rows(per_replica, lambda c: (
        c["scene"], c["seed"], f"{c['t_from']}–{c['t_to']}", c["tau_vx"], c["widening"],
        c["blocking_growth"], c["I_D"], c["vx_mean"], c["vx_slip"], c["bed_dip"]))
    lines += [""] + _head("scene", "R", "r(⟨v_x⟩, bed dip)", "r(⟨v_x⟩, slip)",
                          "r(⟨I_𝒟⟩, slip)", "r(⟨I_𝒟⟩, bed dip)")
    lines += _rows(corr, lambda c: c.values())
    return "\n".join(lines)
