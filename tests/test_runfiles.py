"""lib.run.runfiles and lib.run.inputs without YADE: the result place, checkpoints that move or are
damaged, refusals that name the file, the injected write failure; lib.run.runcontrol's lock."""
import gzip
import json
import os
import shutil

import h5py
import numpy as np
import pytest

from lib.run import h5schema, inputs, runfiles
from lib.physics import params
from lib.physics.params import ParamError
from lib.run.runcontrol import hold_lock, release_lock


def fake_checkpoint(ck, it, t, payload=b"scene", drop=()):
    """Commit a checkpoint as chute.py does: its 'scene' first (any gzip file), then the sidecar
    (with every record entry and array a resume needs, less those named in ``drop``)."""
    from lib.physics.profiles import ProfileAccumulator
    scene = ck.scene_name(it)
    with gzip.open(scene, "wb") as g:
        g.write(payload * 1000)
    info = dict(p={"theta": 20.0}, meta={}, cell={}, iter=it, t=t, wall=1.0,
                scene=os.path.abspath(scene))
    arrays = {f"acc_{k}": v for k, v in ProfileAccumulator(np.arange(5.0)).state().items()}
    arrays.update({f"ts_{k}": np.arange(it, dtype=float) for k in h5schema.TIMESERIES})
    ck.commit({k: v for k, v in info.items() if k not in drop},
              {k: v for k, v in arrays.items() if k not in drop})
    return scene


def test_two_generations_are_kept_and_the_rest_removed(tmp_path):
    ck = runfiles.Checkpoints(str(tmp_path / "r.h5"))
    s1, s2, s3 = (fake_checkpoint(ck, it, it / 10) for it in (10, 20, 30))
    assert not os.path.exists(s1) and os.path.exists(s2) and os.path.exists(s3)
    good, bad = ck.readable()
    assert [g.info["iter"] for g in good] == [30, 20] and bad == []
    assert good[0].info["scene"] == os.path.basename(s3)          # named relative to itself
    ck.remove()
    assert os.listdir(tmp_path) == [] and not ck.exists()


def test_a_moved_run_folder_finds_its_checkpoint(tmp_path):
    old = tmp_path / "old"
    old.mkdir()
    ck = runfiles.Checkpoints(str(old / "r.h5"))
    fake_checkpoint(ck, 10, 1.0)
    # a sidecar of the former format named its scene by absolute path
    with np.load(ck.side) as z:
        arrays = {k: z[k] for k in z.files}
    info = json.loads(str(arrays.pop("info")))
    info["scene"] = str(old / os.path.basename(info["scene"]))
    np.savez(ck.side, info=np.array(json.dumps(info)), **arrays)
    shutil.move(str(old), str(tmp_path / "new"))
    good, bad = runfiles.Checkpoints(str(tmp_path / "new" / "r.h5")).readable()
    assert bad == [] and good[0].scene == str(tmp_path / "new" / "r.ckpt-10.yade.gz")


@pytest.mark.parametrize("damage, words", [
    ("truncate sidecar", ["r.ckpt.npz", "unreadable"]),
    ("truncate scene", ["r.ckpt-20.yade.gz", "damaged"]),
    ("remove scene", ["r.ckpt-20.yade.gz", "missing"]),
])
def test_a_damaged_newest_checkpoint_falls_back_to_the_previous_one(tmp_path, damage, words):
    ck = runfiles.Checkpoints(str(tmp_path / "r.h5"))
    fake_checkpoint(ck, 10, 1.0)
    s2 = fake_checkpoint(ck, 20, 2.0, payload=os.urandom(4000))
    target = ck.side if "sidecar" in damage else s2
    if damage.startswith("truncate"):
        data = open(target, "rb").read()
        open(target, "wb").write(data[: len(data) // 2])
    else:
        os.remove(target)
    good, bad = ck.readable()
    assert [g.info["iter"] for g in good] == [10]
    assert len(bad) == 1 and all(w in bad[0] for w in words)
    # both damaged: nothing usable, and each file is named with its problem
    open(ck.prev, "wb").write(b"not a zip")
    good, bad = ck.readable()
    assert good == [] and len(bad) == 2 and "r.ckpt-prev.npz: unreadable" in bad[1]


@pytest.mark.parametrize("drop, words", [(("p",), "its record lacks p"),
                                         (("ts_vx_mean",), "its arrays: KeyError: 'ts_vx_mean'")])
def test_a_checkpoint_that_lacks_an_entry_falls_back_then_is_refused(tmp_path, drop, words):
    # a valid npz without what a resume reads (KeyError: 'p' at resume, exit 1)
    ck = runfiles.Checkpoints(str(tmp_path / "r.h5"))
    fake_checkpoint(ck, 10, 1.0)
    fake_checkpoint(ck, 20, 2.0, drop=drop)
    saved, notes = ck.resume({"theta": 20.0}, lambda scene: 10)
    assert saved.info["iter"] == 10 and len(notes) == 1
    assert "damaged checkpoint" in notes[0] and words in notes[0] and "r.ckpt.npz" in notes[0]
    fake_checkpoint(ck, 30, 3.0, drop=drop)        # both newest and previous lack it
    with pytest.raises(ParamError, match="no usable checkpoint to resume: .*" + words[:12]):
        ck.resume({"theta": 20.0}, lambda scene: 30)


def test_resume_conflicts_allow_only_length_changes_before_averaging():
    p = params.validate(params.defaults({"detectSteady": 0, "tEnd": 100, "tAvg": 20}))
    changed, length = runfiles.resume_conflicts(dict(p, tEnd=90), p, 30.0)
    assert changed == {} and length == {"tEnd": (90, 100)}
    changed, _ = runfiles.resume_conflicts(dict(p, tEnd=90), p, 75.0)     # averaging begun
    assert changed == {"tEnd": (90, 100)}
    changed, _ = runfiles.resume_conflicts(dict(p, kn=2e4), p, 1.0)
    assert "kn" in changed


def test_the_result_place_is_checked(tmp_path):
    (tmp_path / "d.h5").mkdir()
    with pytest.raises(ParamError, match=r"out=.*d.h5: .*d.h5 is a directory"):
        runfiles.check_out(str(tmp_path / "d.h5"))
    (tmp_path / "f").write_text("x")
    with pytest.raises(ParamError, match=r"out=.*f/sub/r.h5: its folder cannot be made, .*f is a file"):
        runfiles.check_out(str(tmp_path / "f" / "sub" / "r.h5"))
    runfiles.check_out(str(tmp_path / "new" / "r.h5"))           # a missing folder is made
    assert (tmp_path / "new").is_dir() and os.listdir(tmp_path / "new") == []


def test_a_read_only_place_is_refused(tmp_path, monkeypatch):
    def read_only(*a, **k):
        raise OSError(30, "Read-only file system")
    monkeypatch.setattr(runfiles.tempfile, "mkstemp", read_only)
    with pytest.raises(ParamError, match=r"out=.*r.h5: cannot write in .* \(Read-only file system\)"):
        runfiles.check_out(str(tmp_path / "r.h5"))


def test_injected_write_failure_names_the_file(tmp_path, monkeypatch):
    monkeypatch.setenv(runfiles.FAIL_WRITE_ENV, "1")
    with pytest.raises(runfiles.WriteFailure, match=r"the result .*r.h5 could not be written "
                                                    r"\(No space left on device"):
        runfiles.guarded_write(str(tmp_path / "r.h5"), lambda: pytest.fail("written"), 0)
    assert os.listdir(tmp_path) == []


def test_too_little_room_is_a_write_failure_before_anything_is_written(tmp_path):
    with pytest.raises(runfiles.WriteFailure, match=r"No space left on device: \d+ kB free in .*"
                                                    r"the result needs up to"):
        runfiles.guarded_write(str(tmp_path / "r.h5"), lambda: pytest.fail("written"), 1 << 60)

    def h5py_fails():
        raise RuntimeError("Can't decrement id ref count (file write failed: ...)")
    with pytest.raises(runfiles.WriteFailure, match=r"\(Can't decrement id ref count"):
        runfiles.guarded_write(str(tmp_path / "r.h5"), h5py_fails, 0)


def bad_files(tmp_path):
    """{name: (path, words of the reason)} of files that are no chute result."""
    good = tmp_path / "good.h5"
    with h5py.File(good, "w") as f:
        f["x"] = np.random.default_rng(0).random(20000)
    trunc = tmp_path / "trunc.h5"
    trunc.write_bytes(good.read_bytes()[:2000])
    text = tmp_path / "text.h5"
    text.write_text("not hdf5\n")
    empty = tmp_path / "empty.h5"
    h5py.File(empty, "w").close()
    table = tmp_path / "summary.h5"
    h5schema.write_table(table, [{"a": 1.0}], {"a": "1"})
    return {"missing": (tmp_path / "nope.h5", ["no such file"]),
            "directory": (tmp_path, ["a directory"]),
            "truncated": (trunc, ["truncated HDF5 file (2000 of"]),
            "text": (text, ["not an HDF5 file"]),
            "empty": (empty, ["not a chute result", "empty"]),
            "table": (table, ["a campaign table file, not a chute result"])}


@pytest.mark.parametrize("case", ["missing", "directory", "truncated", "text", "empty", "table"])
def test_bad_init_is_refused_naming_init(tmp_path, case):
    path, words = bad_files(tmp_path)[case]
    p = params.validate(params.defaults({"init": str(path)}))
    with pytest.raises(ParamError) as err:
        runfiles.start_of_init(p)
    assert str(err.value).startswith(f"init={path}: ") and "\n" not in str(err.value)
    for w in words:
        assert w in str(err.value)
    with pytest.raises(inputs.BadInput):
        inputs.read_ramp(path)


def test_the_lock_is_removed_on_release_and_can_be_taken_again(tmp_path):
    out = str(tmp_path / "r.h5")
    hold_lock(out)
    assert os.path.exists(out + ".lock")
    release_lock(out)
    assert not os.path.exists(out + ".lock")
    hold_lock(out)
    release_lock(out)
    release_lock(out)                                   # a second release is harmless
    assert os.listdir(tmp_path) == []


def test_git_commit_of_a_folder_without_git(tmp_path):
    assert runfiles.git_commit(str(tmp_path)) == "unknown"
