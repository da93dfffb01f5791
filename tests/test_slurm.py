"""Campaigns through SLURM job arrays (lib/campaigns/slurm.py, campaigns/run --slurm, campaigns/status).

The unit tests need nothing; the ``slurm`` tests run a real one-node SLURM on this machine in a
private network namespace (tests/one_node_slurm.py, started once per session) and skip, with
the reason, only where it cannot be started (not root, slurm-wlm or munge not installed:
tools/ensure-test-deps). About three minutes in all on two busy cores for the stop tests (time
limit and preemption; scancel, SIGKILL and a later attempt's status), and up to ten more for
the reduced study through campaigns/reproduce --slurm beside the local path.
"""
import os
import re
import subprocess
import time

import h5py
import numpy as np
import pytest

from lib.campaigns import batch, slurm
from lib.study import cost
from tests.conftest import ROOT
from tests.one_node_slurm import Cluster, Unavailable

RUN = os.path.join(ROOT, "campaigns", "run")
STATUS = os.path.join(ROOT, "campaigns", "status")
REPRODUCE = os.path.join(ROOT, "campaigns", "reproduce")
SMOKE = os.path.join(ROOT, "campaigns", "smoke.table")
#: rows long enough to be interrupted one after the other (~15 s of a core each), checkpointing every chunk of 1 %
LONG_ROWS = ("Dr Sr theta H L detectSteady tEnd tAvg sampleEvery kn progressEvery seed\n"
             "2 0.5 22 6 15 0 300 2 0.1 1e4 0.01 11\n"
             "= = = = = = = = = = = 12\n")


# --- unit tests ---------------------------------------------------------------------------

@pytest.mark.parametrize("text, seconds", [
    ("90", 5400), ("5:30", 330), ("2:00:00", 7200), ("1-0", 86400), ("1-2:30", 95400),
    ("0-00:10:00", 600)])
def test_parse_time_reads_sbatch_formats(text, seconds):
    assert slurm.parse_time(text) == seconds
    assert 0 <= slurm.parse_time(slurm.format_time(seconds)) - seconds < 60    # whole minutes


@pytest.mark.parametrize("text", ["", "1h", "1:2:3:4", "0", "-5"])
def test_parse_time_refuses_with_the_value(text):
    with pytest.raises(slurm.SlurmError, match=re.escape(repr(text))):
        slurm.parse_time(text)


def test_format_time_rounds_up_to_the_minute():
    assert slurm.format_time(61) == "0-00:02:00"
    assert slurm.format_time(90000) == "1-01:00:00"


def test_array_spec():
    assert slurm.array_spec(1) == "0"
    assert slurm.array_spec(20, 4) == "0-19%4"
    with pytest.raises(slurm.SlurmError, match="--array-limit.*0"):
        slurm.array_spec(3, 0)


def test_lead_and_time_limit():
    assert slurm.checkpoint_lead(1.0) == slurm.MIN_LEAD
    assert slurm.checkpoint_lead(100.0) == 260           # 2 chunks + a minute
    assert slurm.checkpoint_lead(1e6) == slurm.MAX_LEAD
    t = slurm.choose_time(3600, 200)
    assert t % 300 == 0 and t >= 1.25 * 3600 + 200 + 300
    assert slurm.choose_time(3600, 200, site_max_s=3600) == 3600


def test_limits_from_the_rows_costs():
    rows = [(f"r{i}", batch.job_params(row)) for i, (_, row) in
            enumerate(batch.read_table(os.path.join(ROOT, "campaigns", "paper.table")))]
    rate = cost.calibrated_rate()
    costs = {n: cost.job_cost(p, rate)[2] for n, p in rows}
    lim = slurm.limits(rows, {n for n, _ in rows})
    assert lim["time_s"] == slurm.choose_time(max(costs.values()), lim["lead_s"])
    assert lim["ramps"] is None and lim["lead_s"] > slurm.MIN_LEAD
    ramp = dict(theta=17, to=23, rate=0.001, window=20)
    lim = slurm.limits(rows, {"r0"}, "2:00:00", ramp)
    assert lim["time_s"] == 7200
    assert lim["ramps"]["sources"] == [n for n, p in rows if p["theta"] == 17]
    assert lim["ramps"]["options"][:4] == ["--theta", "17", "--to", "23"]
    # each ramp its own limit from its own cost, whatever --time says (ramps cannot resume)
    params = dict(rows)
    for src, limit in lim["ramp_time_s"].items():
        own = cost.ramp_cost(params[src], 0.001, 23, rate)
        assert limit == slurm.choose_time(own, slurm.MIN_LEAD, margin=1.5) > 1.5 * own
    assert len(set(lim["ramp_time_s"].values())) > 1 and max(lim["ramp_time_s"].values()) > 7200
    fixed = slurm.limits(rows, {"r0"}, "2:00:00", ramp, ramp_time_text="3:00:00")
    assert set(fixed["ramp_time_s"].values()) == {10800}
    with pytest.raises(slurm.SlurmError, match="--time 5 is shorter"):
        slurm.limits(rows, {"r0"}, "5")
    with pytest.raises(slurm.SlurmError, match="--ramp-time '3h'"):
        slurm.limits(rows, {"r0"}, None, ramp, ramp_time_text="3h")


def test_calibrated_rate_is_the_median_the_committed_runs_reached(tmp_path):
    from lib.run import h5schema
    assert cost.measured_rate([3.0, 1.0, float("nan"), 0.0, 2.0]) == 2.0
    assert cost.measured_rate([]) is None
    # the committed results' own attribute, complete runs only
    rates = []
    for f in sorted(os.listdir(cost.COMMITTED)):
        if f.endswith(".h5"):
            a = h5schema.read_attrs(os.path.join(cost.COMMITTED, f))
            if a["status"] == "complete":
                rates.append(a["particle_steps_per_s"])
    assert len(rates) > 20
    assert cost.calibrated_rate() == pytest.approx(float(np.median(rates)))
    assert 1e6 < cost.calibrated_rate() < cost.RATE       # loaded: slower than unloaded
    assert cost.calibrated_rate(str(tmp_path)) == cost.RATE      # nothing measured there


def test_critical_chain_names_the_longest_chain():
    costs = {"a": 10.0, "b": 4.0, "ramp a": 20.0, "law b": 30.0}
    after = {"ramp a": ["a"], "law b": ["b"]}
    assert slurm.critical_chain(costs, after) == ["b", "law b"]
    assert slurm.critical_chain({"x": 1.0}) == ["x"] and slurm.critical_chain({}) == []


def test_parse_squeue_and_expanded_pending_ranges():
    jobs = slurm.parse_squeue("12_0|RUNNING|None\n12_[1-3,5%2]|PENDING|JobArrayTaskLimit\n"
                              "13|PENDING|Dependency\n")
    assert jobs["12_0"] == ("RUNNING", "None") and jobs["13"] == ("PENDING", "Dependency")
    assert {k for k in jobs if k.startswith("12_")} == {"12_0", "12_1", "12_2", "12_3", "12_5"}
    with pytest.raises(slurm.SlurmError, match="not 'id|state|reason'"):
        slurm.parse_squeue("garbage line\n")


def test_parse_jobcomp_and_exit_records():
    line = ("JobId=7 UserId=root(0) Name=chute:x JobState=COMPLETED StartTime=2026-12-15T00:56:20 "
            "ArrayJobId=6 ArrayTaskId=1 ExitCode=0:0 ReservationName= \n")
    rec, = slurm.parse_jobcomp(line)
    assert rec["JobState"] == "COMPLETED" and rec["ArrayTaskId"] == "1" and rec["ReservationName"] == ""
    ex = slurm.parse_exit_record("exit=4 job=7 array=6_1 restarts=2 end=2026-12-15T00:00:00Z\n")
    assert ex["exit"] == 4 and ex["restarts"] == 2 and ex["array"] == "6_1" and ex["stop"] == ""
    ex = slurm.parse_exit_record("exit=4 job=7 array=6_1 restarts=2 stop=USR1 stage=run end=x\n")
    assert ex["stop"] == "USR1" and ex["stage"] == "run"
    start = slurm.parse_start_record("job=7 array=6_1 restarts=3 start=x\n")
    assert slurm.latest_exit(ex, start, "6_1") is None          # an earlier attempt's record
    assert slurm.latest_exit(ex, dict(start, restarts=2), "6_1") is ex
    assert slurm.latest_exit(ex, None, "6_1") is ex and slurm.latest_exit(ex, None, "5_1") is None
    with pytest.raises(slurm.SlurmError, match="no exit="):
        slurm.parse_exit_record("job=7")


@pytest.mark.parametrize("args, expected", [
    (dict(result_status="complete", queued=("PENDING", "Priority")), "complete"),
    (dict(result_status=None, queued=("RUNNING", "None")), "running"),
    (dict(result_status="failed: x", queued=("PENDING", "BeginTime")), "pending (BeginTime)"),
    (dict(result_status=None, queued=("PENDING", "None")), "pending"),
    (dict(result_status="failed: overlap 0.3 > overlapMax", queued=None),
     "failed: overlap 0.3 > overlapMax"),
    (dict(result_status=None, queued=None, submitted=False), "not submitted"),
    (dict(result_status=None, queued=None, submitted=False, checkpoint=True, here=(True, 600.0)),
     "running on this machine (last checkpoint at t = 600 t0)"),
    (dict(result_status=None, queued=None, submitted=False, checkpoint=True, here=(False, 520.0)),
     "checkpointed at t = 520 t0: running the table again"),
    (dict(result_status=None, queued=None, exit_record={"exit": 2}), "failed: refused"),
    (dict(result_status=None, queued=None, exit_record={"exit": 4}, checkpoint=True),
     "failed: interrupted with a checkpoint and not requeued"),
    (dict(result_status=None, queued=None, exit_record={"exit": 4, "stop": "TERM"},
          checkpoint=True), "cancelled (SIGTERM, not the time limit): checkpoint kept"),
    (dict(result_status=None, queued=("PENDING", "BeginTime"),
          exit_record={"exit": 4, "stop": "TERM"}), "pending (BeginTime)"),   # SLURM requeued it
    (dict(result_status=None, queued=None, exit_record={"exit": 4, "stop": "USR1"},
          checkpoint=True), "failed: stopped for the time limit with a checkpoint, but not requeued"),
    (dict(result_status=None, queued=None, exit_record={"exit": 137, "stop": ""},
          checkpoint=True), "killed (signal 9, SIGKILL: out of memory, or by hand?); checkpoint kept"),
    (dict(result_status=None, queued=None, exit_record={"exit": 127, "stage": "setup"}),
     "failed: a --setup line failed (exit 127), the run did not start"),
    (dict(result_status=None, queued=None, exit_record={"exit": 5}, checkpoint=True),
     "failed: the result could not be written (exit 5"),
    (dict(result_status=None, queued=None, accounting=("TIMEOUT", "0:15"), checkpoint=True),
     "failed: TIMEOUT (exit 0:15) without an exit record; checkpoint kept"),
    (dict(result_status=None, queued=None), "failed: the task ended without a result"),
])
def test_classify(args, expected):
    assert slurm.classify(**args).startswith(expected)


def test_wall_time_is_bounded_by_the_critical_path():
    costs = {"a": 10.0, "b": 4.0, "c": 4.0, "ramp a": 20.0}
    after = {"ramp a": ["a"]}
    wall, critical = slurm.wall_time(costs, after, cores=1)
    assert wall == 38.0 and critical == 30.0
    assert slurm.wall_time(costs, after, cores=2) == (30.0, 30.0)    # a first: its ramp is long
    assert slurm.wall_time(costs, after, cores=100) == (30.0, 30.0)
    with pytest.raises(slurm.SlurmError, match="cycle"):
        slurm.wall_time({"x": 1.0, "y": 1.0}, {"x": ["y"], "y": ["x"]})
    with pytest.raises(slurm.SlurmError, match="'z'"):
        slurm.wall_time({"x": 1.0}, {"x": ["z"]})


def test_array_script_runs_each_row_as_yade_batch_does(tmp_path):
    text = slurm.array_script(root="/pkg", out="/runs/c", jobs_table="/runs/c/slurm/j.table",
                              names=["a", "b"], array="0-1%1", time_s=3600, lead_s=300,
                              partition="short", extra=["--account=geo"],
                              setup=["module load yade"])
    for want in ("#!/bin/bash\n", "#SBATCH --array=0-1%1", "#SBATCH --requeue",
                 "#SBATCH --signal=B:USR1@300", "#SBATCH --time=0-01:00:00",
                 "#SBATCH --partition=short", "#SBATCH --account=geo", "#SBATCH --nodes=1",
                 "#SBATCH --cpus-per-task=1", "{ module load yade\n}", "PACK=1",
                 '"$JOBS:$((r + 2))"', "OMP_NUM_THREADS=1", '"$ROOT/tools/yade" -n -j 1 -x',
                 'scontrol requeue "$task"', "NAMES=(\n    a \\\n    b)"):
        assert want in text, want
    # every #SBATCH line before the first command (sbatch stops reading at it)
    lines = text.splitlines()
    first_cmd = next(i for i, ln in enumerate(lines[1:], 1) if ln and not ln.startswith("#"))
    assert all(i < first_cmd for i, ln in enumerate(lines) if ln.startswith("#SBATCH"))
    script = tmp_path / "a.sbatch"
    script.write_text(text)
    assert subprocess.run(["bash", "-n", str(script)]).returncode == 0
    packed = slurm.array_script(root="/pkg", out="/o", jobs_table="/o/t", names=["a", "b", "c"],
                                array="0-1", time_s=600, lead_s=120, pack=2)
    assert "#SBATCH --cpus-per-task=2" in packed and "PACK=2" in packed
    with pytest.raises(slurm.SlurmError, match="'account=geo'"):
        slurm.array_script(root="/pkg", out="/o", jobs_table="/o/t", names=["a"], array="0",
                           time_s=60, lead_s=120, extra=["account=geo"])
    with pytest.raises(slurm.SlurmError, match="--pack must be at least 1, got 0"):
        slurm.array_script(root="/pkg", out="/o", jobs_table="/o/t", names=["a"], array="0",
                           time_s=60, lead_s=120, pack=0)
    with pytest.raises(slurm.SlurmError, match="--setup"):
        slurm.array_script(root="/pkg", out="/o", jobs_table="/o/t", names=["a"], array="0",
                           time_s=60, lead_s=120, setup=["a\nb"])


def test_plan_dependencies_ramps_afterok_figures_afterany():
    table, steps = slurm.plan(root="/pkg", out="/o", stamp="S", pending=["r1", "r2"],
                              all_names=["r0", "r1", "r2"], time_s=3600, lead_s=200,
                              ramps={"sources": ["r0", "r2"], "options": ["--to", "23"]},
                              figures=True)
    assert table == "/o/slurm/jobs-S.table"
    assert [s[0] for s in steps] == ["array", "ramp:r0", "ramp:r2", "final"]
    ids = {"array": "10", "ramp:r0": "11", "ramp:r2": "12"}
    texts = {key: render(ids) for key, _, render, _ in steps}
    assert "--dependency" not in texts["ramp:r0"]          # its run is complete already
    assert "#SBATCH --dependency=afterok:10_1" in texts["ramp:r2"]   # r2 is task 1
    assert "--only r2.h5" in texts["ramp:r2"]
    assert "#SBATCH --dependency=afterany:10:11:12" in texts["final"]
    # packed: r2 is row 1, in task 0 of two-row tasks; the ramps' own limits
    _, steps = slurm.plan(root="/pkg", out="/o", stamp="S", pending=["r1", "r2"],
                          all_names=["r0", "r1", "r2"], time_s=3600, lead_s=200, pack=2,
                          ramps={"sources": ["r0", "r2"], "options": []},
                          ramp_time_s={"r0": 600, "r2": 7200})
    texts = {key: render(ids) for key, _, render, _ in steps}
    assert "#SBATCH --array=0\n" in texts["array"]
    assert "#SBATCH --dependency=afterok:10_0" in texts["ramp:r2"]
    assert "#SBATCH --time=0-02:00:00" in texts["ramp:r2"]
    assert "#SBATCH --time=0-00:10:00" in texts["ramp:r0"]


def test_campaign_status_from_files_alone(tmp_path):
    out = tmp_path / "c"
    (out / "slurm" / "tasks").mkdir(parents=True)
    slurm.record_submission(str(out), "S", ["a", "b", "c", "d"], ["b", "c", "d"], {"array": "5"},
                            "t.table")
    (out / "slurm" / "tasks" / "c.exit").write_text("exit=3 job=8 array=5_1 restarts=0 end=x\n")
    (out / "slurm" / "tasks" / "d.exit").write_text("exit=3 job=2 array=4_0 restarts=0 end=x\n")
    states = {"a.h5": "complete", "c.h5": "failed: overlap too large"}
    lines, failed = slurm.campaign_status(
        str(out), jobs={"5_0": ("RUNNING", "None")}, accounting=None,
        result_status=lambda p: states.get(os.path.basename(p)))
    got = dict(lines)
    assert got["a"] == "complete" and got["b"] == "running"
    assert got["c"] == "failed: overlap too large"
    assert got["d"].startswith("failed: the task ended without")   # d.exit is an older task's
    assert failed


def test_dry_run_prints_scripts_and_graph_and_writes_nothing(tmp_path):
    out = tmp_path / "c"
    res = subprocess.run(["/usr/bin/python3", RUN, SMOKE, "--out", str(out), "--slurm",
                          "--dry-run", "--with-figures", "--partition", "short",
                          "--array-limit", "1"], capture_output=True, text=True, cwd=ROOT,
                         timeout=120)
    assert res.returncode == 0, res.stderr
    assert "#SBATCH --array=0-1%1" in res.stdout and "#SBATCH --partition=short" in res.stdout
    assert "final after array" in res.stdout and "afterany:<array>" in res.stdout
    assert "resume=1" in res.stdout
    assert not out.exists()


@pytest.mark.parametrize("args, words", [
    (["--time", "1h"], ["--time", "'1h'"]),
    (["--time", "3:00"], ["--time 3:00", "checkpoint lead"]),
    (["--array-limit", "0"], ["--array-limit", "0"]),
    (["--sbatch-arg", "account=x"], ["--sbatch-arg", "'account=x'"]),
])
def test_bad_slurm_options_are_refused_in_one_line(tmp_path, args, words):
    res = subprocess.run(["/usr/bin/python3", RUN, SMOKE, "--out", str(tmp_path / "c"),
                          "--slurm", "--dry-run", *args], capture_output=True, text=True,
                         cwd=ROOT, timeout=120)
    assert res.returncode == 2
    assert len(res.stderr.strip().splitlines()) == 1 and all(w in res.stderr for w in words)


def test_estimate_prints_critical_path_and_slurm_settings():
    res = subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "campaigns", "estimate"),
                          os.path.join(ROOT, "campaigns", "paper.table"), "--ramps",
                          "--cores", "8"], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert res.returncode == 0, res.stderr
    m = re.search(r"about ([\d.]+) h wall on 8 cores .*critical path ([\d.]+) h", res.stdout)
    assert m and float(m.group(1)) >= float(m.group(2)) > 0
    assert re.search(r"--time \d-\d\d:\d\d:00 .*--array-limit \d+", res.stdout)


def test_estimate_adds_each_mixture_law_after_its_run(tmp_path):
    table = tmp_path / "t.table"
    table.write_text("Dr Sr theta graded\n4 0.75 17 1\n2 0.75 18 1\n3 0.5 20 1\n")
    res = subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "campaigns", "estimate"),
                          str(table), "--laws", "--cores", "1"], capture_output=True, text=True,
                         cwd=ROOT, timeout=120)
    assert res.returncode == 0, res.stderr
    assert "3 jobs + 4 after their runs" in res.stdout          # not the 20 deg row
    assert res.stdout.count("\n  law run at 21 deg") == 2
    chain = next(ln for ln in res.stdout.splitlines() if "critical path: " in ln)
    assert "calibrated_rate" in chain and re.search(r"-> law \d+ law run at 21 deg", chain)

    # --left DIR: the done row costs nothing, its laws are planned from its result and one
    # of them has a checkpoint at a third of its cap; the other row is counted whole
    import dataclasses
    import numpy as np
    from lib.campaigns import batch
    from lib.study import frictionmethods
    from lib.run import h5schema
    from tests.test_analysis import bagnold_run
    (number, row), = [r for r in batch.read_table(table) if r[1]["Dr"] == "4"]
    p = batch.job_params(row)
    run, _ = bagnold_run(p["theta"], p["Sr"], p["Dr"])
    src = tmp_path / (batch.job_name(row, p) + ".h5")
    h5schema.write_run(src, dataclasses.replace(run, attrs=dict(run.attrs, **p)))
    rel = os.path.relpath(src, ROOT)
    jobs = frictionmethods.plan(rel, h5schema.read_run(src).attrs, batch.result_name, "c")
    top = next(j for j in jobs if j.params["theta"] == 21.0)
    np.savez(h5schema.checkpoint_sidecar(str(tmp_path / top.out)),
             ts_t=np.array([top.params["tEnd"] / 3]))
    left = subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "campaigns", "estimate"),
                           str(table), "--laws", "--cores", "1", "--left", str(tmp_path)],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert left.returncode == 0, left.stderr
    lines = left.stdout.splitlines()
    at = next(i for i, ln in enumerate(lines) if ln.startswith(f"line {number}:"))
    assert lines[at].endswith("0.00 core-h (done)")
    laws = lines[at + 1:at + 3]
    assert all("law run" in ln and "after line" not in ln for ln in laws)
    c21 = float(next(ln for ln in laws if "21 deg" in ln).split("deg:")[1].split()[0])
    c19 = float(next(ln for ln in laws if "19 deg" in ln).split("deg:")[1].split()[0])
    assert c21 == pytest.approx(2 / 3 * c19, abs=0.011)
    assert "3 jobs + 2 after their runs" in left.stdout     # only the 18 deg row's laws wait
    bad = subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "campaigns", "estimate"),
                          str(table), "--left", str(tmp_path / "nope")], capture_output=True,
                         text=True, cwd=ROOT, timeout=120)
    assert bad.returncode != 0 and "--left" in bad.stderr



def _row_result(table, row_text, **attrs):
    """A one-row table 'Dr Sr theta graded' at ``table`` and a synthetic complete result of
    its row, named as campaigns/run names it, beside it: (path, parameters, the Run)."""
    import dataclasses
    from lib.campaigns import batch
    from lib.run import h5schema
    from tests.test_analysis import bagnold_run
    table.write_text(f"Dr Sr theta graded\n{row_text}\n")
    (_, row), = batch.read_table(table)
    p = batch.job_params(row)
    run, _ = bagnold_run(p["theta"], p["Sr"], p["Dr"])
    run = dataclasses.replace(run, attrs=dict(run.attrs, **p, **attrs))
    path = table.parent / (batch.job_name(row, p) + ".h5")
    h5schema.write_run(path, run)
    return path, p, run


def test_estimate_counts_a_run_not_steady_as_done_and_plans_the_law_from_its_continuation(
        tmp_path):
    """Dr 3 Sr 1/4: its 17 deg run is complete, not steady; a later row continues it there."""
    src, _, _ = _row_result(tmp_path / "first.table", "3 0.25 17 1", steady="not steady")
    table = tmp_path / "t.table"
    table.write_text(f"Dr Sr theta graded init description\n3 0.25 17 1 * *\n"
                     f"3 0.25 17 0 {str(src)!r} cont\n3 0.25 19 0 {str(src)!r} *\n")
    res = subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "campaigns", "estimate"),
                          str(table), "--laws", "--cores", "1", "--left", str(tmp_path)],
                         capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert lines[0].endswith("0.00 core-h (done)") and "law run" not in lines[1]
    assert lines[1].startswith("line 3:") and not lines[1].endswith("(done)")
    assert sorted(ln.split(":")[0].strip() for ln in lines[2:4]) == ["law run at 19 deg",
                                                                     "law run at 21 deg"]
    assert all(ln.endswith("after line 3") for ln in lines[2:4])
    assert lines[4].startswith("line 4:") and not lines[5].startswith("  ")  # 19 deg: a law run
    fresh = subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "campaigns", "estimate"),
                            str(table), "--laws", "--cores", "1"], capture_output=True,
                           text=True, cwd=ROOT, timeout=120)
    assert fresh.returncode == 0, fresh.stderr
    assert fresh.stdout.count("\n  law run") == 2     # from the continuation only, not its init
    assert "after line 3" in fresh.stdout and "after line 2" not in fresh.stdout


def test_estimate_plans_the_continuation_of_a_law_run_still_flowing_at_its_cap(tmp_path):
    """Dr 2 Sr 1/4: its 19 deg law run ended complete, not steady; what is left is its
    continuation at 19 deg (lib.study.frictionmethods.continuation), not a slope below."""
    import dataclasses
    from lib.campaigns import batch
    from lib.study import frictionmethods
    from lib.run import h5schema
    table = tmp_path / "t.table"
    src, p, run = _row_result(table, "2 0.25 17 1")
    rel = os.path.join(os.path.relpath(tmp_path, ROOT), src.name)
    law = {j.params["theta"]: j for j in frictionmethods.plan(rel, p, batch.result_name, "c")}
    for theta, steady in ((21.0, "steady"), (19.0, "not steady")):
        h5schema.write_run(tmp_path / law[theta].out, dataclasses.replace(
            run, attrs=dict(run.attrs, **dict(p, theta=theta), steady=steady)))
    res = subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "campaigns", "estimate"),
                          str(table), "--laws", "--cores", "1", "--left", str(tmp_path)],
                         capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert res.returncode == 0, res.stderr
    lines = [ln.strip() for ln in res.stdout.splitlines()[1:4]]
    assert sorted(lines[:2]) == ["law run at 19 deg: 0.00 core-h (done)",
                                 "law run at 21 deg: 0.00 core-h (done)"]
    assert lines[2].startswith("continued at 19 deg:") and not lines[2].endswith("(done)")
    assert "18 deg" not in res.stdout


# --- on a real one-node SLURM -------------------------------------------------------------

@pytest.fixture(scope="session")
def cluster():
    c = Cluster()
    try:
        c.start()
    except Unavailable as err:
        pytest.skip(f"no one-node SLURM here: {err}")
    yield c
    c.stop()


def inside(cluster, *cmd, timeout=300):
    return cluster.run([*cmd], cwd=ROOT, timeout=timeout)


def wait_done(cluster, timeout=240, seen=None):
    """Poll squeue (0.5 s) until the queue is empty; ``seen`` collects every snapshot."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        r = inside(cluster, "squeue", "-h", "-r", "-o", slurm.SQUEUE_FORMAT)
        jobs = slurm.parse_squeue(r.stdout)
        if seen is not None:
            seen.append(jobs)
        if not jobs:
            return
        time.sleep(0.5)
    raise AssertionError(f"queue not empty after {timeout} s: {jobs}")


def jobcomp(cluster):
    return slurm.parse_jobcomp(open(cluster.jobcomp).read()) if os.path.exists(cluster.jobcomp) else []


def same_results(a, b):
    """Names of datasets that differ between two result files (bit for bit)."""
    diffs = []
    with h5py.File(a) as fa, h5py.File(b) as fb:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                x, y = obj[()], fb[name][()]
                nan = x.dtype.kind == "f"
                if x.shape != y.shape or not np.array_equal(x, y, equal_nan=nan):
                    diffs.append(name)
        fa.visititems(visit)
    return diffs



@pytest.mark.slurm
@pytest.mark.yade
def test_smoke_table_on_slurm_is_bit_identical_to_yade_batch(cluster, tmp_path):
    out, ref = tmp_path / "slurm", tmp_path / "batch"
    t0 = time.time()
    res = inside(cluster, RUN, SMOKE, "--out", str(out), "--slurm")
    assert res.returncode == 0, res.stdout + res.stderr
    seen = []
    wait_done(cluster, seen=seen)
    elapsed = time.time() - t0
    st = inside(cluster, STATUS, str(out))
    assert st.returncode == 0, st.stdout + st.stderr
    lines = st.stdout.strip().splitlines()
    assert len(lines) == 2 and all(ln.endswith("  complete") for ln in lines)
    # the yade-batch path on the same table: same names, same numbers, bit for bit
    res = subprocess.run(["/usr/bin/python3", RUN, SMOKE, "--out", str(ref)], cwd=ROOT,
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    def results_in(d):
        return sorted(f for f in os.listdir(d) if f.endswith(".h5") and not f.startswith("summary"))
    names = results_in(ref)
    assert names == results_in(out) and len(names) == 2
    for n in names:
        assert same_results(out / n, ref / n) == []
    print(f"smoke table through SLURM: {elapsed:.1f} s from submission to an empty queue")
    # both tasks ran at once, one per core
    assert any(sum(s == "RUNNING" for s, _ in snap.values()) == 2 for snap in seen) or \
        len({r["StartTime"] for r in jobcomp(cluster) if r.get("Name") == "chute:slurm"}) == 1


@pytest.mark.slurm
@pytest.mark.yade
def test_a_row_that_breaks_is_named_and_status_fails(cluster, tmp_path):
    table = tmp_path / "mixed.table"
    table.write_text("Dr Sr theta H L detectSteady tEnd tAvg sampleEvery kn seed\n"
                     "2 0.5 22 6 15 0 4 2 0.1 1e4 1\n"
                     "1 0 22 12 20 0 40 10 0.5 100 3\n")        # kn far too soft: breaks
    out = tmp_path / "c"
    res = inside(cluster, RUN, str(table), "--out", str(out), "--slurm")
    assert res.returncode == 0, res.stdout + res.stderr
    wait_done(cluster)
    st = inside(cluster, STATUS, str(out))
    assert st.returncode == 1, st.stdout + st.stderr
    got = dict(ln.split(None, 1) for ln in st.stdout.strip().splitlines())
    bad = "chute-Dr1-Sr0-theta22-H12-seed3-L20-kn100-tEnd40-tAvg10-detectSteady0"
    assert got[bad].startswith("failed:") and "overlap" in got[bad], st.stdout
    assert list(got.values()).count("complete") == 1
    rec = slurm.parse_exit_record((out / "slurm" / "tasks" / f"{bad}.exit").read_text())
    assert rec["exit"] == 3
    # submitting again leaves the complete row and runs the broken one again (result kept aside)
    res = inside(cluster, RUN, str(table), "--out", str(out), "--slurm")
    assert "1 already complete, 1 to run" in res.stdout and len(os.listdir(out / "failed")) == 1
    wait_done(cluster)
    assert inside(cluster, STATUS, str(out)).returncode == 1


def _processes(**env):
    """Pids of this machine's processes whose environment holds every NAME=VALUE of ``env``,
    with their command lines (a task's batch shell and runs carry SLURM_* and YADE_BATCH)."""
    found = []
    want = [f"{k}={v}".encode() for k, v in env.items()]
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            environ = open(f"/proc/{d}/environ", "rb").read().split(b"\0")
            cmd = open(f"/proc/{d}/cmdline", "rb").read().replace(b"\0", b" ").decode()
        except OSError:
            continue
        if all(w in environ for w in want):
            found.append((int(d), cmd))
    return found


def _until(cluster, what, seen, timeout=120):
    deadline = time.time() + timeout
    while time.time() < deadline:
        seen.append(slurm.parse_squeue(inside(cluster, "squeue", "-h", "-r", "-o",
                                              slurm.SQUEUE_FORMAT).stdout))
        if what():
            return
        time.sleep(0.3)
    raise AssertionError(f"timed out; queue {seen[-1]}")


def _says(log, text):
    return log.exists() and text in log.read_text()


@pytest.mark.slurm
@pytest.mark.yade
def test_time_limit_signal_and_preemption_requeue_and_resume(cluster, tmp_path):
    """Two long rows at once. One is preempted by a job of a higher partition (SLURM sends
    SIGTERM to every process of the task and requeues it itself: chute.py must get it once,
    and the task must not requeue itself as well); the other gets the time limit's warning
    (``scancel --batch --signal=USR1``, what ``--signal=B:USR1@LEAD`` sends) and requeues
    itself. Both checkpoint, start again and resume. The ramp jobs have their own time limit
    (not --time's), wait for their runs (afterok) through the requeues, the figures job for
    everything (afterany)."""
    table = tmp_path / "long.table"
    table.write_text(LONG_ROWS)
    out = tmp_path / "c"
    res = inside(cluster, RUN, str(table), "--out", str(out), "--slurm", "--time", "30:00",
                 "--with-ramps", "--ramp-theta", "22", "--ramp-rate", "0.1", "--ramp-window",
                 "2", "--with-figures")
    assert res.returncode == 0, res.stdout + res.stderr
    array = re.search(r"submitted: array (\d+)", res.stdout).group(1)
    rec = slurm.read_record(str(out))
    ramps = rec["submissions"][-1]["ramps"]
    names = rec["submissions"][-1]["tasks"]
    logs = [out / "logs" / f"{n}.log" for n in names]
    limits = dict(ln.split("|") for ln in
                  inside(cluster, "squeue", "-h", "-r", "-o", "%i|%l").stdout.split())
    assert limits[f"{array}_0"] == limits[f"{array}_1"] == "30:00"
    assert {limits[j] for j in ramps.values()} == {"10:00"}     # the ramps' own, from their cost
    seen = []
    _until(cluster, lambda: _says(logs[0], "\nt=") and _says(logs[1], "\nt="), seen)
    urgent = inside(cluster, "sbatch", "--parsable", "-p", "urgent", "-c", "1", "-o", "/dev/null",
                    "--wrap", "sleep 1")
    assert urgent.returncode == 0, urgent.stderr
    _until(cluster, lambda: any(seen[-1].get(f"{array}_{i}", ("",))[0] != "RUNNING"
                                for i in (0, 1)), seen)
    preempted = next(i for i in (0, 1) if seen[-1].get(f"{array}_{i}", ("",))[0] != "RUNNING")
    other = 1 - preempted
    assert not _says(logs[other], "complete:"), "the other row ended before it could be stopped"
    assert inside(cluster, "scancel", "--batch", "--signal=USR1", f"{array}_{other}").returncode == 0
    assert any(s.get(f"{array}_0", ("",))[0] == s.get(f"{array}_1", ("",))[0] == "RUNNING"
               for s in seen)
    assert all(seen[0][j] == ("PENDING", "Dependency") for j in ramps.values())
    wait_done(cluster, seen=seen)
    st = inside(cluster, STATUS, str(out))
    assert st.returncode == 0, st.stdout + st.stderr
    for i, (name, log) in enumerate(zip(names, logs)):
        text = log.read_text()
        story = "\n".join(ln for ln in text.splitlines() if not ln.startswith("t="))[-3000:]
        assert text.count("SIGTERM received") == 1, story
        assert "stopped at t=" in text and "resumed from" in text, story
        if i == preempted:
            assert "not requeued by the task" in text and "requeued\n" not in text, story
        else:
            assert "stopped for the time limit: requeued" in text, story
        assert f"complete: {out / name}.h5" in text
        ex = slurm.parse_exit_record((out / "slurm" / "tasks" / f"{name}.exit").read_text())
        assert ex["exit"] == 0 and ex["restarts"] == 1
        with h5py.File(out / f"{name}.h5") as f:
            assert f.attrs["status"] == "complete" and f.attrs["t_reached"] > 300 - 0.01
        assert not (out / f"{name}.ckpt.npz").exists()
    recs = jobcomp(cluster)
    task_of = {r["JobId"]: r.get("ArrayTaskId") for r in recs if r.get("ArrayJobId") == array}
    states = [(task_of[r["JobId"]], r["JobState"]) for r in recs if r["JobId"] in task_of]
    assert (str(preempted), "PREEMPTED") in states
    by_id = {r["JobId"]: r for r in recs}
    ends = [r["EndTime"] for r in recs
            if r.get("ArrayJobId") == array and r["JobState"] == "COMPLETED"]
    assert len(ends) == 2
    for job in ramps.values():              # ISO times compare as text
        assert by_id[job]["StartTime"] >= min(ends) and by_id[job]["JobState"] == "COMPLETED"
    final = rec["submissions"][-1]["final"]
    assert by_id[final]["StartTime"] >= max(ends + [by_id[j]["EndTime"] for j in ramps.values()])
    assert "aggregation and figures" in st.stdout


@pytest.mark.slurm
@pytest.mark.yade
def test_scancel_ends_a_task_kill_is_killed_and_status_follows_the_latest_attempt(cluster,
                                                                                  tmp_path):
    """A user's plain ``scancel`` ends a task for good (checkpoint kept, no requeue: status
    'cancelled'); a SIGKILLed run is 'killed (signal 9 ...)', not 'failed: exit 137'.
    Submitting again resumes the cancelled row from its checkpoint, and the first submission's
    ramp jobs stay listed. Then that row's task is requeued by ``scontrol requeue`` and its
    second attempt's batch shell SIGKILLed: status reports the latest attempt (ended without an
    exit record), not the first attempt's exit record."""
    table = tmp_path / "long.table"
    table.write_text(LONG_ROWS)
    out = tmp_path / "c"
    res = inside(cluster, RUN, str(table), "--out", str(out), "--slurm", "--with-ramps",
                 "--ramp-theta", "22", "--ramp-rate", "0.1", "--ramp-window", "2")
    assert res.returncode == 0, res.stdout + res.stderr
    array = re.search(r"submitted: array (\d+)", res.stdout).group(1)
    rec = slurm.read_record(str(out))
    names, ramps = rec["submissions"][-1]["tasks"], rec["submissions"][-1]["ramps"]
    logs = [out / "logs" / f"{n}.log" for n in names]
    jobs_table = os.path.join(out, "slurm", f"jobs-{rec['submissions'][-1]['stamp']}.table")
    seen = []
    _until(cluster, lambda: _says(logs[0], "\nt=") and _says(logs[1], "\nt="), seen)
    assert inside(cluster, "scancel", f"{array}_1").returncode == 0
    runs = [p for p, cmd in _processes(YADE_BATCH=f"{jobs_table}:2") if "chute.py" in cmd]
    assert len(runs) == 1
    os.kill(runs[0], 9)
    wait_done(cluster, seen=seen)
    st = inside(cluster, STATUS, str(out))
    got = dict(ln.split(None, 1) for ln in st.stdout.strip().splitlines())
    assert got[names[1]].startswith("cancelled (SIGTERM, not the time limit): checkpoint kept"), \
        st.stdout
    assert got[names[0]].startswith("killed (signal 9, SIGKILL"), st.stdout
    assert st.returncode == 1                   # a killed row needs attention; cancelled not
    assert (out / f"{names[1]}.ckpt.npz").exists()
    cancelled = [r for r in jobcomp(cluster) if r.get("ArrayJobId") == array
                 and r.get("ArrayTaskId") == "1"]
    assert [r["JobState"] for r in cancelled] == ["CANCELLED"]      # once: not requeued
    assert "not requeued by the task" in logs[1].read_text()

    # submitting again (no ramps this time) resumes the cancelled row
    res = inside(cluster, RUN, str(table), "--out", str(out), "--slurm")
    assert res.returncode == 0, res.stdout + res.stderr
    again = re.search(r"submitted: array (\d+)", res.stdout).group(1)
    idx = slurm.read_record(str(out))["submissions"][-1]["tasks"].index(names[1])
    _until(cluster, lambda: _says(logs[1], "resumed from"), seen)
    assert inside(cluster, "scancel", f"{again}_{1 - idx}").returncode == 0  # not needed here
    assert inside(cluster, "scontrol", "requeue", f"{again}_{idx}").returncode == 0
    _until(cluster, lambda: _says(logs[1], "start 2,"), seen, timeout=60)
    shells = [p for p, cmd in _processes(SLURM_ARRAY_JOB_ID=again, SLURM_ARRAY_TASK_ID=str(idx),
                                         SLURM_RESTART_COUNT="1") if "slurm_script" in cmd]
    assert shells, "no batch shell of the second attempt"
    for p in shells:
        os.kill(p, 9)
    wait_done(cluster, seen=seen)
    first = slurm.parse_exit_record((out / "slurm" / "tasks" / f"{names[1]}.exit").read_text())
    assert first["exit"] == 4 and first["restarts"] == 0 and first["array"] == f"{again}_{idx}"
    st = inside(cluster, STATUS, str(out))
    got = dict(ln.split(None, 1) for ln in st.stdout.strip().splitlines())
    assert got[names[1]].startswith("failed: the task ended without a result or an exit record"), \
        st.stdout
    for src, job in ramps.items():              # the first submission's ramps are still listed
        assert f"ramp {src} (job {job})" in st.stdout


@pytest.mark.slurm
@pytest.mark.yade
def test_packed_rows_and_setup_in_bash_on_slurm(cluster, tmp_path):
    """--pack 2: the smoke table's two rows in one task of two cores, both complete, as
    yade-batch would make them; --setup 'module load yade' runs in the job's bash, with the
    ``module`` function the submitting shell exports (as environment modules define it). A
    failing setup line fails the task before YADE starts, and status says so."""
    out = tmp_path / "packed"
    env = dict(cluster.env, **{"BASH_FUNC_module%%": '() {  echo "module $*" >&2\n}'})
    res = cluster.run([RUN, SMOKE, "--out", str(out), "--slurm", "--pack", "2", "--setup",
                       "module load yade"], cwd=ROOT, env=env)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "1 task of 2 rows" in res.stdout
    bad = tmp_path / "bad"
    res = inside(cluster, RUN, SMOKE, "--out", str(bad), "--slurm", "--setup", "false")
    assert res.returncode == 0, res.stdout + res.stderr
    wait_done(cluster)
    st = inside(cluster, STATUS, str(out))
    assert st.returncode == 0, st.stdout + st.stderr
    lines = st.stdout.strip().splitlines()
    assert len(lines) == 2 and all(ln.endswith("  complete") for ln in lines)
    array = slurm.read_record(str(out))["submissions"][-1]["array"]
    assert [r["ProcCnt"] for r in jobcomp(cluster) if r.get("ArrayJobId") == array] == ["2"]
    assert "module load yade" in "".join(p.read_text() for p in (out / "logs").glob("slurm-*.out"))
    st = inside(cluster, STATUS, str(bad))
    assert st.returncode == 1
    assert all("a --setup line failed (exit 1), the run did not start" in ln
               for ln in st.stdout.strip().splitlines())
    assert not list(bad.glob("*.h5"))


def test_the_stop_mark_is_what_the_runs_print():
    """The batch shell recognises chute.py's own SIGTERM by this text (lib.campaigns.slurm.STOP_MARK)."""
    from lib.run import runcontrol
    src = open(os.path.join(ROOT, "lib", "run", "runcontrol.py")).read()
    assert 'f"{who}: {run.interrupted} {STOP_MARK} "' in src
    assert slurm.STOP_MARK is runcontrol.STOP_MARK == "received: stopping"


STUB_YADE = r'''#!/usr/bin/python3
# stands in for tools/yade + chute.py: counts SIGTERMs, reports the first as chute.py does
import os, signal, sys, time
n = 0
def on_term(signum, frame):
    global n
    n += 1
    if n == 1:
        print("chute.py: SIGTERM received: stopping at the end of this chunk", file=sys.stderr,
              flush=True)
signal.signal(signal.SIGTERM, on_term)
line = os.environ["YADE_BATCH"].rsplit(":", 1)[1]
with open(os.environ["STUB_PID"] + "." + line, "w") as f:
    f.write(str(os.getpid()))
end = time.time() + float(os.environ.get("STUB_RUN", "30"))
while time.time() < end and n == 0:
    time.sleep(0.05)
if n:
    time.sleep(3)               # the rest of the chunk: a passed-on second SIGTERM counts here
print(f"terms={n} batch={os.environ['YADE_BATCH']} omp={os.environ['OMP_NUM_THREADS']} "
      f"cwd={os.getcwd()} args={' '.join(sys.argv[1:])} setup={os.environ.get('SETUP_DONE')}",
      flush=True)
sys.exit(4 if n else 0)
'''


def _stub_task(tmp_path, names, pack=1, setup=(), env=None):
    '''The array script around a stub run, without SLURM: (script, env, out, pid file stem).'''
    root, out, bin_ = tmp_path / "pkg", tmp_path / "runs", tmp_path / "bin"
    for d in (root / "tools", out, bin_):
        d.mkdir(parents=True, exist_ok=True)
    (root / "tools" / "yade").write_text(STUB_YADE)
    (bin_ / "scontrol").write_text(f'#!/bin/sh\necho "$@" >> {tmp_path}/scontrol.args\n')
    script = tmp_path / "a.sbatch"
    script.write_text(slurm.array_script(root=str(root), out=str(out), jobs_table="/x/j.table",
                                         names=names, array="0-1", time_s=600, lead_s=120,
                                         pack=pack, setup=setup))
    for f in (root / "tools" / "yade", bin_ / "scontrol", script):
        f.chmod(0o755)
    env = dict(os.environ, SLURM_ARRAY_JOB_ID="70", SLURM_JOB_ID="77",
               PATH=f"{bin_}:{os.environ['PATH']}", STUB_PID=str(tmp_path / "pid"), **(env or {}))
    return script, env, out


def _wait_for(path, timeout=20):
    deadline = time.time() + timeout
    while not path.exists() and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(0.2)
    return int(path.read_text())


@pytest.mark.parametrize("who", ["none", "USR1 to the shell", "TERM to the shell",
                                 "TERM to the shell and the run", "KILL to the run"])
def test_batch_shell_requeues_only_for_the_time_limit(tmp_path, who):
    '''The array script (run by its own #!/bin/bash, without SLURM) around a stub run: the time
    limit's USR1 to the batch shell (--signal=B:USR1) reaches the run once as SIGTERM and the
    shell requeues its task after exit 4; a SIGTERM to the shell (scancel --batch) or to every
    process (scancel, preemption, scontrol requeue) reaches the run once and is not followed by
    a requeue of the task's own (SLURM requeues where it wants to); a SIGKILLed run is recorded
    with exit 137. The exit record says which signal stopped the task.'''
    script, env, out = _stub_task(tmp_path, ["r0", "r1"],
                                  env=dict(SLURM_ARRAY_TASK_ID="1",
                                           STUB_RUN="1" if who == "none" else "30"))
    shell = subprocess.Popen([str(script)], env=env)
    run_pid = _wait_for(tmp_path / "pid.3")
    if who.startswith("USR1"):
        shell.send_signal(10)
    elif who.startswith("TERM"):
        shell.send_signal(15)
        if who.endswith("the run"):
            os.kill(run_pid, 15)
    elif who.startswith("KILL"):
        os.kill(run_pid, 9)
    expected = {"none": 0, "KILL to the run": 137}.get(who, 4)
    assert shell.wait(timeout=30) == expected
    log = (out / "logs" / "r1.log").read_text()
    if who != "KILL to the run":
        assert f"terms={0 if who == 'none' else 1} batch=/x/j.table:3 omp=1 cwd={out}" in log
        assert f"-n -j 1 -x {tmp_path}/pkg/yade_scripts/chute.py" in log
    rec = slurm.parse_exit_record((out / "slurm" / "tasks" / "r1.exit").read_text())
    assert rec["exit"] == expected and rec["array"] == "70_1" and rec["stage"] == "run"
    assert rec["stop"] == {"USR1 to the shell": "USR1", "TERM to the shell": "TERM",
                           "TERM to the shell and the run": "TERM"}.get(who, "")
    started = slurm.parse_start_record((out / "slurm" / "tasks" / "r1.start").read_text())
    assert started["array"] == "70_1" and started["restarts"] == 0
    requeued = tmp_path / "scontrol.args"
    if who.startswith("USR1"):
        assert requeued.read_text().split() == ["requeue", "70_1"]
    else:
        assert not requeued.exists()
    if who == "KILL to the run":
        assert "killed by signal 9 (exit 137)" in log


def test_a_packed_task_runs_its_rows_side_by_side_and_skips_the_done_ones(tmp_path):
    '''--pack 2: task 0 runs rows 0 and 1 at once; the time limit's USR1 stops both (one
    SIGTERM each) and requeues the task once; in the next attempt a row done in the first is
    not run again.'''
    script, env, out = _stub_task(tmp_path, ["r0", "r1", "r2"], pack=2,
                                  env=dict(SLURM_ARRAY_TASK_ID="0"))
    shell = subprocess.Popen([str(script)], env=env)
    _wait_for(tmp_path / "pid.2")
    _wait_for(tmp_path / "pid.3")
    shell.send_signal(10)
    assert shell.wait(timeout=30) == 4
    assert (tmp_path / "scontrol.args").read_text().split() == ["requeue", "70_0"]
    for name, line in (("r0", 2), ("r1", 3)):
        assert f"terms=1 batch=/x/j.table:{line} " in (out / "logs" / f"{name}.log").read_text()
        assert slurm.parse_exit_record((out / "slurm" / "tasks" / f"{name}.exit").read_text())[
            "exit"] == 4
    assert not (out / "logs" / "r2.log").exists()          # task 1's row
    # the next attempt, with r0 ended in this one (broken: exit 3): only r1 runs
    (out / "slurm" / "tasks" / "r0.exit").write_text(
        "exit=3 job=77 array=70_0 restarts=0 stop= stage=run end=x\n")
    for f in tmp_path.glob("pid.*"):
        f.unlink()
    again = subprocess.run([str(script)], env=dict(env, SLURM_RESTART_COUNT="1", STUB_RUN="1"),
                           timeout=60)
    assert again.returncode == 0
    assert not (tmp_path / "pid.2").exists() and (tmp_path / "pid.3").exists()
    assert "start 2" in (out / "logs" / "r1.log").read_text()
    assert "start 2" not in (out / "logs" / "r0.log").read_text()


def test_setup_lines_run_in_bash_and_a_failing_one_stops_the_task(tmp_path):
    '''--setup 'module load yade' with ``module`` a bash function exported by the submitting
    shell (as environment modules and Lmod define it): under #!/bin/bash it runs in the job's
    shell and its exports reach the run (dash, the #!/bin/sh of Debian, ignores exported
    functions: "module: not found"). A failing setup line ends the task before any run starts,
    with an exit record that says so.'''
    module = {"BASH_FUNC_module%%": '() {  export SETUP_DONE="$*"\n}'}
    script, env, out = _stub_task(tmp_path, ["r0"], setup=["module load yade"],
                                  env=dict(module, SLURM_ARRAY_TASK_ID="0", STUB_RUN="0.5"))
    assert subprocess.run([str(script)], env=env, timeout=60).returncode == 0
    assert "setup=load yade" in (out / "logs" / "r0.log").read_text()
    bad, env, out = _stub_task(tmp_path / "bad", ["r0"], setup=["module load nothing-here"],
                               env=dict(SLURM_ARRAY_TASK_ID="0", STUB_RUN="0.5"))
    res = subprocess.run([str(bad)], env=env, timeout=60, capture_output=True, text=True)
    assert res.returncode == 127 and "setup line failed (exit 127): module load" in res.stderr
    rec = slurm.parse_exit_record((out / "slurm" / "tasks" / "r0.exit").read_text())
    assert rec["stage"] == "setup" and rec["exit"] == 127
    assert not (tmp_path / "bad" / "pid.2").exists()
    line = slurm.classify(None, None, rec)
    assert line.startswith("failed: a --setup line failed (exit 127)")


def test_a_queued_row_is_left_alone_when_submitting_again(tmp_path):
    names = [batch.job_name(row, batch.job_params(row)) for _, row in batch.read_table(SMOKE)]
    out = tmp_path / "c"
    (out / "slurm").mkdir(parents=True)
    slurm.record_submission(str(out), "S", names, names, {"array": "5"}, SMOKE)
    fake = tmp_path / "bin"
    fake.mkdir()
    (fake / "squeue").write_text("#!/bin/sh\necho '5_0|RUNNING|None'\necho '9|PENDING|None'\n")
    (fake / "squeue").chmod(0o755)
    env = dict(os.environ, PATH=f"{fake}:{os.environ['PATH']}")
    res = subprocess.run(["/usr/bin/python3", RUN, SMOKE, "--out", str(out), "--slurm",
                          "--dry-run"], capture_output=True, text=True, cwd=ROOT, env=env,
                         timeout=120)
    assert res.returncode == 0, res.stderr
    assert f"queued {names[0]}: task 5_0 running, left alone" in res.stdout
    assert "0 already complete, 1 to run" in res.stdout and "1 task: " + names[1] in res.stdout
    st = subprocess.run(["/usr/bin/python3", STATUS, str(out)], capture_output=True, text=True,
                        cwd=ROOT, env=env, timeout=120)
    got = dict(ln.split(None, 1) for ln in st.stdout.strip().splitlines())
    assert got[names[0]] == "running" and got[names[1]].startswith("failed: the task ended")
    assert st.returncode == 1


def test_lock_held_sees_a_live_holder_only(tmp_path):
    import subprocess
    import sys
    from lib.run import runcontrol
    out = str(tmp_path / "r.h5")
    assert not runcontrol.lock_held(out)                       # no lock file
    open(out + ".lock", "w").close()
    assert not runcontrol.lock_held(out)                       # left behind, no holder
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys, time; sys.path.insert(0, sys.argv[2]); from lib.run import runcontrol; "
        "runcontrol.hold_lock(sys.argv[1]); print('held', flush=True); time.sleep(60)"),
        out, os.path.dirname(os.path.dirname(os.path.abspath(__file__)))],
        stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        assert runcontrol.lock_held(out)
    finally:
        holder.kill()
        holder.wait()
    assert not runcontrol.lock_held(out)


#: a reduced study of tiny scenes (seconds a run): the mono layer and two mixtures at 18 deg
#: (a start slope), their law runs and rounds to the targets at the scale of the scene
TINY_STUDY = ("Dr Sr theta H L detectSteady tEnd tAvg sampleEvery seed\n"
              "1 0 18 8 15 0 20 10 0.5 1\n"
              "2 0.5 = = = = = = = =\n"
              "2 0.75 = = = = = = = =\n")
TINY_LAWS = '{"tEnd": 20.0, "tAvg": 10.0, "detectSteady": 0, "sampleEvery": 0.5}'


def _docs_state():
    """{path: mtime} of the generated docs (docs/study.md, docs/study/): --no-docs keeps them."""
    paths = [os.path.join(ROOT, "docs", "study.md")] + [
        os.path.join(ROOT, "docs", "study", f) for f in os.listdir(os.path.join(ROOT, "docs", "study"))]
    return {p: os.path.getmtime(p) for p in paths}


def _chute_runs_of(out):
    """{pid: the jobs-table line it runs} of the chute.py processes running a row of the
    results folder ``out`` (a task's YADE_BATCH=TABLE:LINE)."""
    want = f"YADE_BATCH={out}/slurm/".encode()
    runs = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                env = open(f"/proc/{d}/environ", "rb").read().split(b"\0")
                cmd = open(f"/proc/{d}/cmdline", "rb").read()
            except OSError:
                continue
            batch_of = [e[len(b"YADE_BATCH="):].decode() for e in env if e.startswith(want)]
            if b"chute.py" in cmd and batch_of:
                table, line = batch_of[0].rsplit(":", 1)
                try:
                    runs[int(d)] = open(table).read().splitlines()[int(line) - 1]
                except (OSError, IndexError):
                    continue
    return runs


@pytest.mark.slurm
@pytest.mark.yade
def test_reproduce_slurm_runs_the_whole_study_in_rounds_as_the_local_path(cluster, tmp_path):
    """campaigns/reproduce --slurm from an empty folder on a reduced study of tiny scenes: the
    rows, the law runs with afterok on their start (the mono layer's start is no steady flow:
    its law runs are not run), the rounds to the targets planned by planning jobs as results
    come in, the aggregation at the end. One run is SIGKILLed (the next round submits it again)
    and one preempted (SLURM requeues it, it resumes). The same results as the local path
    (campaigns/run, campaigns/friction --to-targets); submitting again submits nothing."""
    table = tmp_path / "tiny.table"
    table.write_text(TINY_STUDY)
    out, ref = tmp_path / "slurm", tmp_path / "local"
    docs_before = _docs_state()
    t0 = time.time()
    res = inside(cluster, REPRODUCE, "--slurm", "--no-docs", "--law-settings", TINY_LAWS,
                 str(table), str(out))
    assert res.returncode == 0, res.stdout + res.stderr
    assert "planning job" in res.stdout and "--dependency=afterok" in "".join(
        p.read_text() for p in (out / "slurm").glob("*-array.sbatch"))
    seen, killed, preempted, first_seen = [], None, False, {}
    deadline = time.time() + 900
    while time.time() < deadline:
        jobs = slurm.parse_squeue(inside(cluster, "squeue", "-h", "-r", "-o",
                                         slurm.SQUEUE_FORMAT).stdout)
        seen.append(jobs)
        runs = _chute_runs_of(out)
        for pid in runs:
            first_seen.setdefault(pid, time.time())
        laws = [pid for pid, line in runs.items() if "-extended" not in line
                and "-init_chute-Dr2-Sr0.5-theta18" in line and time.time() > first_seen[pid] + 1]
        if killed is None and laws:
            os.kill(laws[0], 9)             # a law run of Dr 2 Sr 1/2, under way
            killed = runs[laws[0]]
        elif killed and not preempted and runs:
            r = inside(cluster, "sbatch", "--parsable", "-p", "urgent", "-c",
                       str(cluster.cpus), "-o", "/dev/null", "--wrap", "sleep 1")
            assert r.returncode == 0, r.stderr
            preempted = True
        if not jobs and len(seen) > 3:
            time.sleep(3)
            if not slurm.parse_squeue(inside(cluster, "squeue", "-h", "-r", "-o",
                                             slurm.SQUEUE_FORMAT).stdout):
                break
        time.sleep(0.5)
    elapsed = time.time() - t0
    assert killed and preempted
    st = inside(cluster, STATUS, str(out))
    assert st.returncode == 0, st.stdout + st.stderr
    got = dict(ln.split(None, 1) for ln in st.stdout.strip().splitlines())
    mono_laws = [n for n in got if n.startswith("chute-Dr1-Sr0-theta2") or
                 n.startswith("chute-Dr1-Sr0-theta19")]
    assert mono_laws and all(got[n].startswith("not run: ") for n in mono_laws), st.stdout
    assert any(ln.startswith("aggregation (job ") and ln.endswith("  complete")
               for ln in st.stdout.splitlines()), st.stdout
    assert list(out.glob("summary*")), "no aggregation in the folder"
    rows = {k: v for k, v in got.items() if k.startswith("chute-") and k not in mono_laws}
    assert docs_before == _docs_state(), "the aggregation-only run regenerated the docs"
    assert all(v == "complete" for v in rows.values()), st.stdout
    recs = jobcomp(cluster)
    assert "PREEMPTED" in {r["JobState"] for r in recs}
    # the local path on the same table and the same plan
    for cmd in ([RUN, str(table), "--out", str(ref)],
                [os.path.join(ROOT, "campaigns", "friction"), "--table", str(table), "--dir",
                 str(ref), "--to-targets", "--law-settings", TINY_LAWS]):
        r = subprocess.run(["/usr/bin/python3", *cmd], cwd=ROOT, capture_output=True,
                           text=True, timeout=900)
        assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    def results_in(d):
        return sorted(f for f in os.listdir(d) if f.endswith(".h5") and not f.startswith("summary"))
    # the same plan, but which points a law's extension design picks follows the points'
    # values, and a resumed run and every run after it may differ from the local path (below):
    # the extensions are compared as a set of laws, every other result by name
    ext = "-extended.h5"
    assert ([n for n in results_in(ref) if not n.endswith(ext)]
            == [n for n in results_in(out) if not n.endswith(ext)])
    laws_extended = [{n.split("-theta")[0] for n in results_in(d) if n.endswith(ext)}
                     for d in (ref, out)]
    assert laws_extended[0] == laws_extended[1] and laws_extended[0]
    names = sorted(set(results_in(ref)) & set(results_in(out)))
    resumed = [n for n in names if "resumed from" in (out / "logs" / (n[:-3] + ".log")).read_text()]
    differ = [n for n in names if same_results(out / n, ref / n)]
    # a resumed run may differ in its last digits, and so then may every run started from it
    start = {}
    for n in names:
        with h5py.File(out / n, "r") as f:
            start[n] = os.path.basename(str(f.attrs.get("init", "")))
    carried = set(resumed)
    while True:
        more = {n for n in names if start[n] in carried} - carried
        if not more:
            break
        carried |= more
    assert set(differ) <= carried, (differ, resumed)
    print(f"killed the run of table line {killed!r}")
    print(f"reduced study through SLURM: {elapsed:.0f} s, {len(names)} results, "
          f"{len(slurm.planning_jobs(slurm.read_record(str(out))))} planning jobs; resumed "
          f"{resumed}, differing from the local path {differ}")
    again = inside(cluster, REPRODUCE, "--slurm", "--no-docs", "--law-settings", TINY_LAWS,
                   str(table), str(out))
    assert again.returncode == 0 and "nothing to submit" in again.stdout, again.stdout
    assert "submitted: array" not in again.stdout


def _entry(name, role, start="", mix=(2.0, 0.5), theta=17.0, wall=60.0, t=100.0):
    from lib.study import catalogue
    return catalogue.Entry(path=name + ".h5", name=name, kind="run", role=role, start=start,
                           mixture=mix, theta=theta, H=30.0, L=40.0, seed=1, status="complete",
                           usable="", t_reached=t, work=wall / 2, attrs={"wall_time": wall})


def test_study_graph_waits_for_starts_and_rounds_and_replays_on_n_cores():
    """Each run after its start; a run below after a planning job after every law run of its
    mixture; the extensions after one after that run below; ramps left out."""
    from lib.campaigns import estimate
    es = [_entry("p", "profile", wall=100), _entry("l19", "law", "p.h5", theta=19, wall=50),
          _entry("l21", "law", "p.h5", theta=21, wall=80),
          _entry("c21", "law-continued", "l21.h5", theta=21, wall=40),
          _entry("b16", "below", "p.h5", theta=16, wall=30),
          _entry("x19", "extension", "l19.h5", theta=19, wall=20),
          _entry("q", "profile", mix=(4.0, 0.5), wall=10)]
    costs, after = estimate.study_graph(es)
    assert after["l19"] == ["p"] and after["c21"] == ["l21"]
    plan1 = "plan: Dr 2 Sr 0.5 round 1"
    assert costs[plan1] == estimate.ROUND_S and sorted(after[plan1]) == ["c21", "l19", "l21"]
    assert after["b16"] == ["p", plan1]
    assert after["x19"] == ["l19", "plan: Dr 2 Sr 0.5 extensions"]
    r = estimate.study_estimate(es, 64)
    # p, l21, c21, round, b16, extensions round, x19
    assert r["critical"] == pytest.approx(100 + 80 + 40 + 30 + 30 + 30 + 20)
    assert r["wall"] == pytest.approx(r["critical"]) and r["jobs"] == 7
    assert r["core_h"] == pytest.approx(330 / 3600)
    assert [j for j, _ in r["chain"]][:3] == ["p", "l21", "c21"]
    one = estimate.study_estimate(es, 1)
    assert one["wall"] == pytest.approx(330 + 2 * estimate.ROUND_S)    # one after another
    work = estimate.study_estimate(es, 64, "work")
    assert work["core_h"] == pytest.approx(165 / 3600)
    # the run below with the first round: after its start only, and the round after it too
    costs, after = estimate.study_graph(es, below_first=True)
    ext = "plan: Dr 2 Sr 0.5 extensions"
    assert after["b16"] == ["p"] and plan1 not in costs
    assert sorted(after[ext]) == ["b16", "c21", "l19", "l21"]
    early = estimate.study_estimate(es, 64, below_first=True)
    assert early["critical"] == pytest.approx(100 + 80 + 40 + 30 + 20)   # b16 and a round off it
    assert early["core_h"] == pytest.approx(r["core_h"])
    # the extension as two parts side by side, each after what it waited for; without a
    # correlation time (these entries have no run) a part is half the extension
    costs, after = estimate.study_graph(es, split=2)
    parts = ["x19 [part 1/2]", "x19 [part 2/2]"]
    assert "x19" not in costs and all(after[p] == ["l19", "plan: Dr 2 Sr 0.5 extensions"]
                                      for p in parts)
    assert [costs[p] for p in parts] == [10.0, 10.0]


def test_a_split_extension_pays_its_decorrelation_in_every_part():
    from lib.campaigns import estimate
    # 1000 t0 for 600 s, tau 50 t0: each of 4 parts averages 250 t0 after 100 t0
    assert estimate.split_extension(600.0, 1000.0, 50.0, 4) == pytest.approx([210.0] * 4)
    assert estimate.split_extension(600.0, 1000.0, 1e4, 2) == pytest.approx([900.0] * 2)
    with pytest.raises(ValueError, match="parts must be a whole number >= 2"):
        estimate.split_extension(600.0, 1000.0, 50.0, 1)


def test_estimate_study_gives_the_plan_the_replay_and_the_target():
    res = subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "campaigns", "estimate"),
                          "--study", "--cores", "64"], capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.strip().splitlines()
    assert [ln.split()[0] for ln in lines[:3]] == ["cap", "work", "wall"]
    assert all(" on  64 cores: " in ln for ln in lines[:3])
    assert lines[3].startswith("critical chain (work): profile ")
    assert lines[-1].startswith("target: <= 1 h wall on 64 cores and <= 10 core-h")


def test_two_submissions_within_one_second_get_their_own_stamps():
    # a planning job submits several arrays at once: each needs its own jobs table
    from lib.campaigns import slurmqueue
    stamps = [slurmqueue.stamp() for _ in range(50)]
    assert len(set(stamps)) == len(stamps)
    assert all(s.endswith(f"Z-{os.getpid()}") for s in stamps)
