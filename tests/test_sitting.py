"""What fits in a sitting (lib/campaigns/sitting.py) and the drivers' --until: jobs that cannot end by
the deadline are not started, jobs still running at it checkpoint and stop."""
import datetime
import os
import signal
import subprocess
import time

import numpy as np
import pytest

from lib.campaigns import batch, sitting
from lib.run import h5schema
from lib.physics import params
from lib.study import cost
from tests.conftest import ROOT
from tests.test_campaign import RUN, campaign

NOW = datetime.datetime(2026, 12, 15, 10, 0).timestamp()


def test_parse_until_forms():
    assert sitting.parse_until("11:30", NOW) == NOW + 90 * 60
    assert sitting.parse_until("03:00", NOW) == NOW + 17 * 3600       # long passed: tomorrow's
    night = datetime.datetime(2026, 12, 15, 22, 0).timestamp()
    assert sitting.parse_until("02:00", night) == night + 4 * 3600
    assert sitting.describe(night + 4 * 3600, night) == "tomorrow 02:00 (in 4 h 0 min)"
    # just passed (17:39 given at 17:49 started every job, taken as tomorrow's): refused
    for just in ("09:50", "09:00", "04:01", "10:00"):
        with pytest.raises(ValueError, match=f"--until='{just}' has passed \\(it is 10:00\\)"):
            sitting.parse_until(just, NOW)
    assert sitting.parse_until("+45", NOW) == NOW + 45 * 60
    assert sitting.parse_until(f"@{NOW - 5:.0f}", NOW) == NOW - 5     # as given, even if past
    for bad in ("25:00", "noon", "+0", "+-3", "11:30:00", ""):
        with pytest.raises(ValueError, match="--until"):
            sitting.parse_until(bad, NOW)


def test_fit_in_sitting_keeps_order_and_lets_short_jobs_fill_in():
    # two cores, 60 min: 40 + 30 run at once; 25 after the 30 (ends at 55); 30 would end at 70
    assert sitting.fit_in_sitting([2400, 1800, 1500, 1800, 300], 2, 3600) == [
        True, True, True, False, True]
    assert sitting.fit_in_sitting([3601], 4, 3600) == [False]
    assert sitting.fit_in_sitting([], 2, 10) == []
    assert sitting.fit_in_sitting([10, 10], 1, -1) == [False, False]  # the deadline has passed
    with pytest.raises(ValueError):
        sitting.fit_in_sitting([1], 0, 10)


def test_cost_left_subtracts_a_checkpoint(tmp_path):
    p = params.validate({"Dr": 2.0, "Sr": 0.5, "tEnd": 400.0, "detectSteady": 0})
    out = tmp_path / "r.h5"
    full = cost.job_cost(p)[2]
    assert batch.cost_left(p, out) == full                               # no checkpoint
    np.savez(h5schema.checkpoint_sidecar(out), ts_t=np.array([0.5, 100.0]))
    assert h5schema.checkpoint_time(out) == 100.0
    assert batch.cost_left(p, out) == pytest.approx(0.75 * full)
    assert sitting.left_fraction(500.0, 400.0) == 0.0 and sitting.left_fraction(None, 400.0) == 1.0


def test_run_until_leaves_what_cannot_end_and_refuses_a_bad_deadline(tmp_path):
    t = tmp_path / "t.table"
    t.write_text("Dr Sr theta H detectSteady tEnd tAvg\n2 0.5 20 10 0 50 10\n2 0.5 20 30 0 3000 100\n")
    res = campaign(t, tmp_path / "o", "--until", "+10", "--dry-run")
    assert res.returncode == 0, res.stderr
    assert "would run chute-Dr2-Sr0.5-theta20-H10" in res.stdout
    assert "left for the next sitting: chute-Dr2-Sr0.5-theta20-H30" in res.stdout
    bad = campaign(t, tmp_path / "o", "--until", "24:61")
    assert bad.returncode != 0 and "--until='24:61'" in bad.stderr
    assert not (tmp_path / "o").exists()


def long_job(tmp_path):
    """(table, results folder) of one small chute job that runs for minutes."""
    t = tmp_path / "t.table"
    t.write_text("Sr H L theta detectSteady tEnd tAvg kn ckptEvery\n"
                 "0 8 20 20 0 400 20 2e4 1e9\n")
    return t, tmp_path / "o"


@pytest.mark.yade
def test_run_until_checkpoints_the_running_job_at_the_deadline(tmp_path):
    # an estimate made tiny by the rate, a run that outlasts the 20 s deadline
    t, out = long_job(tmp_path)
    res = campaign(t, out, "--until", f"+{20 / 60}", "--rate", "1e12", "--jobs", "1")
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    assert "reached: SIGTERM" in res.stdout and "stopped at the deadline with a checkpoint" in res.stdout
    sidecars = list(out.glob("*.ckpt.npz"))
    assert len(sidecars) == 1 and not list(out.glob("*.h5")), os.listdir(out)
    result = str(sidecars[0])[:-len(".ckpt.npz")] + ".h5"
    assert h5schema.checkpoint_time(result) > 0
    assert not any(f.endswith(".lock") for f in os.listdir(out))


@pytest.mark.yade
def test_run_interrupted_passes_sigterm_on_to_its_jobs(tmp_path):
    # the jobs run in their own process group: a SIGTERM to campaigns/run must reach them
    t, out = long_job(tmp_path)
    proc = subprocess.Popen(["/usr/bin/python3", RUN, str(t), "--out", str(out), "--jobs", "1"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 300
    while time.time() < deadline and not list(out.glob("logs/*.log")):
        time.sleep(0.5)
    log = next(out.glob("logs/*.log"))
    # the calibration line: the scene is being built, the run not started; a SIGTERM now
    # must still leave a checkpoint
    while time.time() < deadline and "chute: kn=" not in log.read_text():
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 4, stdout[-2000:] + stderr[-2000:]
    assert "interrupted: SIGTERM to the running jobs" in stderr
    assert len(list(out.glob("*.ckpt.npz"))) == 1 and not list(out.glob("*.h5"))
    assert "SIGTERM" in log.read_text()
