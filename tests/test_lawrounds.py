"""campaigns/friction's decisions (lib/campaigns/lawrounds.py) and the drivers' shared rules
(lib/campaigns/driver.py), on synthetic results: which options and sources are refused and in
which words, what is left to run, kept or submitted and after what. No YADE, no SLURM."""
import dataclasses
import os
import sys

import pytest

from lib.campaigns import batch, driver, lawrounds
from lib.run import h5schema
from lib.study import frictionmethods as fm
from tests.test_analysis import bagnold_run
from tests.conftest import ROOT

START = "chute-Dr2-Sr0.25-theta17-H30-seed1-graded1.h5"


def write(path, theta=17.0, **attrs):
    """A steady synthetic chute result at ``theta`` (deg), its attributes replaced by ``attrs``."""
    run, _ = bagnold_run(theta, 0.25, 2.0)
    h5schema.write_run(path, dataclasses.replace(run, attrs=dict(run.attrs, graded=1, **attrs)),
                       overwrite=True)
    return path


@pytest.mark.parametrize("text, words", [
    ("[1, 2]", "--law-settings '[1, 2]': not a JSON object"),
    ("{tEnd: 5}", "--law-settings '{tEnd: 5}': Expecting property name enclosed in double quotes"),
])
def test_law_settings_are_a_json_object_or_refused_naming_the_option(text, words):
    with pytest.raises(ValueError) as err:
        lawrounds.parse_law_settings(text)
    assert str(err.value).startswith(words)
    assert lawrounds.parse_law_settings(None) is None
    assert lawrounds.parse_law_settings('{"tEnd": 5}') == {"tEnd": 5}


def test_slurm_and_to_targets_are_method_c_only():
    lawrounds.check_options("c", slurm=True, to_targets=True)
    with pytest.raises(ValueError, match=r"^--slurm runs method c, got --methods abc$"):
        lawrounds.check_options("abc", slurm=True)
    with pytest.raises(ValueError, match=r"^--to-targets extends method c's points, got "
                                         r"--methods b$"):
        lawrounds.check_options("b", to_targets=True)
    lawrounds.check_options("abc")


def test_the_results_folder_is_dir_or_the_first_source_s_or_the_table_s(tmp_path):
    assert lawrounds.results_folder(None, [str(tmp_path / "a.h5")]) == str(tmp_path)
    assert lawrounds.results_folder(str(tmp_path)) == str(tmp_path)
    paper = lawrounds.results_folder(None, table="campaigns/paper.table")
    assert paper == os.path.join(ROOT, "campaigns", "results", "paper")
    with pytest.raises(ValueError, match=r"results/nosuch' is not a results folder$"):
        lawrounds.results_folder(None, table="x/nosuch.table")
    with pytest.raises(ValueError, match=r"^--dir=None is not a results folder$"):
        lawrounds.results_folder(None, [])
    with pytest.raises(ValueError, match=r"^--dir='/no/such' is not a results folder$"):
        lawrounds.results_folder("/no/such", [])


def test_a_named_source_that_is_no_steady_flow_is_refused_a_table_row_left_out(tmp_path):
    steady = write(tmp_path / START)
    moving = write(tmp_path / "moving.h5", steady="not steady")
    checked, left = lawrounds.sources_of([str(steady)], [str(moving)], str(tmp_path))
    assert [p for p, _ in checked] == [str(steady)] and checked[0][1]["theta"] == 17.0
    assert left == [("moving.h5", "flow 'not steady'")]
    with pytest.raises(ValueError) as err:
        lawrounds.sources_of([str(moving)], [], str(tmp_path))
    assert str(err.value) == f"source {moving} is not a complete steady chute result"
    # a source is taken from the results folder, wherever it was named
    checked, _ = lawrounds.sources_of(["elsewhere/" + START], [], str(tmp_path))
    assert checked[0][0] == str(tmp_path / START)
    _, left = lawrounds.sources_of([], [str(tmp_path / "none.h5")], str(tmp_path))
    assert left == [("none.h5", "unreadable")]


def job(out, needs=(), kind="run", theta=19.0, **p):
    return fm.Job("c", kind, dict(Dr=2.0, Sr=0.25, theta=theta, **p), out, tuple(needs))


def test_pending_leaves_out_what_ran_to_its_end_keeps_failures_and_known_names(tmp_path):
    write(tmp_path / "done.h5", 19.0)
    write(tmp_path / "unsteady.h5", 19.0, steady="not steady")      # ran to its end too
    write(tmp_path / "failed.h5", 21.0, status="failed: overlap")
    jobs = [job("done.h5"), job("unsteady.h5"), job("failed.h5"), job("new.h5"),
            job("started.h5")]
    todo, kept = lawrounds.pending(jobs, str(tmp_path), known={"started.h5"})
    assert [j.out for j in todo] == ["new.h5"] and [j.out for j in kept] == ["failed.h5"]


def test_the_plan_is_said_with_its_counts_kept_failures_and_needs():
    jobs = [job("a.h5"), job("b.h5", needs=["a.h5", "s.h5"]), job("f.h5")]
    assert lawrounds.plan_lines(jobs, jobs[:2], jobs[2:]) == [
        "3 jobs: 0 complete, 2 to run",
        "  failed before, kept, not run again: f.h5 (delete it to run it again)",
        "  c run a.h5",
        "  c run b.h5 (after a.h5, s.h5)"]
    assert lawrounds.plan_lines(jobs, [], []) == ["3 jobs: 3 complete, 0 to run"]


def test_a_run_is_submitted_unless_done_failed_queued_or_submitted_too_often(tmp_path):
    write(tmp_path / "done.h5", 19.0)
    write(tmp_path / "failed.h5", 21.0, status="failed: overlap")
    record = {"submissions": [{"tasks": ["lost"]}] * lawrounds.MAX_SUBMISSIONS
              + [{"tasks": ["again"]}]}
    queued = {"queued": ("7_0", "PENDING", "None")}
    out = str(tmp_path)
    assert lawrounds.submittable("new", out, queued, record) == (True, None)
    assert lawrounds.submittable("again", out, queued, record) == (True, None)
    for name in ("done", "failed", "queued"):
        assert lawrounds.submittable(name, out, queued, record) == (False, None)
    assert lawrounds.submittable("lost", out, queued, record) == (
        False, "  not submitted again: lost (submitted 3 times without a result; see its log)")


def test_law_runs_are_grouped_by_the_queued_tasks_they_start_from(tmp_path):
    write(tmp_path / "start.h5")
    queued = {"queued-start": ("9_1", "RUNNING", "None"), "other": ("9_0", "PENDING", "None")}
    jobs = [job("a.h5", ["start.h5"]), job("a.h5", ["start.h5"]),        # planned twice
            job("b.h5", ["queued-start.h5"], theta=21.0),
            job("c.h5", ["start.h5", "queued-start.h5", "other.h5"]),
            job("d.h5", ["missing.h5"]),                                 # a later round
            job("r.h5", ["start.h5"], kind="ramp"),                      # not through SLURM
            job("no.h5", ["start.h5"])]
    groups = lawrounds.law_groups(jobs, str(tmp_path), queued, lambda name: name != "no")
    assert {k: [r["theta"] for r in v] for k, v in groups.items()} == {
        (): ["19.0"], ("9_1",): ["21.0"], ("9_0", "9_1"): ["19.0"]}
    assert groups[()][0] == batch.table_row(jobs[0].params)


def test_the_planning_job_runs_the_command_again_with_its_options():
    site = driver.Site("short", ("--account=x",), ("module load yade",))
    cmd = lawrounds.planning_command("t.table", "/r/out", site, True, "study", '{"tEnd": 5}',
                                     python="/py")
    assert cmd == ["/py", os.path.join(driver.ROOT, "campaigns", "friction"), "--table",
                   os.path.abspath("t.table"), "--dir", "/r/out", "--slurm", "--partition=short",
                   "--sbatch-arg=--account=x", "--setup=module load yade", "--to-targets",
                   "--docs", "study", "--law-settings", '{"tEnd": 5}']
    assert lawrounds.planning_command("t.table", "/o", driver.Site(), python="/py")[-1] == \
        "--slurm"


def test_a_chute_job_runs_through_campaigns_run_with_the_deadline_handed_on(tmp_path):
    p = dict(Dr=2.0, Sr=0.25, theta=19.0, graded=1)
    j = fm.Job("c", "run", p, batch.result_name(p))
    cmd = lawrounds.command(j, "res", str(tmp_path), deadline=1e9 + 0.4, rate=2.5e5)
    table = str(tmp_path / (j.out[:-3] + ".table"))
    assert cmd == [sys.executable, os.path.join(driver.ROOT, "campaigns", "run"), table,
                   "--out", "res", "--jobs", "1", "--until", "@1000000000", "--rate", "250000.0"]
    (_, row), = batch.read_table(table)
    assert batch.result_name(batch.job_params(row)) == j.out
    assert lawrounds.command(j, "res", str(tmp_path))[-2:] == ["--jobs", "1"]


def test_drive_refuses_in_one_line_before_any_work(tmp_path, capsys):
    def refused(**options):
        assert lawrounds.drive(**options) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("campaigns/friction: refused: ")
        return err.strip()[len("campaigns/friction: refused: "):]

    assert refused(methods="ab", slurm=True) == "--slurm runs method c, got --methods ab"
    assert refused(law_settings="3") == "--law-settings '3': not a JSON object"
    assert refused(until="7 pm").startswith("--until='7 pm': give a local time HH:MM")
    assert refused(directory=str(tmp_path / "none")) == \
        f"--dir={str(tmp_path / 'none')!r} is not a results folder"
    moving = write(tmp_path / "moving.h5", steady="not steady")
    rel = os.path.relpath(str(moving), driver.ROOT)
    assert refused(sources=[str(moving)], dry_run=True) == \
        f"source {rel} is not a complete steady chute result"
    assert not os.path.exists(tmp_path / "none")


def test_site_options_are_passed_on_as_given():
    assert driver.Site().args() == []
    assert driver.Site("p", ("--qos=x", "--account=y"), ("a b",)).args() == [
        "--partition=p", "--sbatch-arg=--qos=x", "--sbatch-arg=--account=y", "--setup=a b"]
    assert driver.until_args(None, 1.0) == []
    assert driver.until_args(99.6, 3e5) == ["--until", "@100", "--rate", "300000.0"]


def test_only_committed_results_are_refused_each_in_its_own_line():
    problems = [("r/a.h5", "failed: unreadable result (truncated)"),
                ("r/b.h5", "failed: overlap"), ("r/c.h5", "complete but with other parameters")]
    lines = driver.committed_refusals(problems, tracked=lambda paths: {"r/a.h5", "r/c.h5"})
    assert lines == [
        "r/a.h5 is a committed result and cannot be read (truncated): `git checkout -- r/a.h5` "
        "restores it",
        "r/c.h5 is a committed result (complete but with other parameters); it is not moved: "
        "`git rm r/c.h5` (or move it) to run it again"]
    assert driver.committed_refusals(problems, tracked=lambda paths: set()) == []


def test_a_deadline_is_announced_unless_a_driver_handed_it_on(capsys):
    now = 1.0e9
    assert driver.deadline(None, now) is None
    assert driver.deadline("+30", now) == now + 1800.0
    assert capsys.readouterr().out.startswith("sitting until ")
    assert driver.deadline(f"@{now + 60:.0f}", now) == now + 60.0
    assert driver.deadline("+30", now, announce=False) == now + 1800.0
    assert capsys.readouterr().out == ""
    with pytest.raises(ValueError, match=r"^--until='soon': give a local time HH:MM"):
        driver.deadline("soon", now)


def test_a_job_left_for_the_next_sitting_is_named_with_its_cost():
    from lib.campaigns import sitting
    assert sitting.left_line("a.h5", 1530.0) == (
        "left for the next sitting: a.h5 (up to 26 core-min, does not end by the deadline)")
    assert sitting.left_line("a.h5", 60.0, "18:10").endswith("(up to 1 core-min, does not end "
                                                             "by 18:10)")


def test_the_last_job_goes_once_after_the_newest_result(tmp_path):
    out = str(tmp_path)
    none = {"submissions": [{"final": None}]}
    assert lawrounds.last_job(none, {}, out) == ("submit", None)
    record = {"submissions": [{"final": "70"}, {"final": "77"}]}
    assert lawrounds.last_job(record, {"77": ("PENDING", "Dependency")}, out) == ("queued", "77")
    assert lawrounds.last_job(record, {}, out) == ("submit", None)     # it never ran
    write(tmp_path / START)
    tasks = tmp_path / "slurm" / "tasks"
    tasks.mkdir(parents=True)
    (tasks / "final.exit").write_text("exit=0 job=77\n")
    os.utime(tmp_path / START, (1e9, 1e9))
    assert lawrounds.last_job(record, {}, out) == ("done", "77")
    (tasks / "final.exit").write_text("exit=1 job=77\n")
    assert lawrounds.last_job(record, {}, out) == ("submit", None)     # it failed: again
    (tasks / "final.exit").write_text("exit=0 job=77\n")
    os.utime(tasks / "final.exit", (1e9 - 10, 1e9 - 10))
    assert lawrounds.last_job(record, {}, out) == ("submit", None)     # a result came after it
