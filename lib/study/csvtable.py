"""The generated CSV tables: numbers written at the precision they carry, read back, compared.

A table's float cells are written with :data:`DIGITS` significant figures. A fit's value and its
error carry two or three significant figures of statistics; the 16th-17th digits of a float
differ between CPUs and BLAS builds (the same fit gave ...176683 on one machine and ...176713
on another), so writing them would make a generated file depend on the machine. Rounding alone
cannot make two machines agree always (a value on a rounding boundary may go either way), so
:func:`differences` compares two tables cell by cell and lets a number move by one unit in its
last written digit.
"""
from __future__ import annotations

import csv
import math

__all__ = ["DIGITS", "cell", "write", "read", "differences"]

#: significant figures of a float cell: far above any error bar's, far below float noise
DIGITS = 6


def cell(v):
    """The text of one cell: floats at :data:`DIGITS` significant figures, other values as str."""
    if isinstance(v, float):
        return f"{v:.{DIGITS}g}" if math.isfinite(v) else str(v)
    try:                                  # numpy floats and ints
        import numpy as np
        if isinstance(v, np.floating):
            return cell(float(v))
        if isinstance(v, np.integer):
            return str(int(v))
    except ImportError:                   # pragma: no cover (numpy is a dependency)
        pass
    return str(v)


def write(path, rows, fields):
    """Write ``rows`` (mappings) to the CSV ``path``: header ``fields``, then one line per row
    (a key a row lacks is an empty cell)."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(fields)
        for r in rows:
            w.writerow([cell(r.get(k, "")) for k in fields])


def read(path):
    """(fields, rows) of a CSV written by :func:`write`; rows are lists of cell strings."""
    with open(path, newline="") as f:
        table = list(csv.reader(f))
    return (table[0], table[1:]) if table else ([], [])


def _number(text):
    try:
        return float(text)
    except ValueError:
        return None


def _same_cell(a, b):
    """Equal strings, or two numbers within one unit of the last of :data:`DIGITS` figures."""
    if a == b:
        return True
    x, y = _number(a), _number(b)
    if x is None or y is None or not (math.isfinite(x) and math.isfinite(y)):
        return False
    scale = max(abs(x), abs(y))
    ulp = 10.0 ** (math.floor(math.log10(scale)) - DIGITS + 1) if scale > 0 else 0.0
    return abs(x - y) <= 1.01 * ulp


def differences(path_a, path_b):
    """Where two CSV tables differ beyond the precision they were written at: a list of
    one-line descriptions (empty when they agree). A missing file is a difference."""
    try:
        fa, ra = read(path_a)
        fb, rb = read(path_b)
    except FileNotFoundError as err:
        return [f"{err.filename}: missing"]
    if fa != fb:
        return [f"columns differ: {fa} against {fb}"]
    if len(ra) != len(rb):
        return [f"{len(ra)} rows against {len(rb)}"]
    out = []
    for i, (x, y) in enumerate(zip(ra, rb), start=1):
        for name, a, b in zip(fa, x, y):
            if not _same_cell(a, b):
                out.append(f"row {i}, {name}: {a} against {b}")
    return out
