"""lib.study.stopping and campaigns/stopping: the staircase's plan from its results, the
stopping slopes bracketed from a catalogue, and a table refused before any work."""
import math
import os
import subprocess
import sys
import types

import pytest

from lib.campaigns import driver, lawrounds, staircases
from lib.study import catalogue, laws, stopping

ORIGIN = "campaigns/results/heights/chute-Dr1-Sr0-theta19-H10-seed1.h5"
ATTRS = dict(Dr=1.0, Sr=0.0, H=10.0, L=50.0, poly=0.2, seed=1, theta=19.0, status="complete",
             steady="steady")


def _reader(ends):
    """results.state for a folder whose steps at the slopes of ``ends`` ended so:
    {theta: (status, steady)}."""
    def read(path):
        theta = float(os.path.basename(path)[:-3].rsplit("-down", 1)[1])
        if theta not in ends:
            return None, None, {}
        status, steady = ends[theta]
        return "run", status, dict(ATTRS, theta=theta, status=status, steady=steady)
    return read


def test_a_step_starts_one_degree_lower_from_the_flow_above_it():
    first = stopping.step_job(ORIGIN, ATTRS, ORIGIN)
    p = first.params
    assert p["theta"] == 18.0 and p["init"] == ORIGIN and p["role"] == "stopping"
    assert first.needs == ()                 # a committed flow: nothing to wait for
    assert first.out == "chute-Dr1-Sr0-theta19-H10-seed1-down18.h5" == p["description"] + ".h5"
    assert {k: p[k] for k in stopping.STEP_RUN} == stopping.STEP_RUN
    assert (p["Dr"], p["Sr"], p["H"], p["L"], p["seed"]) == (1.0, 0.0, 10.0, 50.0, 1)
    second = stopping.step_job("dir/" + first.out, dict(ATTRS, theta=18.0), ORIGIN)
    assert second.needs == (first.out,)      # the step above, in the folder
    assert second.out == "chute-Dr1-Sr0-theta19-H10-seed1-down17.h5"   # never nested


@pytest.mark.parametrize("ends, slopes", [
    ({}, [18.0]),                                                       # nothing run yet
    ({18.0: ("complete", "steady")}, [18.0, 17.0]),                     # flows: one lower
    ({18.0: ("complete", "not steady")}, [18.0, 17.0]),                 # still flowing at its cap
    ({18.0: ("complete", "steady"), 17.0: ("complete", "stopped")}, [18.0, 17.0]),   # done
    ({18.0: ("failed: overlap", None)}, [18.0]),                        # lost: the chain ends
])
def test_the_plan_goes_down_while_the_layer_flows_and_ends_at_its_stop(ends, slopes):
    jobs = stopping.plan(ORIGIN, ATTRS, "dir", read=_reader(ends))
    assert [j.params["theta"] for j in jobs] == slopes
    assert all(j.needs == (a.out,) for a, j in zip(jobs, jobs[1:]))


def test_the_staircase_stops_at_the_floor():
    ends = {th: ("complete", "steady") for th in range(12, 19)}
    jobs = stopping.plan(ORIGIN, ATTRS, "dir", read=_reader(ends))
    assert jobs[-1].params["theta"] == stopping.FLOOR and len(jobs) == 19 - 12
    assert stopping.plan(ORIGIN, dict(ATTRS, theta=12.5), "dir", read=_reader({})) == []


@pytest.mark.parametrize("attrs, end", [
    ({}, None), ({"status": "complete", "steady": "stopped"}, stopping.STOPPED),
    ({"status": "complete", "steady": "steady"}, stopping.STEADY),
    ({"status": "complete", "steady": "not steady"}, stopping.SLOWING),
    ({"status": "failed: NaN"}, stopping.LOST), ({"status": "checkpointed"}, stopping.LOST)])
def test_verdict(attrs, end):
    assert stopping.verdict(attrs) == end


def _entry(name, theta, steady="steady", init="", mixture=(4.0, 0.75), H=20.0, role="profile"):
    attrs = dict(Dr=mixture[0], Sr=mixture[1], theta=theta, H=H, init=init, status="complete",
                 steady=steady, role=role)
    return catalogue.Entry(path=f"/r/{name}.h5", name=name, kind="run", role=role,
                           start=init, mixture=mixture, theta=theta, H=H, L=50.0, seed=1,
                           status="complete", usable="" if steady == "steady" else f"flow {steady!r}",
                           t_reached=300.0, work=60.0, attrs=attrs,
                           run=types.SimpleNamespace(profiles=True))


def test_brackets_take_the_lowest_steady_flow_and_the_highest_stop_from_a_flow():
    es = [_entry("p17", 17.0), _entry("p19", 19.0),
          _entry("s16", 16.0, "not steady", init="p17.h5", role="stopping"),
          _entry("s15", 15.0, "steady", init="s16.h5", role="stopping"),
          _entry("s14", 14.0, "stopped", init="s15.h5", role="stopping"),
          _entry("d13", 13.0, "stopped", role="profile"),     # a deposit that never started
          _entry("m17", 17.0, mixture=(1.0, 0.0))]              # another layer: no stop seen
    b4, b1 = sorted(stopping.brackets(es), key=lambda b: -b.key[0])
    assert (b4.flows, b4.steady_name, b4.stops, b4.stop_name) == (15.0, "s15", 14.0, "s14")
    assert b4.theta_stop == (14.0, 15.0) and b4.consistent and b4.slowing == ()
    assert b1.key == (1.0, 0.0) and b1.flows == 17.0 and math.isnan(b1.stops)


def test_a_flow_slowing_above_the_stop_is_named_and_a_stop_above_a_flow_is_inconsistent():
    es = [_entry("p17", 17.0), _entry("s16", 16.0, "not steady", init="p17.h5"),
          _entry("s15", 15.0, "stopped", init="s16.h5")]
    (b,) = stopping.brackets(es)
    assert b.slowing == (16.0,) and b.theta_stop == (15.0, 17.0)
    (bad,) = stopping.brackets(es + [_entry("b18", 18.0, "stopped", init="p17.h5")])
    assert not bad.consistent and bad.stopped_higher == (18.0,)
    assert bad.theta_stop == (15.0, 17.0)       # the bracket under the lowest steady flow


def test_a_staircase_step_is_never_a_law_point():
    skipped = []
    pts = laws.points([_entry("p17", 17.0, role="stopping", init="x.h5")], skipped=skipped)
    assert pts == [] and "staircase" in skipped[0][1]


def _table(tmp_path, text):
    path = tmp_path / "t.table"
    path.write_text(text)
    return str(path)


def test_a_bad_table_is_refused_in_one_line_before_any_work(tmp_path, capsys):
    cases = [("Dr\n4\n", "needs an init= steady flow"),
             ("init\n'campaigns/results/paper/nothing.h5'\n", "no such file"),
             ("init\n", "no rows")]
    for text, why in cases:
        assert staircases.drive(_table(tmp_path, text), str(tmp_path / "out")) == driver.REFUSED
        err = capsys.readouterr().err.strip()
        assert err.startswith("campaigns/stopping: refused:") and why in err
        assert "\n" not in err and not (tmp_path / "out").exists()


def test_a_start_that_is_no_steady_flow_is_refused(tmp_path, capsys):
    # Dr 3 Sr 1/4 at 17 deg: its 2000 t0 cap ended before a steady state (campaigns/paper.table)
    rel = "campaigns/results/paper/chute-Dr3-Sr0.25-theta17-H30-seed1-tEnd2000-precision0.03-graded1.h5"
    assert staircases.drive(_table(tmp_path, f"init\n'{rel}'\n")) == driver.REFUSED
    assert "is not a steady chute result (flow" in capsys.readouterr().err


def test_the_committed_table_plans_from_its_results(monkeypatch):
    out = subprocess.run([sys.executable, os.path.join(driver.ROOT, "campaigns", "stopping"),
                          "--dry-run"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    monkeypatch.chdir(driver.ROOT)
    starts = staircases.origins(os.path.join("campaigns", "stopping.table"))
    folder = os.path.join("campaigns", "results", "stopping")
    planned = staircases.plan_all(starts, folder)
    todo, kept = lawrounds.pending(planned, folder)
    assert len(planned) >= len(starts)        # every staircase has at least its first step
    assert out.stdout.splitlines() == lawrounds.plan_lines(planned, todo, kept)


def _law_points(phi, b, H=20.0, key=(4.0, 0.75)):
    from lib.physics import locality
    return [locality.Point(key=key, H=H, theta=th, I_D=i, I_D_err=0.001, mu=phi + b * i,
                           mu_err=0.001) for th, i in ((17.0, 0.04), (19.0, 0.08))]


@pytest.mark.parametrize("phi, verdict", [(0.25, "stops where the law flows"),
                                          (0.30, "flows where the law stops"),
                                          (math.tan(math.radians(15.0)), "at the law's stop")])
def test_a_stop_is_judged_against_the_arctan_of_its_law(phi, verdict):
    from lib.reports import stoppingslopes
    es = [_entry("p17", 17.0), _entry("s16", 16.0, init="p17.h5", role="stopping"),
          _entry("s15", 15.0, "stopped", init="s16.h5", role="stopping")]
    t = stoppingslopes.stopping_slopes(es, _law_points(phi, 1.0))
    (r,) = t.records()
    assert (r["flows_at"], r["stops_at"], r["verdict"], r["law_of"]) == (16.0, 15.0, verdict, "H")
    assert r["arctan_phi"].value == pytest.approx(math.degrees(math.atan(phi)))
    assert t.summary == {"layers": 1, "above": int(verdict == "stops where the law flows")}
    # a layer whose mixture has no law is not a row; one without a stop says so
    assert not stoppingslopes.stopping_slopes(es, _law_points(phi, 1.0, key=(1.0, 0.0))).rows
    (r,) = stoppingslopes.stopping_slopes(es[:2], _law_points(phi, 1.0)).records()
    assert r["verdict"] == "no stop seen" and r["stops_at"] is None
