"""campaigns/keep's decisions (lib/campaigns/keeping.py): where results are kept, what a pass
commits and says, and that an unreadable file is named once. No YADE, no git commit."""
import os

from lib.campaigns import driver, keeping
from lib.run import h5schema
from tests.test_analysis import bagnold_run


def test_results_are_kept_in_campaigns_results_under_the_folder_s_name():
    r = os.path.join(driver.ROOT, "campaigns", "results")
    assert keeping.destination("/tmp/x/heights") == os.path.join(r, "heights")
    assert keeping.destination(os.path.join(r, "paper")) == os.path.join(r, "paper")
    assert keeping.destination("/tmp/x/heights", into="/d") == "/d"
    assert keeping.destination(r + "-other/paper") == os.path.join(r, "paper")


def test_a_pass_commits_the_untracked_finished_results_but_not_the_unreadable():
    new = keeping.to_commit(["/d/a.h5", "/d/b.h5", "/d/c.h5", "/d/notes.txt"],
                            ["/d/a.h5", "/d/b.h5", "/d/old.h5"], bad={"/d/b.h5"})
    assert new == ["/d/a.h5"]


def test_the_commit_names_the_folder_and_each_result():
    msg = keeping.commit_message(["/r/c/a.h5", "/r/c/b.h5"], "/r/c", root="/r",
                                 describe=lambda p: os.path.basename(p) + ": steady")
    assert msg == ("results: 2 finished job(s) of c, kept as soon as they ended\n\n"
                   "a.h5: steady\nb.h5: steady")


def test_an_unreadable_file_is_named_once_and_left_alone(tmp_path, capsys):
    run, _ = bagnold_run(17.0)
    h5schema.write_run(tmp_path / "good.h5", run)
    (tmp_path / "bad.h5").write_bytes((tmp_path / "good.h5").read_bytes()[:4000])
    reported = set()
    for _ in range(2):
        bad = keeping.report_unreadable([str(tmp_path), str(tmp_path) + "/"], reported, {})
        assert bad == {str(tmp_path / "bad.h5")}
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"keep: {tmp_path / 'bad.h5'}: ")
    assert err[0].endswith("; neither brought nor committed")


def test_a_source_that_is_no_folder_is_refused(tmp_path, capsys):
    assert keeping.drive(str(tmp_path / "none")) == 2
    assert capsys.readouterr().err == \
        f"campaigns/keep: SRC={str(tmp_path / 'none')!r} is not a directory\n"
