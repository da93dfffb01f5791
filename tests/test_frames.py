"""Frames of a run (lib.run.frames, /frames of lib.run.h5schema), the movie and the ParaView files made
from them, without YADE."""
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest

from lib.run import h5schema, vtkxml
from lib.physics import params
from lib.run.frames import FrameRecorder, Frames, mean_heights, periodic_images
from lib.physics.profiles import Snapshot
from tests.conftest import ROOT
from tests.test_h5schema import make_run

LENGTH = 10.0


def frame_snapshot(t, n=6, seed=0):
    """A Snapshot of n grains (two of them large) with positions beyond the period along x."""
    rng = np.random.default_rng(seed)
    pos = np.column_stack([rng.uniform(-20, 30, n), rng.uniform(0, 5, n)])
    large = np.arange(n) < 2
    return Snapshot(t=t, length=LENGTH, pos=pos, vel=rng.normal(size=(n, 2)),
                    omega=rng.normal(size=n), radius=np.where(large, 1.0, 0.5),
                    mass=np.ones(n), large=large, c_pos1=np.zeros((0, 2)),
                    c_branch=np.zeros((0, 2)), c_force=np.zeros((0, 2)), c_overlap=np.zeros(0))


def make_frames(times=(0.5, 1.5, 2.5), n=6):
    rec = FrameRecorder(1.0, 0.5)
    for k, t in enumerate(times):
        rec.add(frame_snapshot(t, n, seed=k))
    return rec.result(np.arange(0.5, LENGTH, 1.0), np.ones(10))


def test_a_frame_every_k_samples_whatever_the_drift_of_the_sample_times():
    rec = FrameRecorder(2.0, 0.5)
    # sample times a little late, the lateness growing (sums of steps)
    samples = 0.5 * np.arange(1, 41) + 0.0004 * np.arange(1, 41)
    taken = [t for t in samples if rec.due(t) and rec.take(t)]
    assert len(taken) == 10
    np.testing.assert_allclose(np.diff(taken), 2.0, atol=0.01)
    assert not any(FrameRecorder(0.0, 0.5).due(t) for t in samples)       # off: none


def test_recorder_survives_a_checkpoint():
    rec = FrameRecorder(1.0, 0.5)
    for t in (0.5, 1.0, 1.5):
        if rec.due(t):
            rec.add(frame_snapshot(t))
    saved = {k: np.array(v) for k, v in rec.state().items()}
    back = FrameRecorder.from_state(1.0, 0.5, saved)
    assert [back.due(t) for t in (2.0, 2.5)] == [False, True]
    for r in (rec, back):
        r.add(frame_snapshot(2.5))
    a, b = rec.result([1.0], [1.0]), back.result([1.0], [1.0])
    np.testing.assert_array_equal(a.t, [0.5, 1.5, 2.5])
    for name in ("t", "pos", "vel", "omega", "radius", "large"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert FrameRecorder.from_state(1.0, 0.5, {}).result([], []) is None
    assert rec.state() and FrameRecorder(1.0, 0.5).state() == {}


def test_frames_are_packed_as_float32_with_x_in_the_cell():
    fr = make_frames()
    assert fr.pos.dtype == np.float32 and fr.pos.shape == (3, 6, 2)
    assert np.all((fr.pos[:, :, 0] >= 0) & (fr.pos[:, :, 0] < LENGTH))
    snap = frame_snapshot(0.5, seed=0)
    np.testing.assert_allclose(fr.pos[0, :, 0], np.mod(snap.pos[:, 0], LENGTH), rtol=1e-6)
    with pytest.raises(ValueError, match="omega has shape"):
        Frames(**{**fr.__dict__, "omega": fr.omega[:2]})


def test_frames_round_trip_through_a_result_file(tmp_path):
    run, fr = make_run(), make_frames()
    run.frames = fr
    path = tmp_path / "run.h5"
    h5schema.write_run(path, run)
    assert h5schema.has_frames(path)
    back = h5schema.read_frames(path)
    for name in ("t", "pos", "vel", "omega", "radius", "large", "bed_x", "bed_d"):
        np.testing.assert_array_equal(getattr(back, name), getattr(fr, name))
    assert back.length == LENGTH
    np.testing.assert_array_equal(h5schema.read_frames(path, every=2).t, fr.t[::2])
    with h5py.File(path) as f:
        ds = f["frames/pos"]
        assert ds.dtype == np.float32 and ds.compression == "gzip" and ds.chunks[1:] == (6, 2)
        assert ds.attrs["units"] == "d_s"
    assert h5schema.read_run(path).frames is None               # read only on request
    h5schema.write_run(tmp_path / "none.h5", make_run())
    assert not h5schema.has_frames(tmp_path / "none.h5")
    assert h5schema.read_frames(tmp_path / "none.h5") is None


def test_frames_are_bookkeeping_and_a_multiple_of_the_sampling():
    p = params.validate(params.defaults(dict(framesEvery=2.0)))
    assert params.default_out(p) == params.default_out(params.validate(params.defaults()))
    with pytest.raises(params.ParamError, match=r"framesEvery=0\.7 .*multiple of sampleEvery=0\.5"):
        params.validate(params.defaults(dict(framesEvery=0.7)))
    with pytest.raises(params.ParamError, match="framesEvery"):
        params.validate(params.defaults(dict(framesEvery=0.25)))


def test_periodic_images_draw_each_disk_whole():
    idx, x = periodic_images(np.array([0.2, 5.0, 9.9, 12.0]), np.full(4, 0.5), LENGTH)
    assert sorted(zip(idx.tolist(), x.round(6).tolist())) == [
        (0, 0.2), (0, 10.2), (1, 5.0), (2, -0.1), (2, 9.9), (3, 2.0)]


def test_mean_heights_of_each_species():
    fr = make_frames()
    y_l, y_s = mean_heights(fr)
    np.testing.assert_allclose(y_l, fr.pos[:, :2, 1].mean(axis=1), rtol=1e-6)
    np.testing.assert_allclose(y_s, fr.pos[:, 2:, 1].mean(axis=1), rtol=1e-6)


def test_vtp_parses_back_with_one_point_per_disk_and_its_fields():
    fr = make_frames()
    root = ET.fromstring(vtkxml.vtp_text(fr.pos[1], fr.radius, fr.large, fr.vel[1], fr.omega[1]))
    piece = root.find("PolyData/Piece")
    assert root.get("type") == "PolyData" and piece.get("NumberOfPoints") == "6"
    arrays = {a.get("Name"): a for a in piece.iter("DataArray")}
    assert set(arrays) == {"radius", "species", "velocity", "spin", "Points", "connectivity",
                           "offsets"}

    def values(name):
        return np.array(arrays[name].text.split(), float)
    np.testing.assert_allclose(values("Points").reshape(6, 3)[:, :2], fr.pos[1], rtol=1e-6)
    np.testing.assert_allclose(values("velocity").reshape(6, 3)[:, :2], fr.vel[1], rtol=1e-6)
    assert arrays["velocity"].get("NumberOfComponents") == "3"
    np.testing.assert_array_equal(values("species"), fr.large.astype(int))
    np.testing.assert_allclose(values("radius"), fr.radius)
    np.testing.assert_allclose(values("spin"), fr.omega[1], rtol=1e-6)
    np.testing.assert_array_equal(values("offsets"), np.arange(1, 7))


def run_py(script, *args):
    return subprocess.run([sys.executable, os.path.join(ROOT, script), *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT, timeout=300)


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """(a result with frames, one without) written by lib.run.h5schema."""
    d = tmp_path_factory.mktemp("frames")
    run = make_run()
    h5schema.write_run(d / "none.h5", run)
    run.frames = make_frames()
    h5schema.write_run(d / "with.h5", run)
    return d / "with.h5", d / "none.h5"


def test_export_vtk_writes_a_time_series_that_parses_back(results, tmp_path):
    res = run_py("analysis/export_vtk.py", results[0], "--out", tmp_path / "vtk")
    assert res.returncode == 0, res.stderr
    pvd = ET.parse(tmp_path / "vtk" / "with.pvd").getroot()
    sets = pvd.findall("Collection/DataSet")
    assert [float(s.get("timestep")) for s in sets] == [0.5, 1.5, 2.5]
    for s in sets:
        piece = ET.parse(tmp_path / "vtk" / s.get("file")).getroot().find("PolyData/Piece")
        assert piece.get("NumberOfPoints") == "6"
        names = {a.get("Name") for a in piece.find("PointData")}
        assert names == {"radius", "species", "velocity", "spin"}
    again = run_py("analysis/export_vtk.py", results[0], "--out", tmp_path / "vtk")
    assert again.returncode == 2 and "--overwrite" in again.stderr      # never silently replaced


def test_movie_and_export_refuse_a_result_without_frames_in_one_line(results, tmp_path):
    for script, out in (("analysis/movie.py", tmp_path / "m.gif"),
                        ("analysis/export_vtk.py", tmp_path / "vtk")):
        res = run_py(script, results[1], "--out", out)
        assert res.returncode == 2, res.stderr
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and "holds no frames" in lines[0] and "framesEvery" in lines[0]
        assert not os.path.exists(out)


def test_movie_writes_a_gif_of_every_frame(results, tmp_path):
    from PIL import Image
    out = tmp_path / "m.gif"
    res = run_py("analysis/movie.py", results[0], "--out", out, "--width", 200, "--color", "vx")
    assert res.returncode == 0, res.stderr
    assert "3/3 frames" in res.stderr                          # the progress bar
    with Image.open(out) as im:
        assert im.n_frames == 3 and im.size[0] == 200


COMMITTED = os.path.join(ROOT, "campaigns", "results", "frames",
                         "chute-Dr4-Sr0.75-theta17-H30-seed1-tEnd300-detectSteady0.h5")


def test_the_committed_run_with_frames_exports_and_parses_back(tmp_path):
    """The kept short run (campaigns/results/frames/): 300 frames, 1 t0 apart, of its 448
    grains; three of them exported to ParaView files and read back."""
    fr = h5schema.read_frames(COMMITTED)
    assert fr.n_frames == 300 and np.allclose(np.diff(fr.t), 1.0, atol=0.05)
    res = run_py("analysis/export_vtk.py", COMMITTED, "--out", tmp_path, "--every", 100)
    assert res.returncode == 0, res.stderr
    stem = os.path.basename(COMMITTED)[:-3]
    sets = ET.parse(tmp_path / f"{stem}.pvd").getroot().findall("Collection/DataSet")
    assert len(sets) == 3
    for s, t in zip(sets, fr.t[::100]):
        assert float(s.get("timestep")) == pytest.approx(t, abs=1e-4)
        piece = ET.parse(tmp_path / s.get("file")).getroot().find("PolyData/Piece")
        assert int(piece.get("NumberOfPoints")) == len(fr.radius) == 448
        species = next(a for a in piece.iter("DataArray") if a.get("Name") == "species")
        assert sum(map(int, species.text.split())) == int(fr.large.sum())
