"""Nothing lost, nothing cryptic on tiny real runs: a moved or damaged checkpoint, a
result place that cannot take the result, a final write that fails, refusals that name what is
wrong and leave no lock behind."""
import os
import re
import shutil
import signal
import subprocess
import time

import h5py
import numpy as np
import pytest

from lib.run import h5schema, runfiles
from tests.conftest import ROOT, YADE, run_yade
from tests.test_hostile import COMMITTED, damage

pytestmark = pytest.mark.yade

TINY = ["Dr=2", "Sr=0.5", "H=6", "L=15", "detectSteady=0", "tEnd=4", "tAvg=2", "sampleEvery=0.1",
        "kn=1e4", "seed=2", "progressEvery=0.25"]
CHUTE = "yade_scripts/chute.py"


def chute(*args, env=None, cwd=None):
    if env is None:
        return run_yade(CHUTE, *args, cwd=cwd)
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        return run_yade(CHUTE, *args, cwd=cwd)
    finally:
        for k, v in old.items():
            os.environ.pop(k) if v is None else os.environ.__setitem__(k, v)


def refused(res, *words):
    """Exit 2 with one line on stderr holding ``words``, before anything was built."""
    assert res.returncode == 2, res.stdout[-1500:] + res.stderr[-1500:]
    lines = [ln for ln in res.stderr.splitlines() if ln.startswith("chute.py:")]   # not YADE's
    assert len(lines) == 1 and lines[0].startswith("chute.py: refused: "), res.stderr
    assert "Traceback" not in res.stderr
    for w in words:
        assert w in lines[0], lines[0]
    assert "grains," not in res.stdout
    return lines[0]


def no_lock(folder):
    assert not [f for f in os.listdir(folder) if f.endswith(".lock")]


def progress_lines(res):
    return re.findall(r"^t=[\d.]+/[\d.]+ \(", res.stdout, re.M)


def test_failed_final_write_keeps_the_run_and_resume_writes_it_in_a_moved_folder(tmp_path):
    run_dir = tmp_path / "a"
    out = run_dir / "r.h5"
    res = chute(*TINY, f"out={out}", env={runfiles.FAIL_WRITE_ENV: "1"})
    assert res.returncode == 5, res.stdout[-1500:] + res.stderr[-1500:]
    last = res.stderr.strip().splitlines()[-1]
    assert "could not be written (No space left on device" in last and "resume=1" in last
    assert not out.exists() and (run_dir / "r.ckpt.npz").exists()
    no_lock(run_dir)
    shutil.move(str(run_dir), str(tmp_path / "b"))           # the folder moves
    moved = tmp_path / "b" / "r.h5"
    again = chute(*TINY, f"out={moved}", "resume=1")
    assert again.returncode == 0, again.stdout[-1500:] + again.stderr[-1500:]
    assert re.search(r"the run was finished at t=(3\.99\d*|4): writing its result", again.stdout)
    assert not progress_lines(again)                         # nothing simulated again
    run = h5schema.read_run(moved)
    assert run.attrs["status"] == "complete" and run.attrs["t_reached"] == pytest.approx(4.0, abs=1e-3)
    assert run.final is not None and run.summary["n_samples"] >= 20
    assert sorted(os.listdir(tmp_path / "b")) == ["r.h5"]                 # no scene (saveScene=0)



def _launch(args, out, log, mark, wait):
    """A chute run in the background, its output in ``log``, once ``mark`` is in the log (or it
    ended, or ``wait`` seconds passed): the running process."""
    proc = subprocess.Popen([YADE, "-n", "-j", "1", "-x", CHUTE, *args, f"out={out}"], cwd=ROOT,
                            stdout=open(log, "w"), stderr=subprocess.STDOUT,
                            start_new_session=True)
    deadline = time.time() + wait
    while mark not in log.read_text() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.1)
    return proc

def interrupted(tmp_path, name, extra=()):
    """A run stopped by SIGTERM after its first chunk: exit 4 with a checkpoint."""
    out, log = tmp_path / f"{name}.h5", tmp_path / f"{name}.log"
    args = [a for a in TINY if not a.startswith(("tEnd", "progressEvery"))] + [
        "tEnd=8", "progressEvery=0.05", *extra]
    proc = _launch(args, out, log, "/8 (", 300)
    os.kill(proc.pid, signal.SIGTERM)
    assert proc.wait(timeout=120) == 4, log.read_text()[-2000:]
    return out, args


def test_sigterm_stops_a_long_chunk_within_seconds(tmp_path):
    # the handler ran only between chunks: a run in one long chunk went on to its end
    out, log = tmp_path / "l.h5", tmp_path / "l.log"
    args = [a for a in TINY if not a.startswith(("tEnd", "progressEvery"))] + [
        "tEnd=400", "progressEvery=1", "ckptEvery=1e6"]        # one chunk of a minute or more
    proc = _launch(args, out, log, "grains,", 120)
    time.sleep(1.0)
    t0 = time.time()
    os.kill(proc.pid, signal.SIGTERM)
    code = proc.wait(timeout=120)
    latency = time.time() - t0
    text = log.read_text()
    assert code == 4, text[-2000:]
    assert latency < 5.0, (latency, text[-2000:])                # about 0.5 s here
    t_stop = float(re.findall(r"checkpoint at t=([\d.]+)", text)[-1])
    assert 0 < t_stop < 100 and (tmp_path / "l.ckpt.npz").exists()
    no_lock(tmp_path)


def test_an_interrupted_run_resumes_after_its_folder_moved(tmp_path):
    (tmp_path / "a").mkdir()
    out, args = interrupted(tmp_path / "a", "m")
    shutil.move(str(tmp_path / "a"), str(tmp_path / "b"))
    res = chute(*args, f"out={tmp_path / 'b' / 'm.h5'}", "resume=1")
    assert res.returncode == 0, res.stdout[-1500:] + res.stderr[-1500:]
    assert "resumed from " + str(tmp_path / "b") in res.stdout
    assert h5schema.read_run(tmp_path / "b" / "m.h5").attrs["t_reached"] == pytest.approx(8.0, abs=1e-3)


def test_a_damaged_newest_checkpoint_falls_back_then_is_refused(tmp_path):
    out = tmp_path / "d.h5"
    # every chunk checkpointed; the write fails: a finished checkpoint and the one before it
    res = chute(*TINY, "ckptEvery=1e-9", f"out={out}", env={runfiles.FAIL_WRITE_ENV: "1"})
    assert res.returncode == 5, res.stderr[-1500:]
    ck = runfiles.Checkpoints(str(out))
    (newest, prev), _ = ck.readable()
    assert newest.info["finished"] and not prev.info["finished"]
    data = open(newest.scene, "rb").read()
    open(newest.scene, "wb").write(data[: len(data) // 2])           # truncated scene
    saved_prev = open(prev.sidecar, "rb").read()
    res = chute(*TINY, "ckptEvery=1e-9", f"out={out}", "resume=1")
    assert res.returncode == 0, res.stdout[-1500:] + res.stderr[-1500:]
    assert f"damaged checkpoint {ck.side}: its scene {newest.scene} is damaged" in res.stderr
    assert f"using {ck.prev} (t={prev.info['t']:.5g})" in res.stderr
    assert h5schema.read_run(out).attrs["t_reached"] == pytest.approx(4.0, abs=1e-3)
    # both damaged: refused, naming each file and what is wrong with it
    os.remove(out)
    open(ck.side, "wb").write(b"PK\x03\x04 truncated")
    open(ck.prev, "wb").write(saved_prev[:100])
    res = chute(*TINY, f"out={out}", "resume=1")
    line = refused(res, "no usable checkpoint to resume", f"{ck.side}: unreadable",
                   f"{ck.prev}: unreadable", "overwrite=1")
    assert "Traceback" not in res.stderr and line
    no_lock(tmp_path)


@pytest.fixture
def tmpfs(tmp_path):
    """mount(size, ro) -> a fresh tmpfs folder (root only; skipped elsewhere)."""
    mounted = []

    def mount(size="64k", ro=False):
        where = tmp_path / f"fs{len(mounted)}"
        where.mkdir()
        opts = f"size={size}" + (",ro" if ro else "")
        if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs",
                                                str(where)], capture_output=True).returncode:
            pytest.skip("needs root and mount for a tmpfs")
        mounted.append(where)
        return where

    yield mount
    for where in mounted:
        subprocess.run(["umount", str(where)], capture_output=True)


def test_the_result_place_is_checked_before_anything_is_built(tmp_path, tmpfs):
    (tmp_path / "d.h5").mkdir()
    refused(chute(*TINY, f"out={tmp_path / 'd.h5'}", "overwrite=1"), "d.h5 is a directory")
    (tmp_path / "f").write_text("x")
    refused(chute(*TINY, f"out={tmp_path / 'f' / 'r.h5'}"), "its folder cannot be made")
    ro = tmpfs(ro=True)
    refused(chute(*TINY, f"out={ro / 'r.h5'}"), f"out={ro / 'r.h5'}: cannot write in",
            "Read-only file system")
    no_lock(tmp_path)


def test_a_full_disk_at_the_end_exits_5_and_keeps_what_it_can(tmp_path, tmpfs):
    # room for the checkpoints (~60 kB each) but not for the result (the free-space check asks
    # for its arrays plus 1 MiB): the finished run is checkpointed, exit 5, and once there is
    # room resume=1 writes the result without simulating again
    full = tmpfs(size="512k")
    out = full / "r.h5"
    res = chute(*TINY, "ckptEvery=1e-9", f"out={out}")
    assert res.returncode == 5, res.stdout[-1500:] + res.stderr[-1500:]
    last = [ln for ln in res.stderr.splitlines() if ln.startswith("chute.py:")][-1]
    assert f"the result {out} could not be written (No space left on device: " in last
    assert "the finished run is kept in its checkpoint" in last and "resume=1" in last
    assert not out.exists() and not [f for f in os.listdir(full) if "tmp" in f]
    subprocess.run(["mount", "-o", "remount,size=4m", str(full)], check=True)
    again = chute(*TINY, "ckptEvery=1e-9", f"out={out}", "resume=1")
    assert again.returncode == 0, again.stdout[-1500:] + again.stderr[-1500:]
    assert "writing its result" in again.stdout and not progress_lines(again)
    assert h5schema.read_run(out).attrs["status"] == "complete"
    # no room even for a checkpoint: the run goes on, and says at the end what is kept
    tiny = tmpfs(size="40k")
    res = chute(*TINY, "ckptEvery=1e-9", f"out={tiny / 'r.h5'}")
    assert res.returncode == 5, res.stdout[-1500:] + res.stderr[-1500:]
    assert "warning: checkpoint not saved" in res.stderr
    last = [ln for ln in res.stderr.splitlines() if ln.startswith("chute.py:")][-1]
    assert "the finished run could not be checkpointed either" in last
    assert ("the last checkpoint" in last) or ("nothing of this run is kept" in last)
    assert not [f for f in os.listdir(tiny) if "tmp" in f or f.endswith(".lock")]


def test_a_file_size_limit_at_the_end_exits_5_and_leaves_no_lock(tmp_path):
    # ulimit -f: EFBIG, not ENOSPC (the checkpoints fit, the result does not: in this run the
    # compressed checkpoint record takes about 62 kB, the result 132 kB; sh counts 512 B blocks)
    out = tmp_path / "r.h5"
    cmd = " ".join([YADE, "-n", "-j", "1", "-x", CHUTE, *TINY, f"out={out}"])
    # a fresh IPython history: the machine's own (YADE's shell writes it at exit) may already
    # exceed the limit and fail with a traceback that is not the run's
    env = dict(os.environ, OMP_NUM_THREADS="1", IPYTHONDIR=str(tmp_path / "ipython"))
    res = subprocess.run(["sh", "-c", f"ulimit -f 190; exec {cmd}"], capture_output=True,
                         text=True, timeout=300, cwd=ROOT, env=env)
    assert res.returncode == 5, res.stdout[-1500:] + res.stderr[-1500:]
    last = [ln for ln in res.stderr.splitlines() if ln.startswith("chute.py:")][-1]
    assert f"the result {out} could not be written (File too large)" in last
    assert "the finished run is kept in its checkpoint" in last and "Traceback" not in res.stderr
    assert not out.exists() and not [f for f in os.listdir(tmp_path) if "tmp" in f]
    no_lock(tmp_path)


@pytest.mark.parametrize("args, words", [
    (["e=1e-6"], ["e=1e-06 is outside [0.00062, 1)", "at dtFrac=0.1, e must be in [0.033, 1)"]),
    (["theta=20", "theta=25"], ["theta is given twice (theta=20, theta=25)"]),
])
def test_refusals_name_the_parameter_and_leave_no_lock(tmp_path, args, words):
    refused(chute(*TINY, *args, f"out={tmp_path / 'r.h5'}"), *words)
    assert os.listdir(tmp_path) == []


def test_refusals_after_the_lock_leave_no_lock(tmp_path):
    out = tmp_path / "r.h5"
    out.write_bytes(b"precious")
    refused(chute(*TINY, f"out={out}"), "exists", "overwrite=1")
    assert sorted(os.listdir(tmp_path)) == ["r.h5"] and out.read_bytes() == b"precious"


@pytest.mark.parametrize("case", ["truncated", "text", "overwritten"])
def test_a_bad_init_file_is_refused_naming_init(tmp_path, case):
    good = tmp_path / "good.h5"
    with h5py.File(good, "w") as f:
        f["x"] = np.arange(20000.0)
    bad = tmp_path / "bad.h5"
    bad.write_bytes(good.read_bytes()[:2000] if case == "truncated" else b"hello\n")
    if case == "overwritten":
        shutil.copyfile(COMMITTED, bad)
        damage(bad)
    words = {"truncated": "truncated HDF5 file (2000 of", "text": "not an HDF5 file",
             "overwritten": "damaged HDF5 file"}[case]
    refused(chute(*TINY, f"init={bad}", f"out={tmp_path / 'r.h5'}"), f"init={bad}: {words}")
    no_lock(tmp_path)


def test_a_damaged_ramp_source_is_refused_naming_source(tmp_path):
    bad = tmp_path / "src.h5"
    shutil.copyfile(COMMITTED, bad)
    damage(bad)
    res = run_yade("yade_scripts/ramp.py", f"source={bad}", "rate=0.01", "thetaEnd=18",
                   f"out={tmp_path / 'r.h5'}")
    assert res.returncode == 2, res.stdout[-1500:] + res.stderr[-1500:]
    lines = [ln for ln in res.stderr.splitlines() if ln.startswith("ramp.py:")]
    assert len(lines) == 1 and f"refused: source={bad}: damaged HDF5 file" in lines[0], res.stderr
    assert "Traceback" not in res.stderr
    no_lock(tmp_path)
