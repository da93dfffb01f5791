import os

import h5py
import numpy as np
import pytest

from lib.physics import cg, params
from lib.run import h5schema
from lib.physics.profiles import ProfileAccumulator
from tests.test_profiles import lattice, snapshot


def make_run(status="complete"):
    pos, r = lattice()
    acc = ProfileAccumulator(np.arange(8.0), cg_width=cg.WIDTH)
    for k in range(4):
        acc.add(snapshot(pos, np.tile([1.0, 0.0], (len(pos), 1)), r, t=k))
    attrs = dict(params.validate(params.defaults()), status=status, steady="unknown", dt=1e-4)
    ts = {name: np.arange(5.0) for name in h5schema.TIMESERIES}
    return h5schema.Run(attrs=attrs, profiles=acc.result(2), timeseries=ts)


def test_roundtrip(tmp_path):
    path = tmp_path / "run.h5"
    run = make_run()
    h5schema.write_run(path, run)
    back = h5schema.read_run(path)
    assert back.attrs["status"] == "complete"
    assert back.attrs["theta"] == run.attrs["theta"]
    np.testing.assert_array_equal(back.profiles.sigma, run.profiles.sigma)
    np.testing.assert_array_equal(back.timeseries["vx_mean"], np.arange(5.0))
    with h5py.File(path) as f:
        assert f["profiles/sigma"].attrs["units"] == "rho g d_s"
        assert f["profiles/sigma"].shape == (len(run.profiles.y), 2, 2)
    assert [p for p in os.listdir(tmp_path) if p.startswith(".tmp")] == []


def test_read_attrs_gives_the_root_attributes_alone_and_refuses_an_unknown_schema(tmp_path):
    path = tmp_path / "run.h5"
    h5schema.write_run(path, make_run())
    assert h5schema.read_attrs(path) == h5schema.read_run(path).attrs
    with h5py.File(path, "a") as f:
        f.attrs["schema_version"] = 99
    with pytest.raises(ValueError, match="schema_version 99"):
        h5schema.read_attrs(path)


def test_never_overwrites_silently(tmp_path):
    path = tmp_path / "run.h5"
    h5schema.write_run(path, make_run())
    with pytest.raises(FileExistsError, match="overwrite"):
        h5schema.write_run(path, make_run("failed: test"))
    assert h5schema.read_run(path).attrs["status"] == "complete"
    h5schema.write_run(path, make_run("failed: test"), overwrite=True)
    assert h5schema.read_run(path).attrs["status"] == "failed: test"


def test_failed_write_leaves_nothing(tmp_path):
    run = make_run()
    run.timeseries["ekin"] = np.arange(3.0)            # wrong length
    with pytest.raises(ValueError, match="common length"):
        h5schema.write_run(tmp_path / "bad.h5", run)
    assert os.listdir(tmp_path) == []


def test_run_without_profiles(tmp_path):
    run = make_run("failed: blew up")
    run.profiles = None
    h5schema.write_run(tmp_path / "f.h5", run)
    assert h5schema.read_run(tmp_path / "f.h5").profiles is None


def _datasets(path):
    """{path without the leading /: (units, meaning) attributes} of every dataset of a file."""
    found = {}
    with h5py.File(path) as f:
        f.visititems(lambda name, obj: found.update(
            {name: (obj.attrs.get("units"), obj.attrs.get("meaning"))})
            if isinstance(obj, h5py.Dataset) else None)
    return found


def _declared():
    """{path: (unit, meaning)} over every dataset table lib/run/h5schema.py declares and docs/reference.md lists
    (DATASETS, RAMP_DATASETS, FINAL, the /summary scalars and any table added later)."""
    from tools.reference import dataset_tables
    return {k: v[1:] for _, table in dataset_tables() for k, v in table.items()}


def test_every_dataset_written_is_declared_with_its_unit_and_meaning(tmp_path):
    # the file a writer produces, against the schema the reference is generated from
    from lib.run import summary
    from tests.test_results import _start
    run = make_run()
    run.summary = dict(summary.flow_summary(run), error_model=summary.ERROR_MODEL)
    run.final = _start(np.random.default_rng(1))
    from tests.test_frames import make_frames
    run.frames = make_frames()
    h5schema.write_run(tmp_path / "run.h5", run)
    pts = {k.split("/")[1]: np.arange(3.0) for k in h5schema.RAMP_DATASETS}
    h5schema.write_ramp(tmp_path / "ramp.h5", {"status": "complete"}, pts)
    declared = _declared()
    for name in ("run.h5", "ramp.h5"):
        written = _datasets(tmp_path / name)
        undeclared = sorted(set(written) - set(declared))
        assert not undeclared, f"{name}: datasets missing from lib/run/h5schema.py: {undeclared}"
        assert written == {k: declared[k] for k in written}
    run_paths = set(_datasets(tmp_path / "run.h5"))
    missing = sorted(k for k in declared if not k.startswith("ramp/") and k not in run_paths)
    assert not missing, f"declared but not written: {missing}"
    assert set(_datasets(tmp_path / "ramp.h5")) == set(h5schema.RAMP_DATASETS)


def test_no_parameter_shares_a_name_with_a_derived_attribute():
    names = {s.name for s in params.SPEC}
    assert not names & (set(h5schema.DERIVED) | {"status", "steady", "schema_version"})


def test_written_file_has_ordinary_permissions(tmp_path):
    path = tmp_path / "p.h5"
    h5schema.write_run(path, make_run())
    umask = os.umask(0)
    os.umask(umask)
    assert (path.stat().st_mode & 0o777) == (0o666 & ~umask)
