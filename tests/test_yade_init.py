"""Starting a run from another run's final state (``init``): the flow carries on, with the new
run's slope and contacts, and a start state with other grains is refused."""
import numpy as np
import pytest

from lib.study import aggregate, catalogue
from lib.run import h5schema
from tests.conftest import SHORT_FLOW, run_yade

pytestmark = pytest.mark.yade

#: the start state: the session's short steady flow at 21 deg (tests/conftest.py)
SOURCE = SHORT_FLOW


def args(d):
    return [f"{k}={v}" for k, v in d.items()]


@pytest.fixture
def source(short_flow):
    return short_flow


def test_a_run_started_from_a_flow_goes_on_flowing(source, tmp_path):
    out = tmp_path / "next.h5"
    nxt = dict(SOURCE, theta=22, kn=4e4, tEnd=2, tAvg=1, sampleEvery=0.05)
    res = run_yade("yade_scripts/chute.py", *args(nxt), f"init={source}", f"out={out}")
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    src, run = h5schema.read_run(source), h5schema.read_run(out)
    assert run.attrs["N_s"] == src.attrs["N_s"] and run.attrs["kn"] == 4e4
    assert run.attrs["init"] == str(source)
    assert run.attrs["init_theta"] == 21.0 and "init_theta" not in src.attrs
    assert run.attrs["deposit_theta"] == 21.0              # the chain began at 21 deg
    assert not catalogue.is_continuation(run.attrs)        # a friction-law run, at 22 deg
    # continued at 22 deg (lib.study.frictionmethods.continuation): still a law run, not a profile
    more = tmp_path / "more.h5"
    res = run_yade("yade_scripts/chute.py", *args(nxt), f"init={out}",
                   f"out={more}")
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    cont = h5schema.read_run(more).attrs
    assert (cont["init_theta"], cont["deposit_theta"]) == (22.0, 21.0)
    assert not catalogue.is_continuation(cont)
    t, vx = run.timeseries["t"], run.timeseries["vx_mean"]
    assert t[0] < 0.1                                      # the clock restarts at 0
    v_src = src.timeseries["vx_mean"][-1]
    assert v_src > 1.0                                     # the source was flowing
    assert vx[0] == pytest.approx(v_src, rel=0.05)         # and so is the start
    assert np.all(np.abs(vx - v_src) < 0.2 * v_src)
    assert run.attrs["overlap_max"] < 0.02                 # no jump from the new stiffness


def test_a_start_state_with_other_grains_is_refused(source, tmp_path):
    out = tmp_path / "bad.h5"
    res = run_yade("yade_scripts/chute.py", *args(dict(SOURCE, Sr=0.25)), f"init={source}",
                   f"out={out}")
    assert res.returncode == 2 and "other grains" in res.stderr and "'Sr'" in res.stderr
    assert not out.exists()


def test_a_complete_result_made_with_other_parameters_is_not_taken_as_done(source):
    same = run_yade("yade_scripts/chute.py", *args(SOURCE), f"out={source}", "resume=1")
    assert same.returncode == 0 and "already complete" in same.stdout
    other = run_yade("yade_scripts/chute.py", *args(dict(SOURCE, kn=3e4)), f"out={source}",
                     "resume=1")
    assert other.returncode == 2 and "other parameters" in other.stderr and "'kn'" in other.stderr


def test_copies_of_one_start_share_it_and_part_ways(source, tmp_path):
    # replicas side by side (lib.campaigns.estimate.split_extension): a perturbed copy starts
    # where the state is, then follows a trajectory of its own; the same copy twice is the same
    nxt = dict(SOURCE, theta=21, tEnd=2, tAvg=1, sampleEvery=0.05)
    pos = {}
    for name, k in (("plain", 0), ("one", 1), ("again", 1), ("two", 2)):
        out = tmp_path / f"{name}.h5"
        res = run_yade("yade_scripts/chute.py", *args(nxt), f"init={source}", f"perturb={k}",
                       f"out={out}")
        assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
        assert ("copy 1, velocities perturbed" in res.stdout) == (k == 1)
        assert h5schema.read_run(out).attrs["perturb"] == k
        pos[name] = h5schema.read_final(out).grains.pos
    assert np.array_equal(pos["one"], pos["again"])
    for a, b in (("plain", "one"), ("one", "two")):
        d = np.abs(pos[a] - pos[b])
        assert d.max() > 0 and d.max() < 0.5            # apart, but nowhere near a grain yet
