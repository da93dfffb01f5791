"""detectSteady=1 on real runs: a flow that settles is averaged from its steady state and stops at the
requested precision; a steep slope that keeps accelerating is never averaged as steady."""
import numpy as np
import pytest

from lib.run import h5schema
from lib.physics import rheology
from tests.conftest import run_yade

pytestmark = pytest.mark.yade


def args(**kw):
    return [f"{k}={v}" for k, v in kw.items()]


def test_settling_flow_is_averaged_from_its_steady_state(tmp_path):
    out = tmp_path / "s.h5"
    # at 21 deg this thin layer still accelerates at t = 400 (v_x 1.9 -> 2.1 per 100 t0; the
    # former detector took it as steady from 170); at 22 deg it settles by ~260
    res = run_yade("yade_scripts/chute.py", *args(Dr=2, Sr=0.5, H=10, L=20, theta=22, kn=1e4,
                                                  tEnd=400, tAvg=40, detectSteady=1, steadyWindow=20,
                                                  precision=0.08, seed=4), f"out={out}")
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    run = h5schema.read_run(out)
    a = run.attrs
    assert a["steady"] == "steady" and a["t_avg_from"] == a["t_steady"]
    assert a["precision_reached"] == 1 and a["t_reached"] < 400       # stopped early
    assert run.profiles.t_first >= a["t_steady"] - 1e-9
    fp = rheology.flow_point(run.profiles, a["Dr"])
    assert fp.I_D_err <= 0.08 * fp.I_D                  # the precision it stopped at
    assert fp.mu == pytest.approx(np.tan(np.radians(22)), abs=3 * fp.mu_err + 0.02)


def test_accelerating_flow_is_not_steady_and_still_completes(tmp_path):
    out = tmp_path / "a.h5"
    res = run_yade("yade_scripts/chute.py", *args(Sr=0, H=8, L=20, theta=32, kn=1e4, tEnd=90,
                                                  tAvg=10, detectSteady=1, steadyWindow=10, seed=5),
                   f"out={out}")
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    run = h5schema.read_run(out)
    assert run.attrs["status"] == "complete"
    assert run.attrs["steady"] == "not steady"
    assert np.isnan(run.attrs["t_steady"]) and run.attrs["precision_reached"] == 0
    vx = run.timeseries["vx_mean"]
    assert vx[-1] > 1.5 * vx[len(vx) // 2]                              # still accelerating
