"""Short real YADE runs (marker ``yade``): restitution, refusals, a static column, the 2D
constraint, grain conservation and the bed."""
import json
import os

import numpy as np
import pytest

from lib.run import h5schema
from lib.physics import params, rheology, scene
from tests.conftest import run_yade, run_yade_all

pytestmark = pytest.mark.yade


def test_restitution_of_four_pair_kinds():
    res = run_yade("yade_scripts/restitution.py", "e=0.1", "kn=1e5", "dtFrac=0.05", "Dr=3")
    assert res.returncode == 0, res.stderr[-2000:]
    lines = {ln.split()[0]: ln.split() for ln in res.stdout.splitlines()
             if ln.split() and ln.split()[0] in ("small-small", "small-large", "large-large",
                                                "grain-bed")}
    assert set(lines) == {"small-small", "small-large", "large-large", "grain-bed"}
    e_ss = float(lines["small-small"][1])
    assert abs(e_ss - 0.1) < 0.003
    for kind, words in lines.items():           # YADE agrees with lib.physics.contact's model of it
        measured, predicted = float(words[1]), float(words[words.index("predicted") + 1])
        assert measured == pytest.approx(predicted, abs=1e-4), kind
    assert float(lines["large-large"][1]) > e_ss       # heavier pairs: less relative damping


BAD = [
    (["theta=60"], ["theta=60", "(0, 45)", "deg"]),
    (["thetta=20"], ["unknown parameter", "thetta"]),
    (["Sr=1.5"], ["Sr=1.5", "[0, 1)"]),
    (["detectSteady=0", "tAvg=50", "tEnd=10"], ["tAvg"]),
    (["e=0.1", "dtFrac=0.29"], ["dtFrac"]),
]


@pytest.fixture(scope="module")
def bad_runs(tmp_path_factory):
    """{case index: (out, CompletedProcess)}: every BAD case, run at once."""
    where = tmp_path_factory.mktemp("bad")
    outs = [where / f"r{i}.h5" for i in range(len(BAD))]
    done = run_yade_all([("yade_scripts/chute.py", *args, f"out={out}")
                         for (args, _), out in zip(BAD, outs)])
    return dict(enumerate(zip(outs, done)))


@pytest.mark.parametrize("case", range(len(BAD)), ids=[" ".join(a) for a, _ in BAD])
def test_bad_parameters_are_refused_before_building(bad_runs, case):
    words = BAD[case][1]
    out, res = bad_runs[case]
    assert res.returncode == 2, res.stdout[-1000:] + res.stderr[-1000:]
    for w in words:
        assert w in res.stderr
    assert "grains," not in res.stdout           # nothing was built
    assert not out.exists()


def test_existing_result_is_never_overwritten(tmp_path):
    out = tmp_path / "r.h5"
    out.write_bytes(b"precious")
    res = run_yade("yade_scripts/chute.py", f"out={out}")
    assert res.returncode == 2 and "overwrite=1" in res.stderr
    assert out.read_bytes() == b"precious"


STATIC = dict(Sr=0, theta=5, H=12, L=20, kn=2e4, detectSteady=0, tEnd=40, tAvg=10, sampleEvery=0.25, seed=3)


@pytest.fixture(scope="module")
def static_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("static") / "static.h5"
    res = run_yade("yade_scripts/chute.py", *[f"{k}={v}" for k, v in STATIC.items()], f"out={out}",
                   "saveScene=1")                  # inspect_scene.py reads it
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    return out, res


def test_static_column_pressure_is_the_weight_above(static_run):
    out, _ = static_run
    run = h5schema.read_run(out)
    assert run.attrs["status"] == "complete"
    pr = run.profiles
    p_weight, tau_weight = rheology.weight_above(pr.edges, pr.nu, STATIC["theta"])
    h, _ = rheology.flow_height(pr.edges, pr.nu)
    bulk = (pr.y > 2) & (pr.y < h - 2)
    assert bulk.sum() >= 6
    np.testing.assert_allclose(pr.sigma[bulk, 1, 1], p_weight[bulk], rtol=0.02)
    # x down the slope, compressive positive: the shear stress tau = -sigma_xy carries the weight
    np.testing.assert_allclose(-pr.sigma[bulk, 0, 1], tau_weight[bulk], rtol=0.05, atol=0.02)
    assert np.nanmax(np.abs(pr.vx)) < 1e-3                         # at rest
    assert np.max(np.abs(pr.sigma_kin)) < 1e-4 * np.max(pr.sigma[:, 1, 1])


def test_2d_constraint_grain_conservation_and_bed(static_run):
    out, _ = static_run
    final = h5schema.final_scene(out)
    res = run_yade("yade_scripts/inspect_scene.py", final)
    assert res.returncode == 0, res.stderr[-2000:]
    s = json.loads(next(ln for ln in res.stdout.splitlines() if ln.startswith("SUMMARY "))[8:])
    p = params.validate(params.defaults(STATIC))
    n_s, n_l = scene.grain_counts(p["Dr"], p["Sr"], p["H"], p["L"], p["poly"])
    assert (s["n_small"], s["n_large"]) == (n_s, n_l)
    # nothing is blocked: in-plane contacts alone keep the disks in the plane, exactly
    assert s["blocked"] == [""]
    assert s["max_abs_z"] == 0.0 and s["max_abs_vz"] == 0.0 and s["max_abs_omega_xy"] == 0.0
    for lo_hi in (s["mass_over_pi_r2"], s["inertia_over_half_m_r2"]):
        np.testing.assert_allclose(lo_hi, 1.0, rtol=1e-12)
    assert s["damping"] == [0.0]
    th = np.radians(STATIC["theta"])
    np.testing.assert_allclose(s["gravity"][0], [np.sin(th), -np.cos(th), 0.0], atol=1e-12)
    # the bed has not moved from the scene lib built, and its disks never interact
    rng = np.random.default_rng(p["seed"])
    scene.draw_grains(p, rng)
    bed = scene.make_bed(p["L"], p["poly"], rng)
    np.testing.assert_allclose(sorted(s["bed_x"]), bed.x, atol=1e-12)
    np.testing.assert_allclose(s["bed_y"], scene.BED_Y, atol=1e-12)
    assert s["bed_bed_interactions"] == 0
    run = h5schema.read_run(out)
    assert (run.attrs["N_s"], run.attrs["N_l"]) == (n_s, n_l)


def test_numerically_broken_run_stops_and_keeps_what_it_had(tmp_path):
    # kn = 100 is far too soft for a 12 d_s layer: overlaps pass overlapMax while settling
    out = tmp_path / "soft.h5"
    res = run_yade("yade_scripts/chute.py", "Sr=0", "H=12", "L=20", "kn=100", "detectSteady=0", "tEnd=40",
                   "tAvg=10", f"out={out}")
    assert res.returncode == 3, res.stdout[-1000:] + res.stderr[-1000:]
    assert "overlap" in res.stderr
    run = h5schema.read_run(out)
    assert run.attrs["status"].startswith("failed: overlap")
    ts = run.timeseries
    assert len(ts["t"]) > 0 and np.all(np.isfinite(ts["vx_mean"]))
    assert ts["max_overlap"][-1] > 0.05
    again = run_yade("yade_scripts/chute.py", "Sr=0", "H=12", "L=20", "kn=100", "detectSteady=0", "tEnd=40",
                     "tAvg=10", f"out={out}", "resume=1")
    assert again.returncode == 2 and "failed: overlap" in again.stderr     # not "nothing to do"


def test_a_layer_that_stops_ends_the_run_early(tmp_path):
    # 5 deg is far below the slope of arrest: with detection on, the run ends once the pile is
    # known to be static instead of running to tEnd (I_D = 0 has no relative precision)
    out = tmp_path / "pile.h5"
    res = run_yade("yade_scripts/chute.py", *[f"{k}={v}" for k, v in STATIC.items()
                                              if k not in ("detectSteady", "tEnd", "tAvg")],
                   "detectSteady=1", "steadyWindow=15", "tAvg=10", "nBlocks=4", "tEnd=200", f"out={out}")
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    assert "the layer has stopped" in res.stdout
    run = h5schema.read_run(out)
    # one still window suffices: the trend test over 3 windows never accepts the decaying creep
    # of a pile (a Dr = 2, Sr = 3/4 layer at 17 deg, still from t = 300, was not steady at 960)
    assert run.attrs["steady"] == "stopped" and run.attrs["t_reached"] < 3 * 15


def test_a_second_process_on_the_same_result_is_refused(tmp_path):
    # two jobs with one `out` (a campaign re-run while the first still runs) would interleave
    # checkpoints and results: the second is refused while the first holds out.lock
    import subprocess
    import time
    from tests.conftest import ROOT, YADE
    out = tmp_path / "busy.h5"
    args = [f"{k}={v}" for k, v in STATIC.items() if k != "tEnd"] + ["tEnd=400", f"out={out}"]
    first = subprocess.Popen([YADE, "-n", "-j", "1", "-x", os.path.join(ROOT, "yade_scripts/chute.py"),
                              *args], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                             cwd=ROOT)
    try:
        deadline = time.time() + 120
        while not (tmp_path / "busy.h5.lock").exists() and time.time() < deadline:
            time.sleep(0.2)
        time.sleep(1.0)
        second = run_yade("yade_scripts/chute.py", *args, "resume=1")
        assert second.returncode == 2
        assert "being run by another process" in second.stderr
    finally:
        first.kill()
        first.wait()
    # once the first is gone (even killed), its lock is free again
    short = [a for a in args if not a.startswith(("tEnd=", "tAvg=", "sampleEvery="))] + [
        "tEnd=2", "tAvg=1", "sampleEvery=0.05", "overwrite=1"]
    third = run_yade("yade_scripts/chute.py", *short)
    assert third.returncode == 0, third.stdout[-2000:] + third.stderr[-2000:]


def test_graded_start_puts_the_large_grains_higher_than_the_random_deposit(tmp_path):
    # the same grains (seed) from the random and from the graded deposit, 1 t0 each
    common = ["Dr=2", "Sr=0.5", "H=12", "L=20", "detectSteady=0", "tEnd=1", "tAvg=0.5",
              "sampleEvery=0.02", "seed=3"]
    y_large, mid = {}, {}
    for graded in (0, 1):
        out = tmp_path / f"g{graded}.h5"
        res = run_yade("yade_scripts/chute.py", *common, f"graded={graded}", f"out={out}")
        assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
        run = h5schema.read_run(out)
        assert run.attrs["status"] == "complete" and run.attrs["graded"] == graded
        y_large[graded] = run.timeseries["y_large"][0]
        mid[graded] = run.timeseries["h_flow"][0] / 2            # 2 <y> over all grains
    # random: the large grains' mass centre near mid-height; graded (Sr 1/2): near 2/3 of it
    assert abs(y_large[0] - mid[0]) < 0.15 * mid[0]
    assert y_large[1] > y_large[0] + 0.15 * mid[1]
