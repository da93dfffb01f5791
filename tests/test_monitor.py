import subprocess
import sys

import numpy as np

from lib.run import monitor
from tests.conftest import ROOT
from tests.test_profiles import lattice, snapshot


def test_health_flags_each_problem():
    pos, r = lattice()
    ok = snapshot(pos, np.zeros_like(pos), r)
    assert monitor.health_problem(ok, -0.5, 100.0, 0.05) is None
    bad = snapshot(pos, np.full_like(pos, np.nan), r)
    assert "non-finite vel" in monitor.health_problem(bad, -0.5, 100.0, 0.05)
    low = snapshot(pos - [0, 2.0], np.zeros_like(pos), r)
    assert "below the bed" in monitor.health_problem(low, -0.5, 100.0, 0.05)
    assert "periodic image" in monitor.health_problem(ok, -0.5, 3.0, 0.05)
    deep = snapshot(pos, np.zeros_like(pos), r, contacts=[((0, 0), (0, 1), (0, -1))])
    deep = deep.__class__(**{**deep.__dict__, "c_overlap": np.array([0.1])})
    assert "overlap" in monitor.health_problem(deep, -0.5, 100.0, 0.05)


def test_overlap_limit_scales_with_the_smaller_body_of_a_large_pair():
    """A contact of two D_r = 8 grains tolerates 8 times the overlap of two small ones; a
    small grain against a large one keeps the small grains' limit."""
    pos, r = lattice()
    base = snapshot(pos, np.zeros_like(pos), r, contacts=[((0, 0), (0, 1), (0, -1))])
    with_pair = lambda ov, dmin: base.__class__(  # noqa: E731
        **{**base.__dict__, "c_overlap": np.array([ov]), "c_dmin": np.array([dmin])})
    assert monitor.health_problem(with_pair(0.053, 8.0), -0.5, 100.0, 0.05) is None
    msg = monitor.health_problem(with_pair(0.41, 8.0), -0.5, 100.0, 0.05)
    assert "between bodies of d >= 8" in msg and "x 8" in msg
    assert "overlap 0.053 d_s >" in monitor.health_problem(with_pair(0.053, 1.0), -0.5, 100.0, 0.05)
    assert "overlap" in monitor.health_problem(with_pair(0.053, 0.8), -0.5, 100.0, 0.05)


def test_frame_scalars():
    pos, r = lattice(n_x=4, n_y=2)
    vel = np.tile([3.0, 0.0], (len(pos), 1))
    s = monitor.frame_scalars(snapshot(pos, vel, r, omega=np.full(len(pos), 2.0)))
    m = np.pi * r ** 2 * len(pos)
    assert s["vx_mean"] == 3.0
    assert s["ekin"] == np.float64(0.5 * m * 9 + 0.5 * 0.5 * m * r ** 2 * 4)
    assert s["h_flow"] == 2.0                   # centres at 0.5 and 1.5
    assert np.isnan(s["y_large"])


def test_progress_line_has_time_percent_eta_velocity_overlap():
    line = monitor.progress_line(50.0, 200.0, 30.0, 0.0, 4.2, 1e-4)
    for word in ("t=50/200", "25.0%", "ETA 1m30s", "vx_mean=4.2", "max_overlap=0.0001"):
        assert word in line


def test_lib_never_imports_yade():
    code = ("import sys; import lib.physics.params, lib.physics.contact, lib.physics.scene, lib.physics.profiles, lib.run.h5schema, "
            "lib.run.monitor, lib.physics.rheology, lib.physics.stats, lib.physics.slabs; "
            "assert not any(m.startswith('yade') for m in sys.modules), 'yade imported'")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def test_eta_names_what_it_aims_at():
    assert "ETA 1m30s (tEnd)" in monitor.progress_line(50.0, 200.0, 30.0, 0.0, 4.2, 1e-4)
    assert "ETA 1m30s (cap)" in monitor.progress_line(50.0, 200.0, 30.0, 0.0, 4.2, 1e-4, cap=True)
    line = monitor.progress_line(50.0, 200.0, 30.0, 0.0, 4.2, 1e-4, t_stop=80.0, cap=True)
    assert "ETA 0m18s (precision) / 1m30s (cap)" in line
