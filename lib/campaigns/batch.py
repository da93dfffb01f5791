"""yade-batch parameter tables: reading them as YADE does, and naming their jobs' results.

Table format (``yade.utils.TableParamReader``): ``#`` starts a comment; the first non-empty line
holds the column names; each further line is one job, values separated by blanks; ``=`` repeats
the value of the line above; ``*`` means the parameter's default; columns starting with ``!``
are environment settings for yade-batch (``!OMP_NUM_THREADS``), not parameters; a
``description`` column names the job.

YADE's own reader evaluates each value as a Python expression in the ``math`` namespace: a
table given straight to yade-batch is code, to be trusted like a script. This module's readers
do not evaluate anything (:func:`cell_value`): a value is a number, a quoted string, True or
False, a name or function of ``math`` (pi, sqrt) or arithmetic on those; anything else is
refused before any job starts, and campaigns/run gives YADE only the values it read, written
out. yade-batch puts ``!`` values into a shell line unquoted: they must be plain words
(:func:`check_env_columns`).
"""
from __future__ import annotations

import ast
import math
import operator
import os
import re

from lib.physics import contact, params
from lib.study import cost

__all__ = ["read_table", "job_params", "job_name", "table_row", "result_name", "write_table",
           "cost_left", "cell_value", "check_env_columns", "shell_word",
           "table_path", "table_sources"]


def read_table(path):
    """[(line number, {column: text})] of a table, with ``=`` resolved."""
    rows, header, previous = [], None, {}
    with open(path) as f:
        for number, line in enumerate(f, start=1):
            text = line.split("#", 1)[0].strip()
            if not text:
                continue
            cells = text.split()
            if header is None:
                twice = sorted({c for c in cells if cells.count(c) > 1})
                if twice:
                    raise ValueError(f"{path}:{number}: column(s) {', '.join(twice)} given twice")
                header = cells
                continue
            if len(cells) != len(header):
                raise ValueError(f"{path}:{number}: {len(cells)} values for {len(header)} columns")
            row = {}
            for col, val in zip(header, cells):
                if val == "=":
                    if col not in previous:
                        raise ValueError(f"{path}:{number}: '=' in column {col} of the first job")
                    val = previous[col]
                row[col] = val
            previous = row
            rows += [(number, r) for r in _replicated(path, number, row)]
    if header is None:
        raise ValueError(f"{path}: no column names")
    return rows


def _replicated(path, number, row):
    """The rows a ``replicas`` column asks for: R copies of ``row`` with seeds seed, seed+1,
    ... seed+R-1 (seed 1 when not given), each its own job and result (a ``description``
    gains ``-seed<N>``); lib.study.aggregate.combine_replicas combines them afterwards. Replicas
    are independent scenes that a cluster runs at once: R of them averaged for T each have
    the noise error of one run of R T, and divide by sqrt(R) the seed-to-seed scatter (the
    error floor of lib.physics.errors), which no single run, however long, reduces (docs/benchmark.md)."""
    if "replicas" not in row:
        return [row]
    text = row["replicas"]
    try:
        count = int(text)
    except ValueError:
        count = 0
    if count < 1 or str(count) != text:
        raise ValueError(f"{path}:{number}: replicas={text!r} must be a whole number >= 1")
    base = {k: v for k, v in row.items() if k != "replicas"}
    try:
        seed0 = int(base.get("seed", "1")) if base.get("seed", "*") != "*" else 1
    except ValueError:
        raise ValueError(f"{path}:{number}: replicas need a whole seed, not "
                         f"seed={base['seed']!r}") from None
    out = []
    for k in range(count):
        r = dict(base, seed=str(seed0 + k))
        if count > 1 and r.get("description", "*") != "*":
            r["description"] = f"{r['description']}-seed{seed0 + k}"
        out.append(r)
    return out


_NUMBERS = {k: v for k, v in vars(math).items() if isinstance(v, float)}      # pi, e, tau, inf
_FUNCTIONS = {k: getattr(math, k) for k in ("sqrt", "exp", "log", "log10", "sin", "cos", "tan",
                                              "asin", "acos", "atan", "radians", "degrees",
                                              "fabs", "floor", "ceil")}
_OPERATORS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
              ast.Div: operator.truediv, ast.FloorDiv: operator.floordiv, ast.Mod: operator.mod,
              ast.Pow: lambda a, b: float(a) ** float(b), ast.USub: operator.neg,
              ast.UAdd: operator.pos}


def cell_value(text):
    """The value of a table cell ``text``, read without evaluating it as Python: a number, a
    quoted string, True/False, a number or function of ``math`` (``pi``, ``sqrt(2)``), or
    ``+ - * / // % **`` on those. ValueError otherwise (``__import__('os')...`` included)."""
    def number(node):
        v = value(node)
        if isinstance(v, str):
            raise ValueError("arithmetic is on numbers only")
        return v

    def value(node):
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float, str, bool)):
            return node.value
        if isinstance(node, ast.Name) and node.id in _NUMBERS:
            return _NUMBERS[node.id]
        if isinstance(node, ast.UnaryOp) and type(node.op) in _OPERATORS:
            return _OPERATORS[type(node.op)](number(node.operand))
        if isinstance(node, ast.BinOp) and type(node.op) in _OPERATORS:
            return _OPERATORS[type(node.op)](number(node.left), number(node.right))
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                and node.func.id in _FUNCTIONS and not node.keywords):
            return _FUNCTIONS[node.func.id](*[number(a) for a in node.args])
        raise ValueError("not a number, a quoted string or arithmetic on them (table values "
                         "are read, not run)")
    try:
        return value(ast.parse(text.strip(), mode="eval").body)
    except SyntaxError as err:
        raise ValueError(f"not a value ({err.msg})") from None
    except (ArithmeticError, TypeError, ValueError) as err:
        if isinstance(err, ValueError) and str(err).startswith(("not a", "arithmetic")):
            raise
        raise ValueError(f"{type(err).__name__}: {err}") from None


#: what yade-batch can put into its unquoted ``sh -c`` line: no blank, quote or shell sign
_SHELL_WORD = re.compile(r"[A-Za-z0-9_./+,:=@%-]+")
#: the ``!`` columns a chute table may set (an environment variable; yade-batch's !EXEC,
#: !SCRIPT, !AFFINITY and !COUNT choose what runs, campaigns/run does that)
_ENV_NAME = re.compile(r"![A-Za-z_][A-Za-z0-9_]*")


def shell_word(text):
    """True if ``text`` reaches a shell unchanged when unquoted (letters, digits, ``_./+,:=@%-``)."""
    return bool(_SHELL_WORD.fullmatch(text))


def check_env_columns(row):
    """Refuse (ParamError) a ``!`` column of ``row`` that yade-batch would run or pass to its
    shell unsafely: a name other than an environment variable's, one of its job-choosing
    columns, or a value that is not a :func:`shell_word`."""
    for col, text in row.items():
        if not col.startswith("!"):
            continue
        if not _ENV_NAME.fullmatch(col) or col in ("!EXEC", "!SCRIPT", "!AFFINITY", "!COUNT"):
            raise params.ParamError(f"column {col!r}: a ! column sets an environment variable "
                                    f"(e.g. !OMP_NUM_THREADS); this one is not allowed")
        if not shell_word(text):
            raise params.ParamError(f"{col}={text!r}: may hold only letters, digits and _./+,:=@%-")


def table_path(path):
    """Refuse (ValueError) a path that a yade-batch table cannot hold as a value: blanks split
    a cell, ``#`` starts a comment."""
    if any(ch.isspace() or ch == "#" for ch in path):
        raise ValueError(f"{path!r} must not contain blanks or '#' (it goes into a "
                         f"yade-batch table)")


def job_params(row):
    """Validated chute parameters of one table row (``!`` columns and ``description`` ignored):
    every range and relation of lib.physics.params.validate, and the contact calibration
    (lib.physics.contact.calibrate: e must be reachable at dtFrac), so that a table is refused before
    any of its jobs starts, as chute.py would refuse the row. Values are read by
    :func:`cell_value`, never run; ``!`` columns are checked by :func:`check_env_columns`."""
    check_env_columns(row)
    values = {}
    for col, text in row.items():
        if col.startswith("!") or col == "description" or text == "*":
            continue
        try:
            values[col] = cell_value(text)
        except ValueError as err:
            raise params.ParamError(f"{col}={text!r} is refused: {err}") from None
    p = params.validate(params.defaults(values))
    contact.checked_calibration(p["e"], p["kn"], p["ktkn"], p["dtFrac"], p["Dr"])
    return p


def job_name(row, p):
    """Name of a row's result (file DIR/<name>.h5): its ``description`` if it has one (a fixed
    name other tables can refer to), else the file name lib.physics.params.default_out gives the row's
    validated parameters ``p``."""
    if row.get("description", "*") != "*":
        name = row["description"]
        if not all(ch.isalnum() or ch in "-_.+" for ch in name):
            raise params.ParamError(f"description={name!r} may hold only letters, digits, -_.+")
        return name
    return os.path.basename(params.default_out(p))[:-3]


def table_row(p):
    """The table row (column -> text) of parameter values ``p`` (a job's ``params``): each
    value as the Python expression YADE evaluates, ``description`` (a name) as it is."""
    return {k: (str(v) if k == "description" else repr(v)) for k, v in p.items()}


def result_name(p):
    """The result file name (``<name>.h5``) campaigns/run gives a row of parameter values
    ``p`` (a job's ``params``): :func:`job_name` of the row written out."""
    row = table_row(p)
    return job_name(row, job_params(row)) + ".h5"


def write_table(path, rows):
    """Write rows (list of {column: text}) with the union of their columns, in first-seen order."""
    cols = []
    for row in rows:
        cols += [c for c in row if c not in cols]
    for row in rows:
        for c in cols:
            if any(ch.isspace() for ch in row.get(c, "*")):
                raise ValueError(f"table values cannot contain blanks: {c}={row[c]!r}")
    tmp = f"{path}.tmp"
    with open(tmp, "w") as f:
        f.write(" ".join(cols) + "\n")
        for row in rows:
            f.write(" ".join(row.get(c, "*") for c in cols) + "\n")
    os.replace(tmp, path)


def cost_left(p, path, rate=cost.RATE):
    """Seconds on one core still to pay for the chute job ``p`` whose result is ``path``:
    :func:`job_cost` less the share its checkpoint has done (lib.campaigns.sitting.left_fraction)."""
    from lib.run import h5schema
    from lib.campaigns import sitting
    return cost.job_cost(p, rate)[2] * sitting.left_fraction(h5schema.checkpoint_time(path), p["tEnd"])


def table_sources(table, directory):
    """Paths of the results in ``directory`` of the campaign table's rows at a slope the
    friction methods start from (lib.study.frictionmethods.is_start_slope): the laws' sources, as
    far as they are there."""
    from lib.study import frictionmethods
    out = []
    for _, row in read_table(table):
        p = job_params(row)
        path = os.path.join(directory, job_name(row, p) + ".h5")
        if frictionmethods.is_start_slope(p["theta"]) and os.path.exists(path):
            out.append(path)
    return out
