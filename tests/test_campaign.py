"""campaigns/run on small tables: failures are listed and make it exit 1, complete jobs are
skipped on a second run, failed results are kept aside, bad tables are refused up front."""
import os
import subprocess

import pytest

from lib.campaigns import batch
from lib.run import h5schema
from tests.conftest import ROOT

pytestmark = pytest.mark.yade

RUN = os.path.join(ROOT, "campaigns", "run")


def campaign(table, out, *extra):
    return subprocess.run(["/usr/bin/python3", RUN, str(table), "--out", str(out), *extra],
                          capture_output=True, text=True, timeout=600, cwd=ROOT)


def test_read_table_resolves_repeats_and_ignores_comments(tmp_path):
    t = tmp_path / "t.table"
    t.write_text("# c\ntheta  H  !OMP_NUM_THREADS\n20 10 1  # first\n\n= 12 =\n")
    rows = batch.read_table(t)
    assert rows == [(3, {"theta": "20", "H": "10", "!OMP_NUM_THREADS": "1"}),
                    (5, {"theta": "20", "H": "12", "!OMP_NUM_THREADS": "1"})]
    assert batch.job_params(rows[1][1])["H"] == 12


def test_smoke_table_then_a_failing_job(tmp_path):
    out = tmp_path / "camp"
    res = campaign(os.path.join(ROOT, "campaigns", "smoke.table"), out)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    done = sorted(f for f in os.listdir(out) if f.endswith(".h5"))
    assert len(done) == 2
    assert all(h5schema.read_run(out / f).attrs["status"] == "complete" for f in done)
    from lib.study import catalogue                 # the role column: a root attribute
    roles = {e.name: (e.attrs["role"], e.role) for e in catalogue.read(str(out))}
    assert sorted(roles.values()) == [("", "replica"), ("profile", "profile")], roles
    agg = subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "campaigns", "aggregate"),
                          str(out)], capture_output=True, text=True, cwd=ROOT)
    assert agg.returncode == 0, agg.stderr
    from lib.study import aggregate
    rows = aggregate.read_csv(out / "summary.csv")
    assert sorted(r["name"] + ".h5" for r in rows) == done
    assert all(r["I_D"] > 0 and r["I_D_err"] > 0 for r in rows)
    table = h5schema.read_table(out / "summary.h5")
    assert list(table) == list(aggregate.COLUMNS) and len(table["I_D"]) == 2

    # a table with one of those jobs again and one that breaks (kn far too soft)
    t = tmp_path / "mixed.table"
    t.write_text("Dr Sr theta H L detectSteady tEnd tAvg sampleEvery kn seed\n"
                 "2 0.5 22 6 15 0 4 2 0.1 1e4 1\n"
                 "1 0 22 12 20 0 40 10 0.5 100 3\n")
    res = campaign(t, out)
    assert res.returncode == 1
    assert "1 already complete, 1 to run" in res.stdout
    assert "FAILED chute-Dr1-Sr0-theta22-H12-seed3" in res.stderr and "overlap" in res.stderr
    res = campaign(t, out)                      # again: the failed result is kept, job re-run
    assert res.returncode == 1
    assert len(os.listdir(out / "failed")) == 1
    logs = sorted(os.listdir(out / "logs"))     # and so is the first attempt's log
    tries = [f for f in logs if f.startswith("chute-Dr1-Sr0-theta22-H12-seed3")]
    assert len(tries) == 2 and "overlap" in (out / "logs" / tries[0]).read_text()


def test_bad_row_is_refused_before_anything_runs(tmp_path):
    t = tmp_path / "bad.table"
    t.write_text("theta H\n20 30\n60 30\n")
    res = campaign(t, tmp_path / "c")
    assert res.returncode == 2
    assert "bad.table:3" in res.stderr and "theta=60" in res.stderr
    assert not (tmp_path / "c").exists()


@pytest.mark.parametrize("text, words", [
    ("e dtFrac\n0.1 0.1\n1e-6 0.1\n", ["bad.table:3", "e=1e-06 is outside", "at dtFrac=0.1"]),
    ("theta theta\n20 25\n", ["bad.table:1", "theta given twice"]),
])
def test_rows_are_checked_with_the_calibration_before_any_job(tmp_path, text, words):
    t = tmp_path / "bad.table"
    t.write_text(text)
    res = campaign(t, tmp_path / "c")
    assert res.returncode == 2, res.stdout + res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    for w in words:
        assert w in res.stderr
    assert not (tmp_path / "c").exists()


def test_differing_params_sees_changed_defaults():
    from lib.physics import params
    p = params.validate(params.defaults({"detectSteady": 1, "tEnd": 1000}))
    old = dict(p, steadyWindow=50.0, out="x.h5", resume=1)
    assert params.differing_params(old, p) == {"steadyWindow": (50.0, p["steadyWindow"])}
    legacy = {k: v for k, v in p.items() if k != "timing"}          # made before `timing`
    assert params.differing_params(legacy, p) == {}
    fixed = params.validate(params.defaults({"tEnd": 1000, "detectSteady": 0}))        # no detection: its settings
    assert params.differing_params(dict(fixed, steadyWindow=50.0, steadyTol=0.02), fixed) == {}


def test_a_start_state_committed_elsewhere_is_the_same_start():
    """A result records init= absolute: in a fresh clone at /tmp/clone the committed row that
    continues campaigns/results/paper/a.h5 is complete, not 'with other parameters'."""
    from lib.physics import params
    here = "/tmp/clone/campaigns/results/paper/a.h5"
    p = params.validate(params.defaults({"init": here, "tEnd": 1000}))
    made = dict(p, init="/work/main/campaigns/results/paper/a.h5")
    assert params.differing_params(made, p) == {}
    assert params.differing_params(dict(p, init="/work/main/runs/scratch/a.h5"), p) == {
        "init": ("/work/main/runs/scratch/a.h5", here)}          # another folder: another start
    assert params.differing_params(dict(p, init=""), p) == {"init": ("", here)}
    assert params.same_result_path("a/b/c.h5", "x/b/c.h5") and params.same_result_path("", "")
    assert not params.same_result_path("a/b/c.h5", "") and not params.same_result_path("b/c.h5", "c.h5")


def test_a_description_names_the_result(tmp_path):
    t = tmp_path / "named.table"
    t.write_text("description theta\nmy-run 20\nbad/name 21\n")
    res = campaign(t, tmp_path / "c", "--dry-run")
    assert res.returncode == 2 and "bad/name" in res.stderr
    t.write_text("description theta\nmy-run 20\n")
    res = campaign(t, tmp_path / "c", "--dry-run")
    assert res.returncode == 0 and "would run my-run" in res.stdout


def test_a_replicas_column_expands_a_row_into_seeds(tmp_path):
    t = tmp_path / "r.table"
    t.write_text("description Dr Sr seed replicas\nmix 3 0.5 5 3\nmono 1 0 * 1\n")
    rows = batch.read_table(t)
    assert [(n, r["description"], r["seed"]) for n, r in rows] == [
        (2, "mix-seed5", "5"), (2, "mix-seed6", "6"), (2, "mix-seed7", "7"), (3, "mono", "1")]
    assert "replicas" not in rows[0][1]
    assert batch.job_params(rows[1][1])["seed"] == 6
    t.write_text("Dr replicas\n3 0\n")
    with pytest.raises(ValueError, match="replicas='0' must be a whole number"):
        batch.read_table(t)
