"""Hostile input and odd platforms without YADE: damaged results to every folder reader, table
cells that are code, deadlines in the past, contradictory calibration limits, checkpoints that
lack a record. Each is refused or reported in one line, and nothing committed is changed."""
import os
import shutil
import subprocess
import sys
import time

import pytest

from lib import h5schema, inputs, results
from tests.conftest import ROOT

#: a committed result (compressed arrays, a summary, a final configuration)
COMMITTED = os.path.join(ROOT, "campaigns", "results", "paper", "chute-Dr1-Sr0-theta17-H30-seed1.h5")
GOOD = os.path.join(ROOT, "campaigns", "results", "paper", "chute-Dr1-Sr0-theta17-H30-seed2.h5")


def damage(path):
    """Overwrite 3000 bytes of ``path`` from byte 10000 (a bad copy or disk, not a truncation)."""
    with open(path, "r+b") as f:
        f.seek(10000)
        f.write(b"Z" * 3000)


def tool(name, *args, **kw):
    return subprocess.run(["/usr/bin/python3", os.path.join(ROOT, *name.split("/")),
                           *map(str, args)], capture_output=True, text=True, timeout=300,
                          cwd=ROOT, **kw)


def one_line(res, prefix, *words):
    """The one stderr line starting with ``prefix`` holds ``words``; no traceback."""
    assert "Traceback" not in res.stderr, res.stderr[-3000:]
    lines = [ln for ln in res.stderr.splitlines() if ln.startswith(prefix)]
    assert len(lines) == 1, res.stderr
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


@pytest.fixture
def folder(tmp_path):
    """A results folder with one good and one damaged (overwritten) result."""
    d = tmp_path / "res"
    d.mkdir()
    shutil.copyfile(GOOD, d / "good.h5")
    shutil.copyfile(COMMITTED, d / "bad.h5")
    damage(d / "bad.h5")
    return d


def test_a_damaged_result_is_one_clear_exception_of_every_reader(folder):
    bad = str(folder / "bad.h5")
    for read in (h5schema.read_run, h5schema.read_final):
        with pytest.raises(h5schema.Unreadable, match="damaged"):
            read(bad)
    with pytest.raises(inputs.BadInput, match="bad.h5: damaged HDF5 file"):
        inputs.read_run(bad)
    assert results.run_status(bad).startswith("failed: unreadable result")
    assert [e.path for e in results.unreadable(folder)] == [bad]


def test_aggregate_names_a_damaged_result_and_writes_nothing(folder):
    res = tool("campaigns/aggregate", folder)
    assert res.returncode == 2, res.stdout + res.stderr
    one_line(res, f"campaigns/aggregate: {folder / 'bad.h5'}: ", "damaged HDF5 file")
    assert not (folder / "summary.csv").exists() and not (folder / "summary.h5").exists()


def test_keep_reports_a_damaged_result_brings_the_others_and_its_watch_goes_on(folder, tmp_path):
    dest = tmp_path / "kept"
    res = tool("campaigns/keep", folder, "--into", dest)
    assert res.returncode == 2, res.stdout + res.stderr
    one_line(res, f"keep: {folder / 'bad.h5'}: ", "damaged HDF5 file", "neither brought")
    assert sorted(os.listdir(dest)) == ["good.h5"]
    # a watch: the damaged file is reported once, a result that ends later is still brought
    pid = int(subprocess.run(["sh", "-c", "sleep 4 >/dev/null & echo $!"], capture_output=True,
                             text=True).stdout)          # not our child: no zombie stays alive
    watch = subprocess.Popen(["/usr/bin/python3", os.path.join(ROOT, "campaigns", "keep"),
                              str(folder), "--into", str(dest), "--watch", "0.5", "--while-pid",
                              str(pid)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True, cwd=ROOT)
    time.sleep(1.5)
    shutil.copyfile(GOOD, folder / "later.h5")
    try:
        out, err = watch.communicate(timeout=60)
    finally:
        watch.kill()
    assert watch.returncode == 2, out + err
    assert err.count("bad.h5") == 1 and "Traceback" not in err
    assert sorted(os.listdir(dest)) == ["good.h5", "later.h5"]


WRITE_UNDER_LIMIT = """
import os, resource, sys
sys.path.insert(0, {root!r})
from lib import runfiles
from tests.test_analysis import bagnold_run
run = bagnold_run(20)[0]                    # a 60 kB result
resource.setrlimit(resource.RLIMIT_FSIZE, (20 * 1024, resource.RLIM_INFINITY))
try:
    runfiles.write_result({out!r}, run, overwrite=False)
except runfiles.WriteFailure as err:
    print(err)
    sys.exit(5)
"""


def test_a_file_size_limit_is_a_write_failure_not_a_crash(tmp_path):
    # EFBIG while HDF5 wrote the file crashed the process (exit 139) after its tracebacks
    out = tmp_path / "r.h5"
    res = subprocess.run([sys.executable, "-c", WRITE_UNDER_LIMIT.format(
        root=ROOT, out=str(out))], capture_output=True, text=True, timeout=120)
    assert res.returncode == 5, res.stdout + res.stderr[-3000:]
    assert res.stdout.strip() == f"the result {out} could not be written (File too large)"
    assert "Traceback" not in res.stderr and os.listdir(tmp_path) == []


@pytest.mark.parametrize("name, words", [("EIO", "Input/output error"),
                                         ("EDQUOT", "Disk quota exceeded")])
def test_other_write_errors_are_write_failures(tmp_path, monkeypatch, name, words):
    from lib import runfiles
    monkeypatch.setenv(runfiles.FAIL_WRITE_ENV, name)
    with pytest.raises(runfiles.WriteFailure, match=f"could not be written \\({words}: injected"):
        runfiles.guarded_write(str(tmp_path / "r.h5"), lambda: pytest.fail("written"), 0)


@pytest.mark.parametrize("dt_frac", [1e-6, 1e-5, 3e-5])
def test_a_tiny_dtfrac_gets_one_consistent_refusal(dt_frac):
    # was: "e must be in [1, 1)" and "dtFrac must be in (0, 0.153]", 1e-6 being inside
    from lib import batch, contact, params
    with pytest.raises(params.ParamError) as got:
        batch.job_params({"dtFrac": repr(dt_frac)})
    assert str(got.value) == (f"dtFrac={dt_frac:g} is outside [0.001, 0.3] (time step as a "
                              f"fraction of the small-small contact time t_c)")
    with pytest.raises(contact.CalibrationError, match=f"dtFrac={dt_frac:g} is too small to "
                                                       f"calibrate e=0.5: a collision lasts"):
        contact.calibrate(0.5, 1e5, 0.5, dt_frac, 3.0)


def test_a_deadline_that_just_passed_is_refused_before_anything(tmp_path):
    import datetime
    now = datetime.datetime.now()
    ago = now - datetime.timedelta(minutes=10)
    if ago.date() != now.date():
        pytest.skip("ten minutes ago was yesterday")
    for until, words in ((f"{ago:%H:%M}", f"--until='{ago:%H:%M}' has passed"),
                         ("noon", "--until='noon': give a local time HH:MM")):
        res = tool("campaigns/run", os.path.join(ROOT, "campaigns", "smoke.table"), "--out",
                   tmp_path / "c", "--until", until)
        assert res.returncode == 2, res.stdout + res.stderr
        assert res.stderr.strip() == "campaigns/run: refused: " + res.stderr.strip().split(
            "refused: ", 1)[1] and words in res.stderr and len(res.stderr.splitlines()) == 1
        assert not (tmp_path / "c").exists()
