"""campaigns/ramps' decisions (lib/campaigns/rampjobs.py): which steady runs a ramp starts
from, which ramps are done and which run again. No YADE."""
import dataclasses
import os

from lib.campaigns import driver, rampjobs
from lib.run import h5schema
from tests.test_analysis import bagnold_run


def test_a_ramp_starts_from_a_steady_run_at_its_slope_with_a_final_state(tmp_path):
    run, _ = bagnold_run(17.0)
    for name, attrs in (("a", {}), ("b", {"steady": "not steady"}), ("c", {"theta": 19.0})):
        h5schema.write_run(tmp_path / f"{name}.h5", dataclasses.replace(
            run, attrs=dict(run.attrs, **attrs)))
    h5schema.write_run(tmp_path / "summary.h5", run)
    # no /final arrays: only where the schema-1 scene is there
    assert rampjobs.ramp_sources(str(tmp_path), 17.0) == []
    open(h5schema.final_scene(str(tmp_path / "a.h5")), "w").close()
    open(h5schema.final_scene(str(tmp_path / "b.h5")), "w").close()
    assert rampjobs.ramp_sources(str(tmp_path), 17.0) == [str(tmp_path / "a.h5")]
    assert rampjobs.ramp_sources(str(tmp_path), 17.0, only="x/b.h5") == []
    assert rampjobs.ramp_sources(str(tmp_path), 19.0) == []


def test_a_complete_ramp_is_done_any_other_set_aside_and_run_again(tmp_path):
    names = {"a": "complete", "b": "failed: overlap"}
    for n in names:
        (tmp_path / f"{n}-ramp+0.001-to23.h5").touch()
    todo, done, aside = rampjobs.ramp_plan(
        [f"/r/{n}.h5" for n in "abc"], str(tmp_path), 0.001, 23.0,
        status=lambda path: names[os.path.basename(path)[0]])
    ramp = lambda n: str(tmp_path / f"{n}-ramp+0.001-to23.h5")  # noqa: E731
    assert done == [ramp("a")] and aside == [ramp("b")]
    assert todo == [("/r/b.h5", ramp("b")), ("/r/c.h5", ramp("c"))]


def test_a_ramp_runs_through_tools_yade_single_threaded():
    assert rampjobs.ramp_command("s.h5", "o.h5", 0.005, 21.0, 20.0) == [
        os.path.join(driver.ROOT, "tools", "yade"), "-n", "-j", "1", "-x",
        os.path.join(driver.ROOT, "yade_scripts", "ramp.py"), "source=s.h5", "rate=0.005",
        "thetaEnd=21.0", "window=20.0", "out=o.h5"]
