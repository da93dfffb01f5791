"""Every yade-batch table of the repository (campaigns/, benchmarks/, wherever it lives) parses,
every row passes validation, and campaigns/run accepts it (--dry-run exits 0). No YADE needed."""
import os
import subprocess

import pytest

from lib.campaigns import batch
from tests.conftest import ROOT


def repository_tables():
    """Paths of every *.table under ROOT, outside hidden folders, runs/ and campaigns/results/
    (results and the job lists campaigns/run writes beside them)."""
    found = []
    for folder, subdirs, files in os.walk(ROOT):
        subdirs[:] = sorted(d for d in subdirs if not d.startswith(".") and d != "runs"
                            and os.path.join(folder, d) != os.path.join(ROOT, "campaigns", "results"))
        found += [os.path.join(folder, f) for f in sorted(files) if f.endswith(".table")]
    return found


TABLES = repository_tables()


def test_the_tables_of_both_folders_are_found():
    folders = {os.path.basename(os.path.dirname(t)) for t in TABLES}
    assert {"campaigns", "benchmarks"} <= folders


@pytest.mark.parametrize("table", TABLES, ids=lambda t: os.path.relpath(t, ROOT))
def test_every_row_is_a_valid_job(table):
    rows = batch.read_table(table)
    assert rows
    # a row's result is DIR/<job_name>.h5: its description, else lib.physics.params.default_out's name
    names = [batch.job_name(r, batch.job_params(r)) for _, r in rows]
    assert len(set(names)) == len(names), "two rows give the same result file"


@pytest.mark.parametrize("table", TABLES, ids=lambda t: os.path.relpath(t, ROOT))
def test_campaigns_run_accepts_the_table(table, tmp_path):
    res = subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "campaigns", "run"), table,
                          "--out", str(tmp_path / "out"), "--dry-run"],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout[-1000:] + res.stderr[-1000:]
    assert f"{len(batch.read_table(table))} jobs:" in res.stdout
