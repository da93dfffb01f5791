"""Hostile input and odd platforms without YADE: damaged results to every folder reader, table
cells that are code, deadlines in the past, contradictory calibration limits, checkpoints that
lack a record. Each is refused or reported in one line, and nothing committed is changed."""
import os
import shutil
import subprocess
import sys
import time

import pytest

from lib.run import h5schema, inputs
from lib.study import results
from tests.conftest import ROOT

#: a committed result (compressed arrays, a summary, a final configuration)
COMMITTED = os.path.join(ROOT, "campaigns", "results", "paper", "chute-Dr1-Sr0-theta17-H30-seed1.h5")
GOOD = os.path.join(ROOT, "campaigns", "results", "paper", "chute-Dr1-Sr0-theta17-H30-seed2.h5")


def damage(path):
    """Overwrite 3000 bytes of ``path`` from byte 10000 (a bad copy or disk, not a truncation)."""
    with open(path, "r+b") as f:
        f.seek(10000)
        f.write(b"Z" * 3000)


def tool(name, *args, cwd=ROOT, **kw):
    return subprocess.run(["/usr/bin/python3", os.path.join(ROOT, *name.split("/")),
                           *map(str, args)], capture_output=True, text=True, timeout=300,
                          cwd=cwd, **kw)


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
    # the watched job: a process of ours that ends when the later result has been brought, so
    # that a slow machine cannot end the watch first
    job = subprocess.Popen(["sleep", "120"])
    watch = subprocess.Popen(["/usr/bin/python3", os.path.join(ROOT, "campaigns", "keep"),
                              str(folder), "--into", str(dest), "--watch", "0.5", "--while-pid",
                              str(job.pid)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True, cwd=ROOT)
    time.sleep(1.5)
    shutil.copyfile(GOOD, folder / "later.h5")
    try:
        deadline = time.time() + 60
        while not (dest / "later.h5").exists() and time.time() < deadline:
            time.sleep(0.2)
        job.kill()
        job.wait()
        out, err = watch.communicate(timeout=60)
    finally:
        watch.kill()
        job.kill()
    assert watch.returncode == 2, out + err
    assert err.count("bad.h5") == 1 and "Traceback" not in err
    assert sorted(os.listdir(dest)) == ["good.h5", "later.h5"]


WRITE_UNDER_LIMIT = """
import os, resource, sys
sys.path.insert(0, {root!r})
from lib.run import runfiles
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
    from lib.run import runfiles
    monkeypatch.setenv(runfiles.FAIL_WRITE_ENV, name)
    with pytest.raises(runfiles.WriteFailure, match=f"could not be written \\({words}: injected"):
        runfiles.guarded_write(str(tmp_path / "r.h5"), lambda: pytest.fail("written"), 0)


@pytest.mark.parametrize("dt_frac", [1e-6, 1e-5, 3e-5])
def test_a_tiny_dtfrac_gets_one_consistent_refusal(dt_frac):
    # was: "e must be in [1, 1)" and "dtFrac must be in (0, 0.153]", 1e-6 being inside
    from lib.campaigns import batch
    from lib.physics import contact, params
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


SMOKE = os.path.join(ROOT, "campaigns", "smoke.table")


@pytest.mark.yade
def test_no_character_of_out_reaches_a_shell(tmp_path):
    # yade-batch runs each job through an unquoted sh -c line that named the table and the log
    # by their paths: ';' ran a command, '(' failed in sh and left the driver waiting forever.
    # One folder name holds every character a shell reads (one campaign, not one per character)
    out = tmp_path / "-".join(["x;touch${IFS}PWNED;y", "run(1)", "it's$HOME&`id`|\\"])
    res = tool("campaigns/run", SMOKE, "--out", out, cwd=tmp_path)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    assert not (tmp_path / "PWNED").exists() and not os.path.exists("/tmp/PWNED")
    assert sorted(f for f in os.listdir(out) if f.endswith(".h5")) == sorted(
        f"{n}.h5" for n in ("chute-Dr2-Sr0.5-theta22-H6-seed1-L15-kn10000-tEnd4-tAvg2-"
                            "detectSteady0-sampleEvery0.1",
                            "chute-Dr2-Sr0-theta22-H6-seed2-L15-kn10000-tEnd4-tAvg2-"
                            "detectSteady0-sampleEvery0.1"))


@pytest.mark.parametrize("out, words", [("a b", "must not contain blanks or '#'"),
                                        ("a#b", "must not contain blanks or '#'")])
def test_an_out_a_table_cannot_hold_is_refused_in_one_line(tmp_path, out, words):
    res = tool("campaigns/run", SMOKE, "--out", tmp_path / out)
    assert res.returncode == 2 and len(res.stderr.splitlines()) == 1 and words in res.stderr
    assert not (tmp_path / out).exists()


FAKE_BATCH = """#!/bin/sh
# yade-batch whose job thread died: it prints the traceback and waits forever
echo "sh: 1: Syntax error: \\"(\\" unexpected" >&2
cat >&2 <<'EOT'
Exception ignored in thread started by: <function runJob at 0x7f1fcbaf51c0>
Traceback (most recent call last):
  File "/usr/bin/yade-batch", line 302, in runJob
    if job.exitStatus!=0 and len([l for l in open(job.log) if l.startswith('Yade')])>0: job.exitStatus=0
                                             ^^^^^^^^^^^^^
FileNotFoundError: [Errno 2] No such file or directory: 'logs/x.log'
EOT
exec sleep 600
"""


def test_a_job_that_never_started_fails_with_the_reason_not_a_hang(tmp_path):
    bin_ = tmp_path / "bin"
    bin_.mkdir()
    (bin_ / "yade-batch").write_text(FAKE_BATCH)
    os.chmod(bin_ / "yade-batch", 0o755)
    t0 = time.time()
    res = tool("campaigns/run", SMOKE, "--out", tmp_path / "c",
               env=dict(os.environ, PATH=f"{bin_}:{os.environ['PATH']}"))
    assert time.time() - t0 < 60
    assert res.returncode == 1, res.stdout + res.stderr
    assert ("campaigns/run: yade-batch failed (FileNotFoundError: [Errno 2] No such file or "
            "directory: 'logs/x.log')") in res.stderr
    assert res.stderr.count("FAILED chute-") == 2 and "no result file" in res.stderr
    assert subprocess.run(["pgrep", "-f", "exec sleep 600|^sleep 600"]).returncode == 1


@pytest.mark.parametrize("cell, words", [
    ("__import__('os').system('touch${IFS}PWNED')", "theta=\"__import__('os')"),
    ("open('x').read()", "is refused: not a number"),
])
def test_a_table_cell_is_read_never_run(tmp_path, cell, words):
    t = tmp_path / "t.table"
    t.write_text(f"theta H\n{cell} 30\n")
    res = tool("campaigns/run", t, "--out", tmp_path / "c", cwd=tmp_path)
    assert res.returncode == 2 and len(res.stderr.splitlines()) == 1, res.stderr
    assert words in res.stderr and "table values are read, not run" in res.stderr
    assert not (tmp_path / "PWNED").exists() and not (tmp_path / "c").exists()


@pytest.mark.parametrize("col, val", [("!OMP_NUM_THREADS", "1;touch${IFS}PWNED"),
                                      ("!EXEC", "sh"), ("!A;B", "1")])
def test_a_bang_column_cannot_reach_yade_batch_s_shell(tmp_path, col, val):
    t = tmp_path / "t.table"
    t.write_text(f"theta {col}\n20 {val}\n")
    res = tool("campaigns/run", t, "--out", tmp_path / "c", cwd=tmp_path)
    assert res.returncode == 2 and len(res.stderr.splitlines()) == 1, res.stderr
    assert not (tmp_path / "PWNED").exists() and not (tmp_path / "c").exists()


def test_cell_values_are_numbers_strings_and_arithmetic():
    from lib.campaigns import batch
    assert batch.cell_value("1e5") == 1e5 and batch.cell_value("'runs/a.h5'") == "runs/a.h5"
    assert batch.cell_value("2*pi") == pytest.approx(6.283185307) and batch.cell_value("-3") == -3
    assert batch.cell_value("sqrt(4)") == 2.0 and batch.cell_value("True") is True
    for bad in ("'a'*10**9", "x", "1+", "().__class__", "[1]", "lambda: 1", "10**400"):
        with pytest.raises(ValueError):
            batch.cell_value(bad)


@pytest.mark.yade
def test_two_drivers_on_one_folder_never_share_a_row(tmp_path):
    # the second reported a false FAILED for a row the first ran, and both wrote its log
    t = tmp_path / "t.table"
    # 15 t0 each: seconds of running left when the second driver starts, which takes < 1 s
    t.write_text("Dr Sr theta H L detectSteady tEnd tAvg sampleEvery kn seed\n"
                 "2 0.5 22 6 15 0 15 2 0.1 1e4 1\n"
                 "= 0 = = = = = = = = 2\n")
    out = tmp_path / "c"
    first = subprocess.Popen(["/usr/bin/python3", os.path.join(ROOT, "campaigns", "run"), str(t),
                              "--out", str(out)], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        deadline = time.time() + 60
        while time.time() < deadline and not (
                (out / "logs").is_dir() and len([f for f in os.listdir(out / "logs")
                                                 if f.endswith(".lock")]) == 2):
            time.sleep(0.1)
        second = tool("campaigns/run", t, "--out", out)
        o, e = first.communicate(timeout=300)
    finally:
        first.kill()
    assert first.returncode == 0, o[-2000:] + e[-2000:]
    assert second.returncode == 0, second.stdout + second.stderr
    assert "FAILED" not in second.stderr and second.stdout.count("(left to it)") == 2
    assert "0 to run, 2 being run by another campaigns/run" in second.stdout
    logs = sorted(os.listdir(out / "logs"))
    assert len(logs) == 2 and all(f.endswith(".log") for f in logs)       # no lock left
    assert all(b"\0" not in (out / "logs" / f).read_bytes() for f in logs)
    assert all(results.run_status(out / f) == "complete" for f in os.listdir(out)
               if f.endswith(".h5"))


@pytest.fixture(scope="module")
def committed_clone(tmp_path_factory):
    """A copy of this working tree whose files are all committed in a git repository of its
    own: what a user's clone is (made once per module: copying the tree takes seconds)."""
    where = tmp_path_factory.mktemp("hostile") / "clone"
    shutil.copytree(ROOT, where, ignore=shutil.ignore_patterns(
        ".git", "__pycache__", ".pytest_cache", "runs"))
    env = dict(os.environ, GIT_AUTHOR_NAME="t", GIT_AUTHOR_EMAIL="t@t", GIT_COMMITTER_NAME="t",
               GIT_COMMITTER_EMAIL="t@t")
    for cmd in (["init", "-q"], ["add", "-A"], ["commit", "-q", "-m", "clone"]):
        subprocess.run(["git", "-C", str(where), *cmd], check=True, env=env,
                       capture_output=True)
    return where


@pytest.fixture
def clone(committed_clone):
    """The committed clone, to damage and run the study's commands in; put back as committed
    (tracked files checked out, untracked ones removed) after each test."""
    assert git_status(committed_clone) == ""
    yield committed_clone
    for cmd in (["checkout", "-q", "--", "."], ["clean", "-fdq"]):
        subprocess.run(["git", "-C", str(committed_clone), *cmd], check=True,
                       capture_output=True)


def git_status(where):
    return subprocess.run(["git", "-C", str(where), "status", "--porcelain",
                           "--untracked-files=all"], capture_output=True, text=True).stdout


def test_a_damaged_committed_result_stops_the_study_before_anything(clone):
    # was: exit 0, the committed file moved to failed/ and the docs regenerated without it
    rel = "campaigns/results/paper/chute-Dr1-Sr0-theta17-H30-seed1.h5"
    subprocess.run(["truncate", "-s", "100000", str(clone / rel)], check=True)
    damaged = (clone / rel).read_bytes()
    for args in ([], ["--until", "+1"], ["--dry-run"]):
        res = subprocess.run([sys.executable, str(clone / "campaigns" / "reproduce"), *args],
                             capture_output=True, text=True, timeout=300)
        assert res.returncode == 2, res.stdout[-2000:] + res.stderr[-2000:]
        line = one_line(res, "campaigns/reproduce: refused: ", rel, "is a committed result",
                        "truncated HDF5 file", f"`git checkout -- ")
        assert "nothing run, nothing regenerated" in res.stderr and line
        assert git_status(clone) == f" M {rel}\n" and (clone / rel).read_bytes() == damaged
    # campaigns/run itself never moves a committed result aside either
    res = tool("campaigns/run", clone / "campaigns" / "paper.table", "--out",
               clone / "campaigns" / "results" / "paper", cwd=clone)
    assert res.returncode == 2, res.stdout[-2000:] + res.stderr[-2000:]
    one_line(res, "campaigns/run: refused: ", rel, "`git checkout -- ")
    assert git_status(clone) == f" M {rel}\n" and not (clone / "campaigns/results/paper/failed").exists()


def test_reproduce_has_its_own_help_and_a_dry_run_that_changes_nothing(clone):
    # was: --help passed on as the table, then aggregate and study_docs rewrote files
    reproduce = str(clone / "campaigns" / "reproduce")
    res = subprocess.run([sys.executable, reproduce, "--help"], capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 0 and res.stdout.startswith("usage: reproduce") and "--dry-run" in res.stdout
    res = subprocess.run([sys.executable, reproduce, "--dry-run"], capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    for step in ("== runs: campaigns/run campaigns/paper.table", "== friction laws:",
                 "== longer-cell runs:", "== then: campaigns/aggregate"):
        assert step in res.stdout
    assert "0 to run" in res.stdout
    assert git_status(clone) == ""
    res = subprocess.run([sys.executable, reproduce, "--bogus"], capture_output=True, text=True)
    assert res.returncode == 2 and "unrecognized arguments: --bogus" in res.stderr
    assert git_status(clone) == ""
