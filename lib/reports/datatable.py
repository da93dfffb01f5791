"""A generated table as data: named columns, rows of typed cells, a few summary numbers.

The study's tables (lib.reports.sections) are computed as :class:`Table` values; analysis/ renders
them as markdown and writes the long ones as CSV (:func:`write_csv`). A cell is one of

- a :class:`Measured` number (a value with its standard error, in the column's units),
- a float, int or bool, written with its column's format spec (:attr:`Column.fmt`),
- a short label (str), a tuple of numbers (a series, each written with the column's spec),
- None: nothing to show (not measured, no such run).

Precision: a measured value carries the two significant figures of its error
(:func:`decimals`); a plain float the decimals its column states. That one rule writes the
markdown (analysis/markdown.pm) and the CSVs, whose numbers then do not depend on the last
bits of a machine's floats.
"""
from __future__ import annotations

import dataclasses
import math
import typing

from lib.study import csvtable

__all__ = ["Measured", "Column", "Table", "decimals", "number", "write_csv"]


@dataclasses.dataclass(frozen=True)
class Measured:
    """A value and its standard error (same units; err NaN or <= 0: no error stated)."""

    value: float
    err: float = math.nan


@dataclasses.dataclass(frozen=True)
class Column:
    """A column: its ``name`` (the CSV header, the key of a row's record) and ``fmt``, the
    format spec its plain floats are written with ('.2f'; 'g' by default)."""

    name: str
    fmt: str = "g"


@dataclasses.dataclass(frozen=True)
class Table:
    """``columns`` (tuple of :class:`Column`), ``rows`` (tuple of tuples of cells, one per
    column) and ``summary``, the few numbers the text around the table states."""

    columns: tuple
    rows: tuple
    summary: typing.Mapping = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "columns", tuple(
            c if isinstance(c, Column) else Column(*c) if isinstance(c, tuple) else Column(c)
            for c in self.columns))
        object.__setattr__(self, "rows", tuple(tuple(r) for r in self.rows))
        bad = [r for r in self.rows if len(r) != len(self.columns)]
        if bad:
            raise ValueError(f"table: a row of {len(bad[0])} cells for {len(self.columns)} columns")

    @property
    def names(self):
        """The column names, in order."""
        return tuple(c.name for c in self.columns)

    def records(self):
        """The rows as {column name: cell}."""
        return [dict(zip(self.names, r)) for r in self.rows]

    def column(self, name):
        """The cells of the column ``name``, a list."""
        i = self.names.index(name)
        return [r[i] for r in self.rows]

    def fmt(self, name):
        """The format spec of the column ``name``."""
        return self.columns[self.names.index(name)].fmt

    def __len__(self):
        return len(self.rows)


def decimals(err, digits=2):
    """Decimals that show ``digits`` significant figures of the error ``err`` (at most 6):
    the precision a value with that error carries."""
    return min(max(0, digits - 1 - int(math.floor(math.log10(err)))), 6)


def number(x, fmt="g"):
    """The text of a plain number: ``fmt`` applied, '–' for None or a NaN."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return f"{x:{fmt}}"


def _csv_cells(column, v):
    """{header: text} of one cell: a Measured number is two columns, name and name_err,
    rounded to the decimals of its error."""
    name = column.name
    if isinstance(v, Measured):
        x, e = float(v.value), float(v.err)
        if math.isfinite(x) and math.isfinite(e) and e > 0:
            d = decimals(e)
            return {name: f"{x:.{d}f}", name + "_err": f"{e:.{d}f}"}
        return {name: csvtable.cell(x) if math.isfinite(x) else "", name + "_err": ""}
    if v is None:
        return {name: ""}
    if isinstance(v, bool):
        return {name: "yes" if v else "no"}
    if isinstance(v, tuple):
        return {name: " ".join(_csv_cells(column, x)[name] for x in v)}
    if isinstance(v, float):
        return {name: f"{v:{column.fmt}}" if math.isfinite(v) else ""}
    return {name: str(v)}


def write_csv(table, path):
    """Write ``table`` to the CSV ``path`` (lib.study.csvtable.write): one header per column,
    two (name, name_err) for a column of Measured numbers."""
    rows = [{k: v for c, cell in zip(table.columns, r) for k, v in _csv_cells(c, cell).items()}
            for r in table.rows]
    fields = []
    for c in table.columns:
        measured = any(isinstance(r[table.names.index(c.name)], Measured) for r in table.rows)
        fields += [c.name, c.name + "_err"] if measured else [c.name]
    csvtable.write(path, rows, fields)
