"""analysis/ scripts on bad input: one line naming the file and the reason, the
other files still used, a non-zero exit; no empty fit; no shaded window without samples."""
import dataclasses
import os
import shutil
import subprocess

import h5py
import numpy as np
import pytest

from lib.run import h5schema
from tests.conftest import ROOT
from tests.test_analysis import bagnold_run


def script(name, *args):
    return subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "analysis", name), *map(str, args)],
                          capture_output=True, text=True, timeout=300)


#: a committed result (compressed arrays, a summary, a final configuration)
COMMITTED = os.path.join(ROOT, "campaigns", "results", "paper", "chute-Dr1-Sr0-theta17-H30-seed1.h5")


def damage(path):
    """Overwrite 3000 bytes of ``path`` from byte 10000 (a bad copy or disk, not a truncation)."""
    with open(path, "r+b") as f:
        f.seek(10000)
        f.write(b"Z" * 3000)


@pytest.fixture
def bad(tmp_path):
    """{case: (path, reason words)} of files that are no readable result."""
    good = tmp_path / "big.h5"
    with h5py.File(good, "w") as f:
        f["x"] = np.arange(30000.0)
    trunc = tmp_path / "trunc.h5"
    trunc.write_bytes(good.read_bytes()[:2000])
    text = tmp_path / "text.h5"
    text.write_text("a text file\n")
    empty = tmp_path / "empty.h5"
    h5py.File(empty, "w").close()
    over = tmp_path / "overwritten.h5"          # a real result: its metadata is hit
    shutil.copyfile(COMMITTED, over)
    damage(over)
    return {"overwritten": (over, "damaged"),
            "missing": (tmp_path / "missing.h5", "no such file"),
            "truncated": (trunc, "truncated HDF5 file (2000 of"),
            "text": (text, "not an HDF5 file"),
            "empty": (empty, "not a chute result")}


def one_line_each(stderr, script_name, bad):
    for path, words in bad.values():
        lines = [ln for ln in stderr.splitlines() if ln.startswith(f"{script_name}: {path}: ")]
        assert len(lines) == 1 and words in lines[0], (path, stderr)
    assert "Traceback" not in stderr


def test_plot_run_reports_every_bad_file_and_plots_the_others(tmp_path, bad):
    run, _ = bagnold_run(20)
    h5schema.write_run(tmp_path / "good.h5", run)
    files = [p for p, _ in bad.values()] + [tmp_path / "good.h5"]
    res = script("plot_run.py", *files, "--out", tmp_path / "png")
    assert res.returncode == 2
    one_line_each(res.stderr, "plot_run.py", bad)
    assert f"5 of 6 files not plotted" in res.stderr
    assert (tmp_path / "png" / "good-profiles.png").stat().st_size > 10000
    assert (tmp_path / "png" / "good-timeseries.png").exists()


def test_a_failed_run_shades_no_window_without_samples():
    from analysis.plot_run import shaded_window
    run, _ = bagnold_run(20)
    t = np.linspace(0, 30, 61)                        # broken at t = 30, window from 2900
    failed = h5schema.Run(attrs=dict(run.attrs, status="failed: overlap", t_avg_from=2900.0,
                                     t_reached=30.0),
                          profiles=None, timeseries={k: t.copy() for k in h5schema.TIMESERIES})
    assert shaded_window(failed) is None
    # one that failed inside its window: shaded up to its last sample only
    inside = dataclasses.replace(failed, attrs=dict(failed.attrs, t_avg_from=20.0, t_reached=35.0))
    assert shaded_window(inside) == (20.0, 30.0)


def test_friction_law_without_a_fit_says_why_and_writes_nothing(tmp_path):
    run, _ = bagnold_run(20)
    h5schema.write_run(tmp_path / "one.h5", run)
    res = script("friction_law.py", tmp_path / "one.h5", "--out", tmp_path / "out")
    assert res.returncode == 1
    assert "friction_law.py: no fit: 1 steady points, need >= 2 distinct slopes/I" in res.stderr
    assert not (tmp_path / "out").exists()
    moving = dataclasses.replace(run, attrs=dict(run.attrs, steady="not steady"))
    h5schema.write_run(tmp_path / "moving.h5", moving)
    res = script("friction_law.py", tmp_path / "moving.h5", "--out", tmp_path / "out")
    assert res.returncode == 1 and "no fit: 0 steady points" in res.stderr
    assert "skip" in res.stderr and "'not steady'" in res.stderr


def test_friction_law_fits_the_good_files_and_reports_the_bad_ones(tmp_path, bad):
    files = []
    for theta in (17, 20, 23):
        run, _ = bagnold_run(theta)
        h5schema.write_run(tmp_path / f"r{theta}.h5", run)
        files.append(tmp_path / f"r{theta}.h5")
    res = script("friction_law.py", *files, *[p for p, _ in bad.values()], "--out", tmp_path / "out")
    assert res.returncode == 2
    one_line_each(res.stderr, "friction_law.py", bad)
    assert "5 of 8 files unreadable" in res.stderr
    assert (tmp_path / "out" / "friction_law.csv").read_text().count("\n") == 2   # header, the steady fit


def test_ramp_vs_steady_on_bad_files(tmp_path, bad):
    path, words = bad["truncated"]
    run, _ = bagnold_run(20)
    h5schema.write_run(tmp_path / "s.h5", run)
    res = script("ramp_vs_steady.py", path, tmp_path / "s.h5")
    assert res.returncode == 1 and res.stderr.strip() == f"ramp_vs_steady.py: {path}: " + \
        res.stderr.strip().split(": ", 2)[2] and words in res.stderr
    # a chute result where the ramp should be: named as such
    res = script("ramp_vs_steady.py", tmp_path / "s.h5", tmp_path / "s.h5")
    assert res.returncode == 1 and "a chute run file, not a theta-ramp result" in res.stderr


@pytest.mark.parametrize("name", ["check_run.py", "compare_runs.py"])
def test_check_and_compare_runs_name_a_bad_file_in_one_line(bad, name, tmp_path):
    for case, (path, words) in bad.items():
        args = [path] if name == "check_run.py" else [path, path, "--out", tmp_path / "c"]
        res = script(name, *args)
        assert res.returncode == 2, (case, res.stderr[-500:])
        assert "Traceback" not in res.stderr and words in res.stderr.strip().splitlines()[0]


def test_paper_figures_carries_on_past_a_bad_file_and_exits_1(bad, tmp_path):
    run, _ = bagnold_run(17, sr=0.5, dr=4.0)
    h5schema.write_run(tmp_path / "good.h5", run)
    res = script("paper_figures.py", bad["truncated"][0], bad["text"][0], tmp_path / "good.h5",
                 "--out", tmp_path / "fig")
    assert res.returncode == 1 and "Traceback" not in res.stderr
    assert "truncated HDF5 file" in res.stderr and "not an HDF5 file" in res.stderr
    assert (tmp_path / "fig" / "fig2b.png").exists()
