"""campaigns/reproduce's decisions (lib/campaigns/studysteps.py): the study's folders and
steps, the damaged committed results it refuses in one line each, and its refusals before any
work. No YADE, no SLURM."""
import os

import pytest

from lib.campaigns import driver, studysteps as ss
from lib.run import h5schema
from tests.test_analysis import bagnold_run

PY = "/usr/bin/python3"


def test_the_paper_s_study_has_the_longer_cell_folder_too():
    assert ss.folders("campaigns/paper.table", "d") == ["d", "campaigns/results/cell"]
    assert ss.folders("campaigns/reduced.table", "d") == ["d"]


def test_the_steps_hand_the_sitting_and_the_dry_run_on():
    assert ss.steps("campaigns/reduced.table", "r", None, 1e5, False) == [
        ("runs", [PY, "campaigns/run", "campaigns/reduced.table", "--out", "r"]),
        ("friction laws", [PY, "campaigns/friction", "--table", "campaigns/reduced.table",
                           "--dir", "r"])]
    sit = ["--until", "@1000", "--rate", "100000.0"]
    assert ss.steps("campaigns/paper.table", "p", 999.7, 1e5, True, to_targets=True) == [
        ("runs", [PY, "campaigns/run", "campaigns/paper.table", "--out", "p", *sit,
                  "--dry-run"]),
        ("friction laws", [PY, "campaigns/friction", "--table", "campaigns/paper.table",
                           "--dir", "p", *sit, "--dry-run", "--to-targets"]),
        ("longer-cell runs", [PY, "campaigns/run", "campaigns/cell.table", "--out",
                              "campaigns/results/cell", *sit, "--dry-run"])]


def test_slurm_submits_the_longer_cells_then_the_first_round_on_the_site():
    site = driver.Site("p", ("--qos=x",), ())
    assert ss.slurm_steps("campaigns/paper.table", "d", site, dry_run=True) == [
        [PY, "campaigns/run", "campaigns/cell.table", "--out", "campaigns/results/cell",
         "--slurm", "--partition=p", "--sbatch-arg=--qos=x", "--dry-run"],
        [PY, "campaigns/friction", "--table", "campaigns/paper.table", "--dir", "d", "--slurm",
         "--to-targets", "--docs", "study", "--partition=p", "--sbatch-arg=--qos=x",
         "--dry-run"]]
    assert ss.slurm_steps("t", "d", driver.Site(), no_docs=True, law_settings="{}") == [
        [PY, "campaigns/friction", "--table", "t", "--dir", "d", "--slurm", "--to-targets",
         "--docs", "aggregate", "--law-settings", "{}"]]


def test_a_damaged_result_is_refused_only_if_it_is_committed(tmp_path):
    run, _ = bagnold_run(17.0)
    good, bad = tmp_path / "good.h5", tmp_path / "bad.h5"
    h5schema.write_run(good, run)
    bad.write_bytes(good.read_bytes()[:5000])
    lines = ss.damaged_committed([str(tmp_path), str(tmp_path / "none")],
                                 tracked=lambda paths: set(paths))
    assert len(lines) == 1
    assert lines[0].startswith(f"{bad} is a committed result and cannot be read (")
    assert lines[0].endswith(f"): `git checkout -- {bad}` restores it")
    assert ss.damaged_committed([str(tmp_path)], tracked=lambda paths: set()) == []


def test_drive_refuses_in_one_line_before_any_work(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)                 # drive works from the package's root

    def refused(*args, **options):
        assert ss.drive(*args, **options) == driver.REFUSED
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("campaigns/reproduce: refused: ")
        return err.strip()[len("campaigns/reproduce: refused: "):]

    assert refused("no.table", str(tmp_path)) == "TABLE='no.table' is not a file"
    table = "campaigns/smoke.table"
    assert refused(table, str(tmp_path), until="7 pm").startswith("--until='7 pm': give")
    assert refused(table, str(tmp_path), slurm=True, commit=True) == (
        "--until and --commit are for this machine; on SLURM the jobs' time limits come from "
        "their costs")
    assert os.listdir(tmp_path) == []
