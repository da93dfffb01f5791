"""campaigns/status and campaigns/aggregate as functions (lib/campaigns/folders.py): a folder's
rows from its files alone, the exit status they give, and a summary that refuses an
unreadable file. No YADE, no SLURM."""
import dataclasses

from lib.campaigns import folders
from lib.run import h5schema
from tests.test_analysis import bagnold_run


def results_folder(tmp_path):
    run, _ = bagnold_run(20.0)
    h5schema.write_run(tmp_path / "steady.h5", run)
    h5schema.write_run(tmp_path / "broken.h5", dataclasses.replace(
        run, attrs=dict(run.attrs, status="failed: overlap")))
    return tmp_path


def test_a_folder_s_rows_from_its_files_and_a_failed_row_fails_the_status(tmp_path, capsys):
    d = results_folder(tmp_path)
    lines, failed, reached = folders.status_lines(str(d))
    assert lines == [("broken", "failed: overlap"), ("steady", "complete")]
    assert failed and reached
    assert folders.print_status(str(d)) == 1
    assert capsys.readouterr().out == "broken  failed: overlap\nsteady  complete\n"
    (d / "broken.h5").unlink()
    assert folders.print_status(str(d)) == 0


def test_status_refuses_a_missing_folder_or_a_bad_table_in_one_line(tmp_path, capsys):
    assert folders.print_status(str(tmp_path / "none")) == 2
    assert capsys.readouterr().err == \
        f"campaigns/status: DIR {str(tmp_path / 'none')!r} is not a directory\n"
    (tmp_path / "t.table").write_text("theta\n95\n")
    assert folders.print_status(str(tmp_path), str(tmp_path / "t.table")) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("campaigns/status: theta=95")


def test_the_summary_has_one_row_per_run_and_refuses_an_unreadable_file(tmp_path, capsys):
    d = results_folder(tmp_path)
    assert [r["name"] for r in folders.collect(str(d))] == ["broken", "steady"]
    assert folders.write_summary(str(d)) == 0
    assert (d / "summary.csv").exists() and (d / "summary.h5").exists()
    (d / "bad.h5").write_bytes((d / "steady.h5").read_bytes()[:3000])
    (d / "summary.csv").unlink()
    assert folders.write_summary(str(d)) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith(f"campaigns/aggregate: {d / 'bad.h5'}: ")
    assert err[1] == f"campaigns/aggregate: refused: 1 unreadable file(s) in {d}; nothing written"
    assert not (d / "summary.csv").exists()
    assert folders.write_summary(str(tmp_path / "empty")) == 1
