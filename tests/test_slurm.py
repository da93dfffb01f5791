"""Campaigns through SLURM job arrays (lib/slurm.py, campaigns/run --slurm, campaigns/status).

The unit tests need nothing; the ``slurm`` tests run a real one-node SLURM on this machine in a
private network namespace (tests/one_node_slurm.py, started once per session) and skip, with
the reason, only where it cannot be started (not root, slurm-wlm or munge not installed:
tools/ensure-test-deps). About a minute in all, most of it the requeue test.
"""
import os
import re
import subprocess
import time

import h5py
import numpy as np
import pytest

from lib import batch, slurm
from tests.conftest import ROOT
from tests.one_node_slurm import Cluster, Unavailable

RUN = os.path.join(ROOT, "campaigns", "run")
STATUS = os.path.join(ROOT, "campaigns", "status")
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
    cost = {n: batch.job_cost(p)[2] for n, p in rows}
    lim = slurm.limits(rows, {n for n, _ in rows})
    assert lim["time_s"] == slurm.choose_time(max(cost.values()), lim["lead_s"])
    assert lim["ramps"] is None and lim["lead_s"] > slurm.MIN_LEAD
    lim = slurm.limits(rows, {"r0"}, "2:00:00", dict(theta=17, to=23, rate=0.001, window=20))
    assert lim["time_s"] == lim["ramp_time_s"] == 7200
    assert lim["ramps"]["sources"] == [n for n, p in rows if p["theta"] == 17]
    assert lim["ramps"]["options"][:4] == ["--theta", "17", "--to", "23"]
    with pytest.raises(slurm.SlurmError, match="--time 5 is shorter"):
        slurm.limits(rows, {"r0"}, "5")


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
    assert ex["exit"] == 4 and ex["restarts"] == 2 and ex["array"] == "6_1"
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
    for want in ("#SBATCH --array=0-1%1", "#SBATCH --requeue", "#SBATCH --signal=B:TERM@300",
                 "#SBATCH --time=0-01:00:00", "#SBATCH --partition=short",
                 "#SBATCH --account=geo", "#SBATCH --cpus-per-task=1", "module load yade",
                 '"$JOBS:$((i + 2))"', "OMP_NUM_THREADS=1", '"$ROOT/tools/yade" -n -j 1 -x',
                 'scontrol requeue "${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}"', "0) name=a ;;", "1) name=b ;;"):
        assert want in text, want
    # every #SBATCH line before the first command (sbatch stops reading at it)
    lines = text.splitlines()
    first_cmd = next(i for i, ln in enumerate(lines[1:], 1) if ln and not ln.startswith("#"))
    assert all(i < first_cmd for i, ln in enumerate(lines) if ln.startswith("#SBATCH"))
    script = tmp_path / "a.sbatch"
    script.write_text(text)
    assert subprocess.run(["sh", "-n", str(script)]).returncode == 0
    with pytest.raises(slurm.SlurmError, match="'account=geo'"):
        slurm.array_script(root="/pkg", out="/o", jobs_table="/o/t", names=["a"], array="0",
                           time_s=60, lead_s=120, extra=["account=geo"])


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
    assert res.stdout.count("law run at 21 deg") == 2

    # --left DIR: the done row costs nothing, its laws are planned from its result and one
    # of them has a checkpoint at a third of its cap; the other row is counted whole
    import dataclasses
    import numpy as np
    from lib import batch, frictionmethods, h5schema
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
    from lib import batch, h5schema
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
    assert lines[4].startswith("line 4:") and "law run" not in lines[5]   # 19 deg: a law run
    fresh = subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "campaigns", "estimate"),
                            str(table), "--laws", "--cores", "1"], capture_output=True,
                           text=True, cwd=ROOT, timeout=120)
    assert fresh.returncode == 0, fresh.stderr
    assert fresh.stdout.count("law run") == 2       # from the continuation only, not its init
    assert "after line 3" in fresh.stdout and "after line 2" not in fresh.stdout


def test_estimate_plans_the_continuation_of_a_law_run_still_flowing_at_its_cap(tmp_path):
    """Dr 2 Sr 1/4: its 19 deg law run ended complete, not steady; what is left is its
    continuation at 19 deg (lib.frictionmethods.continuation), not a slope below."""
    import dataclasses
    from lib import batch, frictionmethods, h5schema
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
    names = sorted(f for f in os.listdir(ref) if f.endswith(".h5"))
    assert names == sorted(f for f in os.listdir(out) if f.endswith(".h5")) and len(names) == 2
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


@pytest.mark.slurm
@pytest.mark.yade
def test_sigterm_requeue_resume_and_dependent_jobs(cluster, tmp_path):
    """Two long rows at once; SIGTERM to task 0 through its batch shell (scancel --batch) and
    to every process of task 1 (scancel --full: chute.py must get it once, not twice); both
    checkpoint, requeue themselves and resume. The ramp jobs wait for their runs (afterok)
    through the requeue, the figures job for everything (afterany)."""
    table = tmp_path / "long.table"
    table.write_text(LONG_ROWS)
    out = tmp_path / "c"
    res = inside(cluster, RUN, str(table), "--out", str(out), "--slurm", "--with-ramps",
                 "--ramp-theta", "22", "--ramp-rate", "0.1", "--ramp-window", "2",
                 "--with-figures")
    assert res.returncode == 0, res.stdout + res.stderr
    array = re.search(r"submitted: array (\d+)", res.stdout).group(1)
    rec = slurm.read_record(str(out))
    ramps = rec["submissions"][-1]["ramps"]
    names = rec["submissions"][-1]["tasks"]
    logs = [out / "logs" / f"{n}.log" for n in names]
    # task 1 first (scancel --full), then task 0 (--batch) once task 1 has requeued itself:
    # task 1's plain job id is the array's, and a requeue by that id would kill task 0 as well
    seen = []

    def until(what, timeout=90):
        deadline = time.time() + timeout
        while time.time() < deadline:
            seen.append(slurm.parse_squeue(inside(cluster, "squeue", "-h", "-r", "-o",
                                                  slurm.SQUEUE_FORMAT).stdout))
            if what():
                return
            time.sleep(0.3)
        raise AssertionError(f"timed out; queue {seen[-1]}")

    def says(i, text):
        return logs[i].exists() and text in logs[i].read_text()

    until(lambda: says(1, "\nt=") and says(0, "\nt="))
    assert inside(cluster, "scancel", "--full", "--signal=TERM", f"{array}_1").returncode == 0
    until(lambda: says(1, "requeued"))
    assert not says(0, "complete:"), "task 0 ended before it could be interrupted"
    assert inside(cluster, "scancel", "--batch", "--signal=TERM", f"{array}_0").returncode == 0
    # two at once, one per core; the ramps wait for their runs
    assert any(s.get(f"{array}_0", ("",))[0] == s.get(f"{array}_1", ("",))[0] == "RUNNING"
               for s in seen)
    assert all(seen[0][j] == ("PENDING", "Dependency") for j in ramps.values())
    wait_done(cluster, seen=seen)
    assert any(s.get(f"{array}_0", ("",))[0] == "PENDING" for s in seen)  # requeued, waited
    st = inside(cluster, STATUS, str(out))
    assert st.returncode == 0, st.stdout + st.stderr
    for name, log in zip(names, logs):
        text = log.read_text()
        story = "\n".join(ln for ln in text.splitlines() if not ln.startswith("t="))[-3000:]
        assert text.count("SIGTERM received") == 1, story
        assert "stopped at t=" in text and "requeued" in text and "resumed from" in text, story
        assert f"complete: {out / name}.h5" in text
        ex = slurm.parse_exit_record((out / "slurm" / "tasks" / f"{name}.exit").read_text())
        assert ex["exit"] == 0 and ex["restarts"] == 1
        with h5py.File(out / f"{name}.h5") as f:
            assert f.attrs["status"] == "complete" and f.attrs["t_reached"] > 300 - 0.01
        assert not (out / f"{name}.ckpt.npz").exists()
    recs = {r["JobId"]: r for r in jobcomp(cluster)}
    ends = [r["EndTime"] for r in recs.values()
            if r.get("ArrayJobId") == array and r["JobState"] == "COMPLETED"]
    assert len(ends) == 2
    for job in ramps.values():              # ISO times compare as text
        assert recs[job]["StartTime"] >= min(ends) and recs[job]["JobState"] == "COMPLETED"
    final = rec["submissions"][-1]["final"]
    assert recs[final]["StartTime"] >= max(ends + [recs[j]["EndTime"] for j in ramps.values()])
    assert "aggregation and figures" in st.stdout


def test_the_stop_mark_is_what_the_runs_print():
    """The batch shell recognises chute.py's own SIGTERM by this text (lib.slurm.STOP_MARK)."""
    from lib import runcontrol
    src = open(os.path.join(ROOT, "lib", "runcontrol.py")).read()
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
with open(os.environ["STUB_PID"], "w") as f:
    f.write(str(os.getpid()))
end = time.time() + float(os.environ.get("STUB_RUN", "30"))
while time.time() < end and n == 0:
    time.sleep(0.05)
if n:
    time.sleep(3)               # the rest of the chunk: a passed-on second SIGTERM counts here
print(f"terms={n} batch={os.environ['YADE_BATCH']} omp={os.environ['OMP_NUM_THREADS']} "
      f"cwd={os.getcwd()} args={' '.join(sys.argv[1:])}", flush=True)
sys.exit(4 if n else 0)
'''


@pytest.mark.parametrize("who", ["none", "shell", "shell and run"])
def test_batch_shell_passes_sigterm_on_once_and_requeues_after_exit_4(tmp_path, who):
    """The array script without SLURM, around a stub run: SIGTERM to the batch shell only
    (--signal=B:, scancel --batch) or to every process (scancel --full, preemption) reaches the
    run exactly once; exit 4 makes the shell requeue its own job; the exit record is written."""
    root, out, bin_ = tmp_path / "pkg", tmp_path / "runs", tmp_path / "bin"
    for d in (root / "tools", out, bin_):
        d.mkdir(parents=True)
    (root / "tools" / "yade").write_text(STUB_YADE)
    (bin_ / "scontrol").write_text(f'#!/bin/sh\necho "$@" > {tmp_path}/scontrol.args\n')
    for f in (root / "tools" / "yade", bin_ / "scontrol"):
        f.chmod(0o755)
    script = tmp_path / "a.sbatch"
    script.write_text(slurm.array_script(root=str(root), out=str(out), jobs_table="/x/j.table",
                                         names=["r0", "r1"], array="0-1", time_s=600,
                                         lead_s=120))
    env = dict(os.environ, SLURM_ARRAY_TASK_ID="1", SLURM_ARRAY_JOB_ID="70", SLURM_JOB_ID="77",
               PATH=f"{bin_}:{os.environ['PATH']}", STUB_PID=str(tmp_path / "pid"),
               STUB_RUN="1" if who == "none" else "30")
    shell = subprocess.Popen(["sh", str(script)], env=env)
    deadline = time.time() + 20
    while not (tmp_path / "pid").exists() and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(0.2)
    run_pid = int((tmp_path / "pid").read_text())
    if who != "none":
        shell.send_signal(15)
        if who == "shell and run":
            os.kill(run_pid, 15)
    assert shell.wait(timeout=30) == (0 if who == "none" else 4)
    log = (out / "logs" / "r1.log").read_text()
    assert f"terms={0 if who == 'none' else 1} batch=/x/j.table:3 omp=1 cwd={out}" in log
    assert f"-n -j 1 -x {root}/yade_scripts/chute.py" in log
    rec = slurm.parse_exit_record((out / "slurm" / "tasks" / "r1.exit").read_text())
    assert rec["exit"] == (0 if who == "none" else 4) and rec["array"] == "70_1"
    requeued = tmp_path / "scontrol.args"
    assert (requeued.read_text().split() == ["requeue", "70_1"]) if who != "none" else \
        not requeued.exists()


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
    from lib import runcontrol
    out = str(tmp_path / "r.h5")
    assert not runcontrol.lock_held(out)                       # no lock file
    open(out + ".lock", "w").close()
    assert not runcontrol.lock_held(out)                       # left behind, no holder
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys, time; sys.path.insert(0, sys.argv[2]); from lib import runcontrol; "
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
