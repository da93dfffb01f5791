"""campaigns/run's decisions (lib/campaigns/tablerun.py) on tables and fake result folders:
which rows and folders are refused and in which words, which rows run, are skipped, left to
another driver or moved aside, which fit in a sitting and how each ended. No YADE."""
import os

import pytest

from lib.campaigns import driver, tablerun
from lib.physics import params
from lib.run import h5schema


def table(tmp_path, text):
    t = tmp_path / "t.table"
    t.write_text(text)
    return str(t)


def test_rows_are_validated_named_and_their_start_made_absolute(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rows = tablerun.read_rows(table(tmp_path, "Sr theta init description\n"
                                              "0 20 * flat\n0.5 21 'start.h5' *\n"))
    assert [r.number for r in rows] == [2, 3]
    assert rows[0].name == "flat" and rows[0].params["theta"] == 20.0
    assert rows[1].name.startswith("chute-Dr") and "-theta21-" in rows[1].name
    assert rows[1].params["init"] == str(tmp_path / "start.h5")
    assert rows[1].row["init"] == repr(str(tmp_path / "start.h5"))


@pytest.mark.parametrize("text, message", [
    ("theta out\n20 'x.h5'\n", "tables must not set `out`: campaigns/run names results"),
    ("theta\n20\n95\n", "{t}:3: theta="),
    ("theta description\n20 a\n21 a\n", "rows give the same run twice: ['a']"),
    ("theta description\n20 a/b\n", "description='a/b' may hold only letters, digits, -_.+"),
])
def test_a_bad_table_is_refused_naming_the_line_and_the_parameter(tmp_path, text, message):
    with pytest.raises(ValueError) as err:
        tablerun.read_rows(table(tmp_path, text))
    assert "\n" not in str(err.value)
    assert str(err.value).startswith(message.format(t=tmp_path / "t.table"))


def test_an_out_a_table_cannot_hold_or_a_root_a_shell_splits_is_refused():
    with pytest.raises(ValueError) as err:
        tablerun.check_out("/r/a b")
    assert str(err.value) == ("--out: '/r/a b' must not contain blanks or '#' (it goes into a "
                              "yade-batch table)")
    with pytest.raises(ValueError, match=r"^the package's path '/p q' may hold only letters"):
        tablerun.check_out("/r/o", local=True, root="/p q")
    tablerun.check_out("/r/o", local=False, root="/p q")        # SLURM checks blanks itself


def test_each_row_runs_is_skipped_left_alone_or_has_its_earlier_result_moved(tmp_path):
    rows = tablerun.read_rows(table(tmp_path, "theta description\n" + "".join(
        f"20 {n}\n" for n in ("new", "done", "changed", "broken", "queued", "held"))))
    status = {"done": "complete", "changed": "complete", "broken": "failed: overlap"}
    s = tablerun.sort_rows(
        rows, "/r", queued={"queued": ("5_2", "PENDING", "None")}, elsewhere={"held"},
        status=lambda path: status.get(os.path.basename(path)[:-3]),
        differing=lambda path, p: {"kn": (1.0, 2.0)} if "changed" in path else {})
    assert [n for n, *_ in s.pending] == ["new", "changed", "broken"]
    assert s.skipped == ["done"]
    assert s.moves == [("changed", "/r/changed.h5",
                        "complete but with other parameters {'kn': (1.0, 2.0)}"),
                       ("broken", "/r/broken.h5", "failed: overlap")]
    assert s.lines == ["  queued queued: task 5_2 pending, left alone",
                       "  being run by another campaigns/run: held (left to it)"]
    name, path, job, p = s.pending[0]
    assert job["description"] == "new" and job["out"] == repr("/r/new.h5")
    assert job["resume"] == "1" and job["theta"] == repr(20.0)


def test_a_row_at_defaults_gets_explicit_values_for_yade(tmp_path):
    row, = tablerun.read_rows(table(tmp_path, "theta H\n* 12\n"))
    job = tablerun.yade_job(row, "/r/x.h5")
    assert job["theta"] == repr(params.THETA0) and job["H"] == repr(12.0)
    assert set(job) == {"theta", "H", "description", "out", "resume"}


def test_a_sitting_takes_the_rows_that_end_in_time_and_names_the_others():
    pending = [(n, f"/r/{n}.h5", {}, {"c": c}) for n, c in
               (("a", 1800.0), ("b", 3000.0), ("c", 1500.0))]
    taken, lines = tablerun.in_sitting(pending, 1, 3600.0,
                                       cost_left=lambda p, path, rate: p["c"])
    assert [j[0] for j in taken] == ["a", "c"]
    assert lines == ["  left for the next sitting: b (up to 50 core-min, does not end by the "
                     "deadline)"]


def test_a_row_without_its_result_failed_unless_the_deadline_paused_it(tmp_path):
    out = str(tmp_path)
    ckpt = os.path.join(out, "ckpt.h5")
    open(h5schema.checkpoint_sidecar(ckpt), "w").close()
    pending = [(n, os.path.join(out, n + ".h5"), {}) for n in ("ok", "ckpt", "none", "bad")]
    status = {"ok": "complete", "bad": "failed: overlap"}
    st = lambda path: status.get(os.path.basename(path)[:-3])  # noqa: E731
    log = lambda n: os.path.join(out, "logs", n + ".log")  # noqa: E731
    assert tablerun.ending(pending, out, stopped=True, status=st) == (
        [("none", "no result file", log("none")), ("bad", "failed: overlap", log("bad"))],
        ["ckpt"])
    failed, paused = tablerun.ending(pending, out, stopped=False, status=st)
    assert paused == [] and failed[0] == (
        "ckpt", "interrupted, checkpoint kept: running the table again resumes it", log("ckpt"))


def test_drive_refuses_in_one_line_before_any_work(tmp_path, capsys):
    t = table(tmp_path, "theta\n20\n")

    def refused(*args, **options):
        assert tablerun.drive(*args, **options) == driver.REFUSED
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("campaigns/run: refused: ")
        return err.strip()[len("campaigns/run: refused: "):]

    out = str(tmp_path / "o")
    assert refused(t, out, until="+5", slurm_req=tablerun.SlurmRequest()) == \
        "--until is for this machine; on SLURM give --time"
    assert refused(t, out, until="25:00").startswith("--until='25:00': give a local time")
    assert refused(str(tmp_path / "none.table"), out).startswith("[Errno 2] No such file")
    assert refused(table(tmp_path, "theta\n20\n20\n"), out).startswith(
        "rows give the same run twice: ['chute-")
    assert not os.path.exists(out)


def test_a_driver_frees_the_rows_it_will_not_run_for_another_driver(tmp_path):
    from lib.run import runcontrol
    out = str(tmp_path)
    names = ["a", "b", "c"]
    try:
        assert tablerun.claim_rows(out, names, look_only=False) == set()
        held = lambda n: runcontrol.lock_held(os.path.join(out, "logs", n))  # noqa: E731
        assert all(held(n) for n in names)
        tablerun.free_rows(out, names, running=["a"])     # b complete, c left for the next sitting
        assert held("a") and not held("b") and not held("c")
        assert tablerun.claim_rows(out, ["c"], look_only=True) == set()   # free for another driver
    finally:
        runcontrol.release_all()
