"""A tiny version of the benchmark (docs/benchmark.md), so that its machinery keeps working: a
start state, a two-row sweep through campaigns/run continuing it, the report against a
reference, the straightforward baseline script, and the outcome table of stress rows that run,
stop and are refused. Not a measurement (seconds of simulated time on a 10 d_s layer)."""
import subprocess

import numpy as np
import pytest

from lib.study import benchmark
from lib.run import h5schema
from tests.conftest import ROOT, run_yade

pytestmark = pytest.mark.yade



def py(*args):
    return subprocess.run(["/usr/bin/python3", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=600)


@pytest.fixture
def start(short_flow):
    """The start state: the session's short flow (tests/conftest.py), Sr 0, H 10, L 20, 21 deg."""
    return short_flow


def test_sweep_and_report(start, tmp_path):
    table = tmp_path / "sweep.table"
    table.write_text(
        "description Sr H L theta init kn dtFrac detectSteady tEnd tAvg sampleEvery nBlocks seed\n"
        f"fine 0 10 20 21 '{start}' 2e4 0.05 0 3 2 0.05 4 2\n"
        "coarse = = = = = 1e4 0.15 = = = = = =\n")
    res = py("campaigns/run", str(table), "--out", str(tmp_path / "s"))
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    rep = py("benchmarks/report.py", "--scene", f"tiny:{tmp_path}/s/fine.h5:{tmp_path}/s",
             "--out", str(tmp_path / "r"))
    assert rep.returncode == 0, rep.stderr[-2000:]
    md = (tmp_path / "r" / "benchmark.md").read_text()
    assert "| tiny | reference |" in md and "| tiny | coarse | 10000 | 0.15 |" in md
    assert (tmp_path / "r" / "benchmark.png").exists()
    # a 10 d_s layer has no bin in 5 <= y <= H - 5: the profiles are compared over the central
    # half (lib.physics.rheology.central_part), so the CI-sized benchmark checks the distances too
    out = benchmark.compare(h5schema.read_run(tmp_path / "s" / "coarse.h5"),
                            h5schema.read_run(tmp_path / "s" / "fine.h5"))
    assert np.isfinite(out["l2_vx"]) and 0 < out["l2_vx"] < 1
    assert np.isfinite(out["l2_vx_noise"]) and out["l2_vx_noise"] > 0
    assert out["l2_D"] == 0.0                      # Sr = 0: D(y) = 1 in both


def test_straightforward_baseline_runs(tmp_path):
    out = tmp_path / "sf.h5"
    res = run_yade("benchmarks/straightforward.py", "Sr=0", "H=8", "L=15", "tEnd=1", "tAvg=0.5",
                   "nBlocks=2", f"out={out}")
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    run = h5schema.read_run(out)
    assert run.attrs["dtFrac"] == 0.02 and run.attrs["kn"] == 1e5
    assert run.attrs["particle_steps_per_s"] > 0 and np.isfinite(run.profiles.vx).any()


def test_stress_outcomes(tmp_path):
    table = tmp_path / "stress.table"
    table.write_text(
        "description Sr H L theta kn e dtFrac detectSteady tEnd tAvg sampleEvery nBlocks init\n"
        "fine 0 8 15 22 1e4 0.1 0.1 0 2 1 0.05 4 *\n"
        "too-soft = = = = 100 = 0.1 0 20 10 0.25 4 *\n"
        "refused = = = = 1e4 0.1 0.1 0 2 1 0.05 4 'no-such-start.h5'\n")
    # 'refused': chute.py refuses it at its start (its init= file is missing)
    res = py("campaigns/run", str(table), "--out", str(tmp_path / "s"))
    assert res.returncode == 1                     # two jobs did not complete
    out = py("benchmarks/outcomes.py", str(table), str(tmp_path / "s"))
    assert out.returncode == 0, out.stderr
    rows = {ln.split("|")[1].strip(): ln for ln in out.stdout.splitlines() if ln.startswith("| ")}
    assert "| ran |" in rows["fine"] and "complete" in rows["fine"]
    assert "| stopped |" in rows["too-soft"] and "overlap" in rows["too-soft"]
    assert "| refused |" in rows["refused"] and "no-such-start.h5: no such file" in rows["refused"]
    # a row that cannot be calibrated refuses the whole table before any job
    damped = tmp_path / "damped.table"
    damped.write_text(table.read_text().replace("refused = = = = 1e4 0.1", "too-damped = = = = 1e4 0.01")
                      .replace("'no-such-start.h5'", "*"))
    res = py("campaigns/run", str(damped), "--out", str(tmp_path / "d"))
    assert res.returncode == 2 and "damped.table:4: e=0.01 at dtFrac=0.1 cannot be calibrated" in res.stderr
    assert not (tmp_path / "d").exists()
