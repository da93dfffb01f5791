import dataclasses

import numpy as np
import pytest

from lib.study import benchmark
from lib.physics import rheology
from tests.test_analysis import bagnold_run


def scaled(run, factor, seed):
    """The same steady layer with every velocity times ``factor`` and its own noise."""
    rng = np.random.default_rng(seed)
    pr = run.profiles
    blocks = dict(pr.blocks, vx=pr.blocks["vx"] * factor)
    pr = dataclasses.replace(pr, vx=pr.vx * factor, blocks=blocks)
    t = np.linspace(0, 100, 400)
    ts = {k: t for k in run.timeseries}
    ts["vx_mean"] = 5.0 * factor * (1 + 0.01 * rng.normal(size=len(t)))
    return dataclasses.replace(run, profiles=pr, timeseries=ts)


def test_profile_l2_known_answer():
    f_ref = np.array([3.0, 4.0, 0.0])
    f = np.array([3.0, 4.0, 5.0]) * 1.1
    err = np.array([0.3, 0.4, np.nan])
    dist, noise = benchmark.profile_l2(f, err, f_ref, err, mask=[True, True, True])
    assert dist == pytest.approx(0.1)                  # NaN bin left out, ||f_ref|| = 5
    assert noise == pytest.approx(np.sqrt(2 * 0.25) / 5)


def test_a_run_equal_to_the_reference_has_no_bias():
    run, _ = bagnold_run(20.0, sr=0.5, dr=3.0)
    ref = scaled(run, 1.0, seed=1)
    out = benchmark.compare(scaled(run, 1.0, seed=2), ref)
    assert abs(out["dev_vx_mean"]) < 3 * out["noise_vx_mean"]
    assert out["dev_I_D"] == pytest.approx(0.0, abs=1e-12)
    assert out["l2_D"] == pytest.approx(0.0, abs=1e-12)
    assert out["bias"] == ""


def test_a_five_percent_faster_run_is_flagged_as_biased():
    run, _ = bagnold_run(20.0, sr=0.5, dr=3.0)
    ref = scaled(run, 1.0, seed=1)
    out = benchmark.compare(scaled(run, 1.05, seed=2), ref)
    assert out["dev_vx_mean"] == pytest.approx(0.05, abs=0.005)
    assert out["dev_I_D"] == pytest.approx(0.05, rel=1e-6)        # I_D is linear in v_x
    assert out["l2_vx"] == pytest.approx(0.05, rel=1e-6)
    assert out["max_dev"] == pytest.approx(0.05, abs=0.005)
    assert set(out["bias"].split(";")) >= {"vx_mean", "I_D", "vx(y)"}
    assert "D(y)" not in out["bias"] and "nu_bulk" not in out["bias"]


def test_a_thin_layer_compares_its_profiles_over_the_central_part():
    # H = 10: 5 <= y <= H - 5 holds no bin; the one rule (lib.physics.rheology.central_part) keeps the
    # central half, the same bins flow_point averages, so the L2 distances exist
    run, _ = bagnold_run(20.0, sr=0.5, dr=3.0, h=10.0)
    ref = scaled(run, 1.0, seed=1)
    out = benchmark.compare(scaled(run, 1.05, seed=2), ref)
    assert out["l2_vx"] == pytest.approx(0.05, rel=1e-6)
    assert np.isfinite(out["l2_vx_noise"]) and out["l2_vx_noise"] > 0
    assert out["l2_D"] == pytest.approx(0.0, abs=1e-12)
    assert "vx(y)" in out["bias"]
    mask = rheology.central_part(ref.profiles)[2]
    assert mask.sum() == rheology.flow_point(ref.profiles, 3.0).n_central == 6


def test_runs_on_other_bins_are_refused():
    a, _ = bagnold_run(20.0, h=30.0)
    b, _ = bagnold_run(20.0, h=20.0)
    b.profiles.y[:] += 0.25                          # shifted bins
    with pytest.raises(ValueError, match="bins"):
        benchmark.compare(a, b)


def test_report_writes_table_and_chart(tmp_path):
    import subprocess
    from lib.run import h5schema
    from tests.conftest import ROOT
    run, _ = bagnold_run(20.0, sr=0.5, dr=3.0)
    (tmp_path / "s").mkdir()
    for name, factor, wall in (("ref", 1.0, 400.0), ("s/fast", 1.05, 20.0), ("s/same", 1.0, 40.0)):
        r = scaled(run, factor, seed=len(name))
        r.attrs.update(wall_time=wall, t_reached=200.0, steps=1e6, particle_steps_per_s=3e6)
        h5schema.write_run(tmp_path / f"{name}.h5", r)
    res = subprocess.run(["/usr/bin/python3", "benchmarks/report.py", "--scene",
                          f"bi:{tmp_path}/ref.h5:{tmp_path}/s", "--out", str(tmp_path / "o")],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    md = (tmp_path / "o" / "benchmark.md").read_text().splitlines()
    fast = next(ln for ln in md if "| fast |" in ln)
    assert "| 0.1 |" in fast and "+5." in fast and "vx_mean" in fast       # 20 s / 200 t0
    assert "| – |" in next(ln for ln in md if "| same |" in ln)
    assert (tmp_path / "o" / "benchmark.png").stat().st_size > 10000


def test_sub_window_of_the_whole_window_is_the_run():
    run, _ = bagnold_run(20.0, sr=0.5, dr=3.0, n_blocks=8)
    run = scaled(run, 1.0, seed=3)
    whole = benchmark.sub_window(run, 0, 8)
    np.testing.assert_allclose(whole.profiles.vx, run.profiles.blocks["vx"].mean(axis=0))
    from lib.physics import stats
    assert whole.profiles.err_factor >= 1.0          # widened for its own window's correlation
    np.testing.assert_allclose(whole.profiles.vx_err,
                               stats.block_error(run.profiles.blocks["vx"]) * whole.profiles.err_factor)
    half = benchmark.sub_window(run, 4, 4)
    assert half.profiles.t_first == pytest.approx(50.0) and half.attrs["nBlocks"] == 4
    assert half.timeseries["t"].max() <= 100.0
    with pytest.raises(ValueError, match="at least 2"):
        benchmark.sub_window(run, 7, 1)


def test_speedup_quotes_per_t0_and_whole_run_factors(tmp_path):
    import os
    import subprocess
    from lib.run import h5schema
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    paths = []
    # straightforward 4 s/t0 and default 0.5 s/t0 over 60 t0; a whole default run of 1000 t0
    # that took 1000 s next to other jobs (0.5 s/t0 on a free core would be 500 s)
    for name, wall, t in (("straight", 240.0, 60.0), ("short", 30.0, 60.0), ("full", 1000.0, 1000.0)):
        run, _ = bagnold_run(17)
        run.attrs.update(wall_time=wall, t_reached=t, particle_steps_per_s=1e6, dt=1e-4)
        paths.append(str(tmp_path / f"{name}.h5"))
        h5schema.write_run(paths[-1], run)
    script = os.path.join(root, "benchmarks", "speedup.py")
    own = subprocess.run(["/usr/bin/python3", script, *paths], capture_output=True, text=True)
    shared = subprocess.run(["/usr/bin/python3", script, *paths, "--shared", "--t-fixed", "3000"],
                            capture_output=True, text=True)
    assert own.returncode == 0 and shared.returncode == 0, own.stderr + shared.stderr
    assert "per simulated t0: 8.0x" in own.stdout
    assert "1000 t0 in 1000 s (steady)" in own.stdout and "-> 4.0x" in own.stdout
    assert "1000 t0 in 500 s (estimated: --shared)" in shared.stdout
    assert "same 1000 t0: 4000 s -> 8.0x" in shared.stdout
    assert "fixed 3000 t0: 12000 s -> 24.0x" in shared.stdout
