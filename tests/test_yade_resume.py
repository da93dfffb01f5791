"""Kill -9 in the middle of a run, resume from its checkpoint, compare with an uninterrupted run."""
import os
import re
import signal
import subprocess
import time

import numpy as np
import pytest

from lib.run import h5schema
from tests.conftest import ROOT, YADE, run_yade

pytestmark = pytest.mark.yade

ARGS = ["H=8", "L=20", "Sr=0", "theta=20", "detectSteady=0", "tEnd=8", "tAvg=4", "sampleEvery=0.2", "nBlocks=5",
        "progressEvery=0.05", "ckptEvery=1e-9", "kn=2e4", "seed=11", "framesEvery=1"]


def test_kill_and_resume_matches_uninterrupted_run(tmp_path):
    a, b = tmp_path / "a.h5", tmp_path / "b.h5"
    res = run_yade("yade_scripts/chute.py", *ARGS, f"out={a}")
    assert res.returncode == 0, res.stderr[-2000:]

    log = open(tmp_path / "b.log", "w")
    proc = subprocess.Popen([YADE, "-n", "-j", "1", "-x", "yade_scripts/chute.py", *ARGS,
                             f"out={b}"], cwd=ROOT, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)
    t_ckpt, deadline = 0.0, time.time() + 300
    while t_ckpt < 3.0 and proc.poll() is None and time.time() < deadline:
        time.sleep(0.2)
        found = re.findall(r"checkpoint at t=([\d.]+)", (tmp_path / "b.log").read_text())
        t_ckpt = float(found[-1]) if found else 0.0
    assert proc.poll() is None, "run ended before it could be killed: " + (tmp_path / "b.log").read_text()[-2000:]
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not b.exists() and (tmp_path / "b.ckpt.npz").exists()
    # the newest and the previous generation (lib.run.runfiles), one more if killed mid-save
    assert len(list(tmp_path.glob("b.ckpt-*.yade.gz"))) in (1, 2, 3)

    refused = run_yade("yade_scripts/chute.py", *ARGS, f"out={b}")
    assert refused.returncode == 2 and "resume=1" in refused.stderr, refused.stderr[-2000:]

    def with_(**kw):
        return [a for a in ARGS if a.split("=")[0] not in kw] + [f"{k}={v}" for k, v in kw.items()]

    mixed = run_yade("yade_scripts/chute.py", *with_(tEnd=5, tAvg=4), f"out={b}", "resume=1")
    assert mixed.returncode == 2 and "tEnd" in mixed.stderr       # would mix averaging windows
    other = run_yade("yade_scripts/chute.py", *with_(kn=3e4), f"out={b}", "resume=1")
    assert other.returncode == 2 and "kn" in other.stderr
    res = run_yade("yade_scripts/chute.py", *ARGS, f"out={b}", "resume=1")
    assert res.returncode == 0, res.stderr[-2000:]
    assert "resumed from" in res.stdout
    ra, rb = h5schema.read_run(a), h5schema.read_run(b)
    assert rb.attrs["status"] == "complete"
    assert list(tmp_path.glob("b.ckpt*")) == []
    np.testing.assert_array_equal(ra.timeseries["t"], rb.timeseries["t"])
    # Not bit-identical: after O.load the collider rebuilds its sorted bounds from scratch, so
    # newly detected contacts enter the interaction container in another order, forces are
    # summed in another order, and the round-off (1e-16) grows chaotically (to ~1e-4 within a
    # few t0 here). The resumed run is another sample of the same flow: it agrees with the
    # uninterrupted one within the statistical error.
    sa, sb = ra.timeseries["vx_mean"], rb.timeseries["vx_mean"]
    before = ra.timeseries["t"] <= 3.0 - 1e-9
    np.testing.assert_array_equal(sa[before], sb[before])      # identical up to the checkpoint
    assert np.max(np.abs(sa - sb)) < 0.05 * np.max(np.abs(sa))
    # the frames before the last start travel in the checkpoint: the resumed run has them all
    fa, fb = h5schema.read_frames(a), h5schema.read_frames(b)
    np.testing.assert_array_equal(fa.t, fb.t)
    assert len(fa.t) == 8 and fa.pos.shape == (8, len(fa.radius), 2)
    early = fa.t <= 3.0 - 1e-9
    np.testing.assert_array_equal(fa.pos[early], fb.pos[early])
    np.testing.assert_array_equal(fa.radius, fb.radius)
    pa, pb = ra.profiles, rb.profiles
    assert pb.n_samples == pa.n_samples
    for field in ("vx", "nu"):
        diff = np.abs(getattr(pa, field) - getattr(pb, field))
        err = np.hypot(getattr(pa, field + "_err"), getattr(pb, field + "_err"))
        ok = np.isfinite(err)
        # 5 blocks give rough errors: allow 5 % of the value on top of three of them
        bound = 3 * err[ok] + 0.05 * np.abs(getattr(pa, field))[ok] + 1e-6
        assert np.all(diff[ok] <= bound), (field, diff[ok], bound)


def test_sigterm_checkpoints_and_exits_4_then_resume_completes(tmp_path):
    out = tmp_path / "c.h5"
    args = [a for a in ARGS if not a.startswith(("ckptEvery", "tEnd", "progressEvery"))] + [
        "ckptEvery=1e6", "tEnd=12", "progressEvery=0.05"]        # a progress line each 0.6 t0
    log = open(tmp_path / "c.log", "w")
    proc = subprocess.Popen([YADE, "-n", "-j", "1", "-x", "yade_scripts/chute.py", *args,
                             f"out={out}"], cwd=ROOT, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)
    deadline = time.time() + 300
    while "/12 (" not in (tmp_path / "c.log").read_text() and proc.poll() is None \
            and time.time() < deadline:                # the first progress line
        time.sleep(0.1)
    assert proc.poll() is None, (tmp_path / "c.log").read_text()[-2000:]
    os.kill(proc.pid, signal.SIGTERM)      # no checkpoint was due (ckptEvery = 1e6 s)
    assert proc.wait(timeout=120) == 4, (tmp_path / "c.log").read_text()[-2000:]
    text = (tmp_path / "c.log").read_text()
    assert "SIGTERM" in text and "resume=1 continues" in text
    assert not out.exists() and (tmp_path / "c.ckpt.npz").exists()
    t_stop = float(re.findall(r"checkpoint at t=([\d.]+)", text)[-1])
    assert 0.55 <= t_stop < 12                   # not before the first progress line
    res = run_yade("yade_scripts/chute.py", *args, f"out={out}", "resume=1")
    assert res.returncode == 0, res.stderr[-2000:]
    assert f"at t={t_stop:g}" in res.stdout or "resumed from" in res.stdout
    assert h5schema.read_run(out).attrs["status"] == "complete"
