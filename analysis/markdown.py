"""Markdown of the generated docs: numbers with their errors, and the generated blocks of a page
(``<!-- generated:NAME -->`` ... ``<!-- /generated:NAME -->``) that analysis/study_docs.py
fills and checks. The precision of a number is lib.reports.datatable's (:func:`pm`, :func:`cell`)."""
import math
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from lib.reports.datatable import Measured, decimals, number  # noqa: E402

__all__ = ["pm", "cell", "cells", "claim_row", "fill", "hand_numbers"]


def pm(x, e, digits=2):
    """'x ± e' with ``digits`` significant figures on the error's scale; '–' for NaN."""
    if x is None or not math.isfinite(x):
        return "–"
    if e is None or not math.isfinite(e) or e <= 0:
        return f"{x:.4g}"
    d = decimals(e, digits)
    return f"{x:.{d}f} ± {e:.{d}f}"


def cell(v, fmt="g"):
    """The markdown of one cell of a lib.reports.datatable.Table: a Measured number as
    :func:`pm`, a bool as yes / no, a tuple as its items joined by ', ', a number by its
    column's format spec ``fmt``, None or NaN as '–', a label as it is."""
    if isinstance(v, Measured):
        return pm(v.value, v.err)
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, tuple):
        return ", ".join(cell(x, fmt) for x in v)
    if v is None or isinstance(v, (int, float)):
        return number(v, fmt)
    return str(v)


def cells(table, record):
    """{column name: markdown} of one record (lib.reports.datatable.Table.records) of ``table``."""
    return {c.name: cell(record[c.name], c.fmt) for c in table.columns}


def claim_row(claim, measure, cells_, verdict, failed=()):
    """A row of a claims table: the claim, what measures it, the measure per flow
    (``cells_``), the verdict (lib.reports.sections.verdict) and, when it holds only partly, the
    flows where it fails (``failed``, names)."""
    fails = f": fails for {', '.join(failed)}" if verdict == "partly" and failed else ""
    return f"| {claim} | {measure} | {'; '.join(cells_) or '–'} | {verdict}{fails} |"


def fill(text, name, body):
    """``text`` with the block ``name`` replaced by ``body``; ValueError if it has no block."""
    begin, end = f"<!-- generated:{name} -->", f"<!-- /generated:{name} -->"
    pattern = re.compile(re.escape(begin) + r".*?" + re.escape(end), re.S)
    if not pattern.search(text):
        raise ValueError(f"no block {begin} ... {end}")
    return pattern.sub(lambda _: f"{begin}\n{body}\n{end}", text)


def hand_numbers(text):
    """Decimal numbers outside generated blocks and code of a markdown text (lines)."""
    text = re.sub(r"<!-- generated:([\w-]+) -->.*?<!-- /generated:\1 -->", "", text, flags=re.S)
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    text = re.sub(r"`[^`]*`", "", text)
    return [ln for ln in text.splitlines() if re.search(r"\d\.\d", ln)]
