"""Schema 2 result files: the flow summary and the final configuration round-trip, schema-1
files still read, and the summary is lib.run.summary's rule applied to the stored profiles."""
import shutil

import h5py
import numpy as np
import pytest

from lib.run import h5schema, summary
from lib.physics import scene
from tests.test_analysis import B, PHI, bagnold_run


def _start(rng, n=40, n_bed=50):
    gr = scene.Grains(d=rng.uniform(0.8, 1.2, n), large=rng.random(n) < 0.3,
                      pos=rng.uniform(0, 30, (n, 2)))
    return scene.Start(grains=gr, vel=rng.normal(size=(n, 2)), omega=rng.normal(size=n),
                       bed=scene.Bed(x=np.sort(rng.uniform(0, 50, n_bed)), d=np.ones(n_bed)),
                       ly=71.5)


def test_summary_and_final_round_trip_exactly(tmp_path):
    run, _ = bagnold_run(20)
    rng = np.random.default_rng(3)
    run.final = _start(rng)
    run.summary = dict(summary.flow_summary(run), error_model=summary.ERROR_MODEL)
    h5schema.write_run(tmp_path / "r.h5", run)
    back = h5schema.read_run(tmp_path / "r.h5")
    assert set(back.summary) == set(h5schema.SUMMARY) | {"error_model"}
    for k in h5schema.SUMMARY:
        assert back.summary[k] == pytest.approx(run.summary[k], nan_ok=True)
    assert back.summary["error_model"] == summary.ERROR_MODEL
    f = back.final
    assert np.array_equal(f.grains.pos, run.final.grains.pos)       # bit for bit: init= needs it
    assert np.array_equal(f.grains.large, run.final.grains.large) and f.grains.large.dtype == bool
    assert np.array_equal(f.vel, run.final.vel) and np.array_equal(f.omega, run.final.omega)
    assert np.array_equal(f.bed.x, run.final.bed.x) and f.ly == 71.5
    assert h5schema.read_final(tmp_path / "r.h5").grains.d.tolist() == run.final.grains.d.tolist()
    with h5py.File(tmp_path / "r.h5") as h:
        assert h.attrs["schema_version"] == 2
        assert h["final/pos"].compression == "gzip"


def test_stored_summary_is_what_readers_get_and_matches_the_rule(tmp_path):
    run, _ = bagnold_run(22)
    run.summary = dict(summary.flow_summary(run), error_model=summary.ERROR_MODEL)
    h5schema.write_run(tmp_path / "r.h5", run)
    back = h5schema.read_run(tmp_path / "r.h5")
    fresh = summary.flow_summary(back)
    assert summary.of(back)["I_D"] == back.summary["I_D"]
    for k in ("I_D", "I_D_err", "mu_star", "vx_mean", "vx_slip", "vx_surface"):
        assert fresh[k] == pytest.approx(back.summary[k], rel=1e-12, nan_ok=True)
        assert fresh[k] == pytest.approx(run.summary[k], rel=1e-12, nan_ok=True)
    # the Bagnold layer's I_D is its construction's, the slip is its lowest bin's v_x
    assert back.summary["I_D"] == pytest.approx((np.tan(np.radians(22)) - PHI) / B, rel=0.02)
    assert back.summary["vx_slip"] == pytest.approx(run.profiles.vx[0])


def test_schema_1_files_are_still_read_without_summary_or_final(tmp_path):
    run, _ = bagnold_run(20)
    h5schema.write_run(tmp_path / "r.h5", run)
    with h5py.File(tmp_path / "r.h5", "a") as h:
        h.attrs["schema_version"] = 1
    old = h5schema.read_run(tmp_path / "r.h5")
    assert old.summary is None and old.final is None
    assert np.isfinite(summary.of(old)["I_D"])          # computed from the profiles instead


def test_summary_refuses_a_partial_dict(tmp_path):
    run, _ = bagnold_run(20)
    run.summary = {"I_D": 0.1}
    with pytest.raises(ValueError, match="summary lacks"):
        h5schema.write_run(tmp_path / "r.h5", run)
    assert not (tmp_path / "r.h5").exists()


def _v1_copy(src, dst):
    """A schema-1 file of the same run (what chute.py wrote before schema 2)."""
    import shutil
    shutil.copyfile(src, dst)
    with h5py.File(dst, "a") as h:
        for g in ("summary", "final"):
            if g in h:
                del h[g]
        h.attrs["schema_version"] = 1


def test_bring_upgrades_a_schema_1_run_and_never_replaces(tmp_path):
    from lib.study import results
    run, _ = bagnold_run(20)
    run.final = _start(np.random.default_rng(5))
    run.summary = dict(summary.flow_summary(run), error_model=summary.ERROR_MODEL)
    h5schema.write_run(tmp_path / "v2.h5", run)
    (tmp_path / "src").mkdir()
    _v1_copy(tmp_path / "v2.h5", tmp_path / "src" / "a.h5")
    assert results.finished(tmp_path / "src") == [str(tmp_path / "src" / "a.h5")]
    got = results.bring(str(tmp_path / "src" / "a.h5"), str(tmp_path / "dest"),
                        lambda src: run.final)
    back, ref = h5schema.read_run(got), h5schema.read_run(tmp_path / "v2.h5")
    assert back.attrs["schema_version"] == 2
    assert np.array_equal(back.final.grains.pos, run.final.grains.pos)
    for k in h5schema.SUMMARY:                     # errors widened once, as in a chute.py file
        assert back.summary[k] == pytest.approx(ref.summary[k], rel=1e-12, nan_ok=True)
    np.testing.assert_allclose(back.profiles.vx_err, ref.profiles.vx_err, rtol=1e-12)
    assert results.bring(str(tmp_path / "src" / "a.h5"), str(tmp_path / "dest"), None) is None
    assert results.sizes(tmp_path / "dest") == {"a.h5": (tmp_path / "dest" / "a.h5").stat().st_size}
    # a result campaigns/run set aside (git-ignored failed/) is not part of the kept data
    (tmp_path / "dest" / "failed").mkdir()
    shutil.copy(tmp_path / "dest" / "a.h5", tmp_path / "dest" / "failed" / "a.2026.h5")
    assert list(results.sizes(tmp_path / "dest")) == ["a.h5"]


@pytest.mark.yade
def test_a_result_carries_its_final_state_and_init_needs_no_scene_file(tmp_path):
    """The /final arrays are the YADE scene's state bit for bit (the schema-1 upgrade path reads
    the scene with yade_scripts/final_arrays.py), and a run starts from them alone."""
    from lib.study import results
    from tests.conftest import run_yade
    src = tmp_path / "src.h5"
    base = ["Sr=0.25", "Dr=2", "H=8", "L=20", "theta=22", "kn=2e4", "detectSteady=0",
            "tEnd=6", "tAvg=3", "sampleEvery=0.1", "seed=4"]
    res = run_yade("yade_scripts/chute.py", *base, f"out={src}", "saveScene=1")
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    final = h5schema.read_run(src).final
    assert final is not None and final.grains.large.any() and len(final.bed.d) > 10
    res = run_yade("yade_scripts/final_arrays.py", str(src), str(tmp_path / "f.npz"))
    assert res.returncode == 0, res.stderr[-2000:]
    scene = results.start_from_npz(tmp_path / "f.npz")
    for a, b in ((final.grains.pos, scene.grains.pos), (final.vel, scene.vel),
                 (final.omega, scene.omega), (final.bed.x, scene.bed.x), (final.grains.d, scene.grains.d)):
        assert np.array_equal(a, b)
    (tmp_path / "src.final.yade.gz").unlink()          # a fresh clone has no scene files
    nxt = tmp_path / "next.h5"
    res = run_yade("yade_scripts/chute.py", *base[:-4], "tEnd=1.5", "tAvg=1", "sampleEvery=0.05",
                   "seed=4", f"init={src}", f"out={nxt}")
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    run = h5schema.read_run(nxt)
    before = h5schema.read_run(src).timeseries
    assert run.attrs["N_l"] == int(final.grains.large.sum())
    assert run.timeseries["h_flow"][0] == pytest.approx(before["h_flow"][-1], rel=0.01)
    assert run.timeseries["y_large"][0] == pytest.approx(before["y_large"][-1], rel=0.01)


@pytest.mark.parametrize("status, steady, outcome, to_end", [
    ("complete", "steady", "steady", True),
    ("complete", "not steady", "unsteady", True),   # still flowing: a law continues it
    ("complete", "stopped", "lost", True),
    ("failed: overlap 0.0526 d_s > overlapMax=0.05 at t=1165", "not steady", "lost", False),
])
def test_how_a_run_ended_is_what_the_friction_plan_reads(tmp_path, status, steady, outcome,
                                                          to_end):
    from lib.study import frictionmethods, results
    run, _ = bagnold_run(19)
    run.attrs.update(status=status, steady=steady)
    h5schema.write_run(tmp_path / "r.h5", run)
    assert results.outcome(tmp_path / "r.h5") == outcome
    assert outcome in (frictionmethods.STEADY, frictionmethods.UNSTEADY, frictionmethods.LOST)
    assert results.ran_to_end(tmp_path / "r.h5") is to_end
    assert results.outcome(tmp_path / "none.h5") is None
    assert not results.ran_to_end(tmp_path / "none.h5")
