"""The error model: how a single run's stated errors are made to cover run-to-run scatter.

A chute run's errors start as block errors of its averaging window (lib.stats), widened for
the flow's correlation time (lib.profiles.widen_errors). Whether that covers the scatter
between independent runs of one scene is measured with replicas (docs/benchmark.md,
"Seed-to-seed scatter"); :func:`honest` applies the correction that measurement chose, in one
place, to every error of a flow summary (lib.summary).
"""
from __future__ import annotations

__all__ = ["MODEL", "honest"]

#: name of the model in force, stored with every summary (``/summary`` attribute error_model)
MODEL = "correlation-widened blocks"


def honest(summary: dict, attrs: dict) -> dict:
    """``summary`` with its ``*_err`` entries through the error model (today: unchanged)."""
    return dict(summary)
