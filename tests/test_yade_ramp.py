"""theta ramps from a chute run's final state."""
import os

import numpy as np
import pytest

from lib.run import h5schema
from tests.conftest import run_yade, run_yade_all

pytestmark = pytest.mark.yade


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    out = tmp_path_factory.mktemp("ramp") / "src.h5"
    res = run_yade("yade_scripts/chute.py", "Sr=0", "H=8", "L=20", "theta=21", "kn=1e4",
                   "detectSteady=0", "tEnd=30", "tAvg=10", "seed=6", f"out={out}",
                   "saveScene=1")                  # the schema-1 case starts from it
    assert res.returncode == 0, res.stderr[-2000:]
    return out


def test_ramp_gives_one_point_per_window(source, tmp_path):
    out = tmp_path / "r.h5"
    res = run_yade("yade_scripts/ramp.py", f"source={source}", "rate=0.1", "thetaEnd=22",
                   "window=5", "sampleEvery=0.1", f"out={out}")
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    attrs, pts = h5schema.read_ramp(out)
    assert attrs["status"] == "complete" and attrs["ramp_rate"] == 0.1 and attrs["Sr"] == 0
    np.testing.assert_allclose(pts["theta"], [21.25, 21.75], atol=1e-3)
    assert np.all(np.diff(pts["t"]) == pytest.approx(5.0, abs=1e-3))
    assert np.all(np.isfinite(pts["I_D"])) and np.all(pts["I_D_err"] > 0)
    assert np.all(np.abs(pts["mu_star"] - np.tan(np.radians(pts["theta"]))) < 0.15)


BAD = [
    (["rate=-0.1", "thetaEnd=25"], ["direction"]),
    (["rate=0"], ["rate=0"]),
    (["rate=0.1", "windw=5"], ["unknown", "windw"]),
]


@pytest.fixture(scope="module")
def bad_ramps(source, tmp_path_factory):
    """[(out, CompletedProcess)] of every BAD case, run at once."""
    outs = [tmp_path_factory.mktemp("bad") / "x.h5" for _ in BAD]
    done = run_yade_all([("yade_scripts/ramp.py", f"source={source}", *args, f"out={out}")
                         for (args, _), out in zip(BAD, outs)])
    return list(zip(outs, done))


@pytest.mark.parametrize("case", range(len(BAD)), ids=[" ".join(a) for a, _ in BAD])
def test_bad_ramps_are_refused(bad_ramps, case):
    out, res = bad_ramps[case]
    assert res.returncode == 2
    for w in BAD[case][1]:
        assert w in res.stderr
    assert not out.exists()


def test_sigterm_keeps_the_windows_so_far(source, tmp_path):
    import os
    import signal
    import subprocess
    import time
    from tests.conftest import ROOT, YADE
    out, log = tmp_path / "s.h5", tmp_path / "s.log"
    proc = subprocess.Popen([YADE, "-n", "-j", "1", "-x", "yade_scripts/ramp.py", f"source={source}",
                             "rate=0.01", "thetaEnd=23", "window=1", "sampleEvery=0.1",
                             f"out={out}"], cwd=ROOT, stdout=open(log, "w"),
                            stderr=subprocess.STDOUT, start_new_session=True)
    deadline = time.time() + 300
    while "window 2/" not in log.read_text() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.1)
    assert proc.poll() is None, log.read_text()[-2000:]
    os.kill(proc.pid, signal.SIGTERM)
    assert proc.wait(timeout=120) == 4, log.read_text()[-2000:]
    attrs, pts = h5schema.read_ramp(out)
    assert attrs["status"].startswith("interrupted by SIGTERM after")
    assert 2 <= len(pts["t"]) < 200 and np.all(np.isfinite(pts["I_D"]))


@pytest.mark.parametrize("schema", [2, 1])
def test_a_ramp_starts_from_the_stored_final_state_or_a_schema_1_scene(source, tmp_path, schema):
    import shutil
    import h5py
    src = tmp_path / "src.h5"
    shutil.copy(source, src)
    if schema == 2:             # /final alone: no YADE scene file is needed
        assert h5schema.read_final(src) is not None
    else:                       # a schema-1 result: its final scene is the start
        with h5py.File(src, "r+") as f:
            del f["final"]
        shutil.copy(h5schema.final_scene(source), h5schema.final_scene(src))
    out = tmp_path / "r.h5"
    res = run_yade("yade_scripts/ramp.py", f"source={src}", "rate=0.1", "thetaEnd=21.5",
                   "window=5", "sampleEvery=0.1", f"out={out}")
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    attrs, pts = h5schema.read_ramp(out)
    t_src = h5schema.read_run(source).attrs["t_reached"]
    assert attrs["t_start"] == pytest.approx(t_src) and pts["t"][0] == pytest.approx(t_src + 2.5, abs=1e-3)
    assert len(pts["t"]) == 1 and np.isfinite(pts["I_D"][0])
    v_src = h5schema.read_run(source).timeseries["vx_mean"][-1]
    assert pts["vx_mean"][0] == pytest.approx(v_src, rel=0.2)        # the flow carried on
    if schema == 1:
        os.remove(h5schema.final_scene(src))
        res = run_yade("yade_scripts/ramp.py", f"source={src}", "rate=0.1", "thetaEnd=21.5",
                       f"out={tmp_path / 'x.h5'}")
        assert res.returncode == 2 and "no final configuration" in res.stderr
        assert not (tmp_path / "x.h5.lock").exists()
