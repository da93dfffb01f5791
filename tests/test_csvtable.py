"""Generated CSV tables are the same on every machine: written at the precision they carry and
compared at it (lib.study.csvtable), so float noise in the last digits of a fit cannot make the
generated-docs check fail."""
import os
import shutil

import numpy as np

from analysis import study_docs
from lib.study import csvtable

FIELDS = ("kind", "Dr", "n", "phi", "phi_err")


def _rows(phi):
    return [{"kind": "c", "Dr": 2.0, "n": np.int64(4), "phi": phi, "phi_err": 0.0021766127975176683}]


def test_floats_are_written_at_the_digits_they_carry(tmp_path):
    csvtable.write(tmp_path / "a.csv", _rows(np.float64(0.25818851487155836)), FIELDS)
    fields, rows = csvtable.read(tmp_path / "a.csv")
    assert fields == list(FIELDS)
    assert rows == [["c", "2", "4", "0.258189", "0.00217661"]]
    assert csvtable.cell(float("nan")) == "nan"
    assert csvtable.cell("") == ""


def test_the_last_digits_of_a_fit_do_not_make_tables_differ(tmp_path):
    # the two values one fit gave on two machines, and a value on a rounding boundary
    for x, y in ((0.0021766127975176713, 0.0021766127975176683), (0.1234565, 0.12345649999999)):
        csvtable.write(tmp_path / "a.csv", _rows(x), FIELDS)
        csvtable.write(tmp_path / "b.csv", _rows(y), FIELDS)
        assert csvtable.differences(tmp_path / "a.csv", tmp_path / "b.csv") == []


def test_a_real_change_is_a_difference(tmp_path):
    csvtable.write(tmp_path / "a.csv", _rows(0.2582), FIELDS)
    csvtable.write(tmp_path / "b.csv", _rows(0.2583), FIELDS)
    assert csvtable.differences(tmp_path / "a.csv", tmp_path / "b.csv") == [
        "row 1, phi: 0.2582 against 0.2583"]
    csvtable.write(tmp_path / "c.csv", _rows(0.2582) * 2, FIELDS)
    assert csvtable.differences(tmp_path / "a.csv", tmp_path / "c.csv") == ["1 rows against 2"]
    assert csvtable.differences(tmp_path / "a.csv", tmp_path / "none.csv")[0].endswith("missing")


def test_the_docs_check_passes_committed_tables_with_perturbed_last_digits(tmp_path):
    """Every float of the committed law tables moved in its 15th significant digit, as another
    CPU's fit would: the check's comparison of the tables still finds them current."""
    committed = study_docs.FIGDIR
    for name in ("friction_law.csv", "friction_methods.csv", "paper_table.md"):
        shutil.copy(os.path.join(committed, name), tmp_path / name)
    for name in ("friction_law.csv", "friction_methods.csv"):
        fields, rows = csvtable.read(os.path.join(committed, name))
        moved = []
        for r in rows:
            out = {}
            for k, v in zip(fields, r):
                try:
                    x = float(v)
                    out[k] = x * (1 + 3e-15) if "." in v or "e" in v else v
                except ValueError:
                    out[k] = v
            moved.append(out)
        csvtable.write(tmp_path / name, moved, fields)
    assert study_docs.generated_tables_stale(str(tmp_path), committed) == []
    # and a change at the precision of the statistics is seen
    fields, rows = csvtable.read(tmp_path / "friction_law.csv")
    i = fields.index("phi")
    rows[0][i] = f"{float(rows[0][i]) + 1e-4:.6g}"
    csvtable.write(tmp_path / "friction_law.csv", [dict(zip(fields, r)) for r in rows], fields)
    assert study_docs.generated_tables_stale(str(tmp_path), committed) == [
        os.path.relpath(os.path.join(committed, "friction_law.csv"), study_docs.ROOT)]
