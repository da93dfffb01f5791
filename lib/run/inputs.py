"""Reading result files named by a user, with a one-line reason when they cannot be read.

Every script that takes result files (analysis/, chute.py's ``init=``, ramp.py's ``source=``)
reads them through :func:`read_run` / :func:`read_ramp`, which raise :class:`BadInput` with
the file and what is wrong with it (missing, a directory, empty, not HDF5, truncated, not the
kind of result wanted) instead of h5py's traceback. :func:`report` is the one line printed,
and a script that met one exits with :data:`EXIT_BAD_INPUT` (2, as every refusal).
"""
from __future__ import annotations

import os
import re

import h5py

from lib.run import h5schema

__all__ = ["BadInput", "read_run", "read_ramp", "kind_of", "report", "EXIT_BAD_INPUT"]

#: exit status of a script given a file it cannot read (after it has used the others)
EXIT_BAD_INPUT = 2


class BadInput(ValueError):
    """``path`` cannot be used: ``reason`` says why (one line)."""

    def __init__(self, path, reason):
        super().__init__(f"{path}: {reason}")
        self.path, self.reason = os.fspath(path), reason


def _first_line(err):
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__


def _openable(path):
    """Raise BadInput unless ``path`` is an HDF5 file h5py can open."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise BadInput(path, "no such file")
    if os.path.isdir(path):
        raise BadInput(path, "a directory, not a result file")
    size = os.path.getsize(path)
    if size == 0:
        raise BadInput(path, "empty file (0 bytes)")
    try:
        with open(path, "rb") as f:
            head = f.read(8)
    except OSError as err:
        raise BadInput(path, f"cannot be read ({err.strerror})") from None
    if head != b"\x89HDF\r\n\x1a\n" and not h5py.is_hdf5(path):
        raise BadInput(path, f"not an HDF5 file ({size} bytes starting {head[:4]!r})")
    try:
        with h5py.File(path, "r"):
            pass
    except Exception as err:        # OSError, or RuntimeError from a damaged superblock
        m = re.search(r"eof = (\d+).*stored_eof = (\d+)", str(err))
        if m:
            raise BadInput(path, f"truncated HDF5 file ({m.group(1)} of {m.group(2)} bytes)") from None
        raise BadInput(path, f"damaged HDF5 file ({_first_line(err)})") from None


def kind_of(path):
    """'chute run', 'theta ramp', 'campaign table' or 'unknown' (an HDF5 file of neither);
    raises BadInput if it is no readable HDF5 file."""
    _openable(path)
    try:
        with h5schema.opened(path) as f:
            kind = f.attrs.get("kind", None)
            kind = kind.decode() if isinstance(kind, bytes) else kind
            if kind in ("theta ramp", "campaign table"):
                return kind
            if "schema_version" in f.attrs and "timeseries" in f:
                return "chute run"
            return "unknown"
    except h5schema.Unreadable as err:
        raise BadInput(path, err.reason) from None


def _wrong_kind(path, kind, want):
    if kind == "unknown":
        return BadInput(path, f"not a {want} (an HDF5 file without its attributes and datasets; "
                              f"empty or written by something else)")
    return BadInput(path, f"a {kind} file, not a {want}")


def _read(path, kind, what, reader):
    """``reader(path)`` if ``path`` is a result of ``kind`` (:func:`kind_of`), else BadInput
    saying why it is not a readable ``what``."""
    found = kind_of(path)
    if found != kind:
        raise _wrong_kind(path, found, what)
    try:
        return reader(path)
    except h5schema.Unreadable as err:
        raise BadInput(path, f"not a readable {what}: {err.reason}") from None


def read_run(path) -> h5schema.Run:
    """h5schema.read_run, or BadInput saying why ``path`` is not a readable chute result."""
    return _read(path, "chute run", "chute result", h5schema.read_run)


def read_ramp(path):
    """h5schema.read_ramp, or BadInput saying why ``path`` is not a readable theta-ramp result."""
    return _read(path, "theta ramp", "theta-ramp result", h5schema.read_ramp)


def report(script, err: BadInput):
    """The one line a script prints for a bad input file."""
    return f"{script}: {err.path}: {err.reason}"
