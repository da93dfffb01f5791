"""The friction-law methods (lib/study/frictionmethods.py): the jobs each needs, which result belongs
to which, and the fit of their points."""
import os

import numpy as np

import pytest

from lib.study import frictionmethods as fm

SRC = "campaigns/results/paper/chute-Dr4-Sr0.75-theta17-H30-seed1-graded1.h5"
ATTRS = dict(Dr=4.0, Sr=0.75, H=30.0, L=50.0, poly=0.2, seed=1, theta=17.0, graded=1)


def name(p):
    """A naming rule like lib.campaigns.batch.result_name's: the description if given."""
    return p.get("description", f"run-theta{p['theta']:g}") + ".h5"


def ended(**outcomes):
    """outcome(file name) of lib.study.frictionmethods.plan from {stem: outcome}."""
    return lambda n: outcomes.get(n[:-3].replace("run-theta", "t").replace("-continued", "c"))


def test_plan_orders_jobs_by_what_they_start_from():
    jobs = fm.plan(SRC, ATTRS, name, "abc")
    outs = [j.out for j in jobs]
    assert [j.method for j in jobs] == ["c", "c", "b", "b", "a"]
    assert outs[:2] == ["run-theta21.h5", "run-theta19.h5"]      # b's down leg needs 21 deg
    up, down = jobs[2], jobs[3]
    assert up.params == dict(source=SRC, rate=fm.RATE_FAST, thetaEnd=fm.THETA_TOP)
    assert down.params["source"] == os.path.join(os.path.dirname(SRC), "run-theta21.h5")
    assert down.params["rate"] == -fm.RATE_FAST and down.params["thetaEnd"] == 17.0
    assert down.needs == ("run-theta21.h5",)
    assert all(j.needs == (os.path.basename(SRC),) for j in jobs[:2])
    # the ramps wait for the top slope's run: whether it is steady decides where they go
    assert up.needs == jobs[4].needs == (os.path.basename(SRC), "run-theta21.h5")
    assert jobs[4].params["rate"] == fm.RATE_SLOW
    assert outs[4] == "ramps/" + fm.ramp_name(SRC, fm.RATE_SLOW, fm.THETA_TOP)
    run = jobs[0].params                 # the source's grains, a new slope, method c's stop
    assert run["init"] == SRC and run["seed"] == 1 and run["Dr"] == 4.0 and "graded" not in run
    assert run["precision"] == fm.STEADY_STOP["precision"]


def test_plan_b_alone_still_runs_the_steady_slopes_and_c_alone_no_ramps():
    assert [(j.method, j.kind) for j in fm.plan(SRC, ATTRS, name, "b")] == [
        ("c", "run"), ("c", "run"), ("b", "ramp"), ("b", "ramp")]
    assert {j.kind for j in fm.plan(SRC, ATTRS, name, "c")} == {"run"}


@pytest.mark.parametrize("start, unsteady, slopes, top", [
    (17.0, (), [21.0, 19.0], 21.0),
    (17.0, (21.0,), [21.0, 19.0, 18.0], 19.0),          # Dr 8 Sr 3/4
    (17.0, (21.0, 19.0), [21.0, 19.0, 18.0], 18.0),
    (17.0, (21.0, 19.0, 18.0), [21.0, 19.0, 18.0], None),
    (18.0, (21.0,), [21.0, 19.0, 18.5], 19.0),          # a mixture that starts at 18 deg
])
def test_law_slopes_stop_below_a_slope_without_steady_flow(start, unsteady, slopes, top):
    assert fm.law_slopes(start, lambda theta: theta in unsteady) == (slopes, top)


def test_plan_narrows_the_range_where_a_run_is_lost():
    jobs = fm.plan(SRC, ATTRS, name, "abc", outcome=ended(t21=fm.LOST))
    assert [j.out for j in jobs if j.kind == "run"] == [
        "run-theta21.h5", "run-theta19.h5", "run-theta18.h5"]
    ramps = [j for j in jobs if j.kind == "ramp"]
    assert [j.params["thetaEnd"] for j in ramps] == [19.0, 17.0, 19.0]
    assert ramps[1].params["source"].endswith("run-theta19.h5")
    none = fm.plan(SRC, ATTRS, name, "ab", outcome=lambda n: fm.LOST)
    assert {j.kind for j in none} == {"run"}                # no steady top: no ramps


def test_a_run_still_flowing_but_unsteady_is_continued_over_twice_the_span():
    """Dr 2 Sr 1/4 at 19 deg: complete, oscillating, no steady state by 1500 t0."""
    jobs = fm.plan(SRC, ATTRS, name, "abc", outcome=ended(t19=fm.UNSTEADY, t21=fm.STEADY))
    runs = [j for j in jobs if j.kind == "run"]
    assert [j.out for j in runs] == ["run-theta21.h5", "run-theta19.h5",
                                     "run-theta19-continued.h5"]   # no slope added
    cont = runs[2].params
    assert cont["init"] == os.path.join(os.path.dirname(SRC), "run-theta19.h5")
    assert runs[2].needs == ("run-theta19.h5",) and cont["theta"] == 19.0
    assert (cont["steadyWindow"], cont["tAvg"], cont["tEnd"]) == (400.0, 1200.0, 2400.0)
    assert cont["precision"] == fm.STEADY_STOP["precision"] and cont["Dr"] == 4.0
    # the top slope's point is its continuation: the ramps start from and wait for it
    top = fm.plan(SRC, ATTRS, name, "b", outcome=ended(t21=fm.UNSTEADY))
    down = [j for j in top if j.kind == "ramp"][1]
    assert down.needs == ("run-theta21-continued.h5",) and down.params["thetaEnd"] == 17.0


@pytest.mark.parametrize("cont, slopes", [
    (None, [21.0, 19.0]),                       # continuation still to run: the slope stays
    (fm.STEADY, [21.0, 19.0]),
    (fm.UNSTEADY, [21.0, 19.0, 18.0]),          # continued once only: then the slope is lost
    (fm.LOST, [21.0, 19.0, 18.0]),
])
def test_a_continuation_decides_its_slope(cont, slopes):
    jobs = fm.plan(SRC, ATTRS, name, "c", outcome=ended(t21=fm.UNSTEADY, t21c=cont))
    assert sorted({j.params["theta"] for j in jobs}, reverse=True) == slopes
    assert sum(j.out.endswith("-continued.h5") for j in jobs) == 1


def test_a_continuation_is_a_valid_named_campaign_row():
    from lib.campaigns import batch
    run = fm.plan(SRC, ATTRS, batch.result_name, "c")[1]
    cont = fm.continuation(run, "campaigns/results/paper", batch.result_name)
    assert cont.out == run.out[:-3] + "-continued.h5"
    p = batch.job_params(batch.table_row(cont.params))   # every relation of lib.physics.params holds
    assert p["tEnd"] >= 3 * p["steadyWindow"] + p["tAvg"]
    assert batch.table_row(cont.params)["description"] == cont.out[:-3]


def test_the_run_below_is_a_law_run_one_degree_under_the_start():
    from lib.campaigns import batch
    job = fm.below(SRC, ATTRS, batch.result_name)
    assert job.params == dict(Dr=4.0, Sr=0.75, H=30.0, L=50.0, poly=0.2, seed=1, theta=16.0,
                              init=SRC, role="below", **fm.STEADY_STOP)
    assert job.needs == (os.path.basename(SRC),) and "-theta16-" in job.out
    assert fm.below(SRC, dict(ATTRS, theta=18.0), batch.result_name).params["theta"] == 17.0
    # the same rule as the plan's own slopes
    assert fm.law_run(SRC, ATTRS, 19.0, batch.result_name) == fm.plan(
        SRC, ATTRS, batch.result_name, "c")[1]


def test_target_factor_is_the_larger_squared_ratio_to_the_targets():
    t = fm.TARGET
    assert fm.target_factor(t["phi_err"], t["b_err"]) == 1.0
    assert fm.target_factor(0.5 * t["phi_err"], 0.5 * t["b_err"]) == 1.0      # at least 1
    assert fm.target_factor(2 * t["phi_err"], 0.5 * t["b_err"]) == pytest.approx(4.0)
    assert fm.target_factor(t["phi_err"], 1.5 * t["b_err"]) == pytest.approx(2.25)


POINT = "campaigns/results/paper/chute-Dr2-Sr0.25-theta19-H30-seed1-tEnd1500.h5"
POINT_ATTRS = dict(ATTRS, Dr=2.0, Sr=0.25, theta=19.0, t_avg_from=100.0, t_reached=700.0,
                   init="/elsewhere/its-start.h5", tEnd=1500.0, precision=0.03)


@pytest.mark.parametrize("asked, span", [(900.0, 900.0), (536.5, 550.0), (600.0, 600.0),
                                         (1.0, 50.0)])
def test_an_extension_averages_a_point_its_span_again_rounded_up_to_the_step(asked, span):
    import numpy as np
    from lib.campaigns import batch
    attrs = dict(POINT_ATTRS, seed=np.int64(1), H=np.float64(30.0))     # as h5py gives them
    job = fm.extension(POINT, attrs, batch.result_name, asked)
    p = job.params
    assert p["tAvg"] == p["tEnd"] == span and p["detectSteady"] == 0
    assert p["theta"] == 19.0 and p["init"] == POINT and p["seed"] == 1 and type(p["seed"]) is int
    assert "precision" not in p and "graded" not in p          # the point's own stop is no rule here
    # named after its point whatever its length: a committed one is recognised by its name
    assert job.out == os.path.basename(POINT)[:-3] + "-extended.h5"
    assert job.needs == (os.path.basename(POINT),) and job.method == "c" and job.kind == "run"
    row = batch.table_row(p)                               # a valid named campaign row
    assert batch.job_params(row)["tAvg"] == span and batch.result_name(p) == job.out
    with pytest.raises(ValueError, match="span > 0 t0 and an averaging time > 0"):
        fm.extension(POINT, attrs, batch.result_name, 0.0)
    with pytest.raises(ValueError, match="averaging time > 0"):
        fm.extension(POINT, dict(POINT_ATTRS, t_reached=100.0), batch.result_name, 600.0)


@pytest.mark.parametrize("factor, spans", [(2.5, [900.0, 450.0]), (2.85, [1150.0, 600.0]),
                                           (1.1, [600.0, 300.0]), (1.0, [0.0, 0.0])])
def test_the_uniform_rule_averages_every_point_factor_minus_one_times_again(factor, spans):
    """1.5 x 600 = 900; 1.85 x 600 = 1110 and 1.85 x 300 = 555 rounded up to the step; 0.1 x
    600 shorter than the point itself: as long as it; a law that meets its targets: nothing."""
    assert fm.uniform_spans([600.0, 300.0], factor).tolist() == spans


def law_points(thetas=(17, 19, 21), i_d=(0.03, 0.08, 0.13), t_avg=600.0, i_err=0.002,
               mu_err=0.004):
    """[(path, attrs)] of a law's steady points on mu* = 0.26 + I_D and their measurements."""
    import numpy as np
    points = [(POINT.replace("theta19", f"theta{t}"),
               dict(POINT_ATTRS, theta=float(t), t_reached=100.0 + t_avg)) for t in thetas]
    x = np.array(i_d, float)
    n = len(x)
    return points, (x, np.full(n, i_err), 0.26 + x, np.full(n, mu_err))


def test_extensions_each_point_its_own_length_and_none_where_the_law_meets_the_targets():
    from lib.campaigns import batch
    from lib.physics import lawfit
    t = fm.TARGET
    points, measured = law_points(i_err=0.002, mu_err=0.01)
    phi, b = lawfit.extended_errors(*measured, [600.0] * 3, [0.0] * 3)
    assert phi > t["phi_err"] or b > t["b_err"]
    jobs = fm.extensions(points, measured, batch.result_name)
    spans = {j.params["theta"]: j.params["tEnd"] for j in jobs}
    assert all(s >= 600.0 and s % fm.EXTEND_STEP == 0 for s in spans.values())
    extra = [spans.get(float(th), 0.0) for th in (17, 19, 21)]
    got = lawfit.extended_errors(*measured, [600.0] * 3, extra)
    assert got[0] <= t["phi_err"] * (1 + 1e-9) and got[1] <= t["b_err"] * (1 + 1e-9)
    # cheaper than every point averaged target_factor times as long
    uniform = fm.uniform_spans([600.0] * 3, fm.target_factor(phi, b))
    assert sum(extra) < sum(uniform)
    # an extended point is not planned again, the others keep their lengths
    done = os.path.basename(jobs[0].out)[:-len(fm.EXTEND_SUFFIX) - 3] + ".h5"
    again = fm.extensions(points, measured, batch.result_name, extended={done})
    assert again == jobs[1:]
    # a law that meets the targets: none
    points, measured = law_points(i_err=0.0002, mu_err=0.0005)
    assert fm.extensions(points, measured, batch.result_name) == []


def test_only_b_short_the_middle_of_three_symmetric_points_gets_no_extension():
    from lib.campaigns import batch
    from lib.physics import lawfit
    points, measured = law_points(i_d=(0.001, 0.021, 0.041), i_err=0.0, mu_err=0.0045)
    phi, b = lawfit.extended_errors(*measured, [600.0] * 3, [0.0] * 3)
    assert phi < fm.TARGET["phi_err"] < fm.TARGET["b_err"] < b
    jobs = fm.extensions(points, measured, batch.result_name)
    assert [j.params["theta"] for j in jobs] == [17.0, 21.0]
    # as long as each other but for the rounding to the step
    assert abs(jobs[0].params["tEnd"] - jobs[1].params["tEnd"]) <= fm.EXTEND_STEP


def test_plan_refuses_unknown_methods_and_a_source_above_the_slopes():
    with pytest.raises(ValueError, match="unknown"):
        fm.plan(SRC, ATTRS, name, "cd")
    with pytest.raises(ValueError, match="theta=20"):
        fm.plan(SRC, dict(ATTRS, theta=20.0), name)
    # a mixture that stops at 17 deg starts its methods where it flows
    down = fm.plan(SRC, dict(ATTRS, theta=18.0), name, "b")[-1]
    assert down.params["thetaEnd"] == 18.0


def test_ramp_name_is_campaign_ramps_rule():
    assert fm.ramp_name("d/x-seed1.h5", -0.005, 17) == "x-seed1-ramp-0.005-to17.h5"
    assert fm.ramp_name("x.h5", 0.001, 21.0) == "x-ramp+0.001-to21.h5"


@pytest.mark.parametrize("kind, attrs, method", [
    ("ramp", dict(theta=17.0, ramp_rate=0.001, ramp_thetaEnd=21.0), "a"),
    ("ramp", dict(theta=17.0, ramp_rate=0.005, ramp_thetaEnd=21.0), "b"),
    ("ramp", dict(theta=21.0, ramp_rate=-0.005, ramp_thetaEnd=17.0), "b"),
    ("ramp", dict(theta=17.0, ramp_rate=0.01, ramp_thetaEnd=21.0), None),    # other rate
    ("run", dict(theta=19.0), "c"),
    ("run", dict(theta=23.0), "c"),
])
def test_method_of(kind, attrs, method):
    assert fm.method_of(kind, attrs) == method


def test_marginal_cost_leaves_out_the_common_start():
    spent = {"c": [(17.0, 600.0, 60.0), (17.0, 900.0, 90.0), (19.0, 300.0, 30.0), (21.0, 400.0, 40.0)],
             "a": [(17.0, 1200.0, 120.0)], "b": [(17.0, 200.0, 20.0), (21.0, 250.0, 25.0)]}
    assert fm.marginal_cost("c", spent) == (700.0, 70.0)
    assert fm.marginal_cost("a", spent) == (1200.0, 120.0)
    assert fm.marginal_cost("b", spent) == (850.0, 85.0)          # and its 21 deg start
    assert fm.marginal_cost("c", {"c": [(18.0, 5.0, 1.0), (19.0, 7.0, 2.0)]}) == (7.0, 2.0)
    # a run that gave no point was paid for by c, and is no top for b's down leg
    spent[fm.LOST] = [(23.0, 100.0, 10.0)]
    assert fm.marginal_cost("c", spent) == (800.0, 80.0)
    assert fm.marginal_cost("b", spent) == (850.0, 85.0)
    # the runs below and the extensions are the law's work, at or under the start slope too
    spent[fm.TO_TARGETS] = [(17.0, 50.0, 5.0), (16.0, 60.0, 6.0)]
    assert fm.marginal_cost("c", spent) == (910.0, 91.0)
    assert fm.marginal_cost("b", spent) == (850.0, 85.0)


M, X = (2.0, 0.25), (3.0, 0.5)          # two mixtures' keys (Dr, Sr)


def row(key, method, cost, phi_err=0.002, b_err=0.03, z=0.0):
    return dict(key=key, method=method, cost=cost, phi_err=phi_err, b_err=b_err, z_steady=z)


def test_choose_the_cheapest_method_that_meets_the_targets_everywhere():
    rows = [row(M, "a", 100), row(M, "b", 40), row(M, "c", 50),
            row(X, "a", 100), row(X, "b", 40, b_err=0.09), row(X, "c", 50)]
    assert fm.choose(rows)[0] == "c"                 # b misses b's target on x
    rows[4] = row(X, "b", 40, z=2.5)
    assert fm.choose(rows)[0] == "c"                 # b's ramps lag behind the steady runs on x
    rows[4] = row(X, "b", 40)
    assert fm.choose(rows)[0] == "b"
    rows[5] = row(X, "c", 50, z=9.0)               # c is the steady reference: no z test
    assert fm.choose(rows)[0] == "b"
    assert fm.choose(rows[:2])[0] is None            # no mixture with all three
    bad = [row(M, m, 1, phi_err=0.01) for m in "abc"]
    best, why = fm.choose(bad)
    assert best is None and "no method meets" in why and "Dr 0 Sr 0" not in why
    # a mixture no method measures to the targets does not vote, and is named
    best, why = fm.choose(rows + [dict(r, key=(8.0, 0.75)) for r in bad])
    assert best == "b" and "no method reaches the targets on Dr 8 Sr 0.75" in why
    rows[4] = row(X, "b", 40, b_err=0.09)
    assert fm.choose(rows + [dict(r, key=(8.0, 0.75)) for r in bad])[0] == "c"


def test_start_slopes_are_17_deg_and_those_below_the_law_slopes():
    assert fm.is_start_slope(17.0) and fm.is_start_slope(18.0)
    assert not fm.is_start_slope(19.0) and not fm.is_start_slope(16.0)


def friction(*args):
    import subprocess
    import sys
    from tests.conftest import ROOT
    return subprocess.run([sys.executable, os.path.join(ROOT, "campaigns", "friction"), *map(str, args)],
                          capture_output=True, text=True, timeout=120)


def test_campaigns_friction_plans_from_a_table_and_refuses_a_bad_source(tmp_path):
    """The driver's dry run: a table's 17 deg row (and the 18 deg row of a mixture that stops
    at 17) as sources, the campaign's method by default, the whole comparison on request; a
    source that is no steady flow is refused before anything runs."""
    import dataclasses
    from lib.campaigns import batch
    from lib.run import h5schema
    from tests.test_analysis import bagnold_run
    table = tmp_path / "t.table"
    table.write_text("Dr Sr theta graded\n4 0.75 17 1\n2 0.75 18 1\n3 0.5 20 1\n")
    for number, row in batch.read_table(table):
        p = batch.job_params(row)
        run, _ = bagnold_run(p["theta"], p["Sr"], p["Dr"])
        run = dataclasses.replace(run, attrs=dict(run.attrs, **p))
        h5schema.write_run(tmp_path / (batch.job_name(row, p) + ".h5"), run)
    res = friction("--table", table, "--dir", tmp_path, "--dry-run")
    assert res.returncode == 0, res.stderr
    assert "4 jobs: 0 complete, 4 to run" in res.stdout            # c: 19 and 21 deg, twice
    assert "chute-Dr2-Sr0.75-theta21" in res.stdout and "Dr3-Sr0.5" not in res.stdout
    src = tmp_path / "chute-Dr4-Sr0.75-theta17-H30-seed1-graded1.h5"
    res = friction(src, "--methods", "abc", "--dry-run")
    assert res.returncode == 0 and "5 jobs" in res.stdout and "ramp+0.001-to21" in res.stdout
    moving = h5schema.read_run(src)
    h5schema.write_run(tmp_path / "moving.h5", dataclasses.replace(
        moving, attrs=dict(moving.attrs, steady="not steady")))
    res = friction(tmp_path / "moving.h5", "--dry-run")
    assert res.returncode == 2 and "not a complete steady chute result" in res.stderr
    # a table row whose run is no steady flow is left out by name, the others planned
    slow = tmp_path / "slow.table"
    slow.write_text(table.read_text() + "3 0.25 17 1\n")
    (number, row), = [r for r in batch.read_table(slow) if r[1]["Sr"] == "0.25"]
    h5schema.write_run(tmp_path / (batch.job_name(row, batch.job_params(row)) + ".h5"),
                       dataclasses.replace(moving, attrs=dict(moving.attrs, steady="not steady")))
    res = friction("--table", slow, "--dir", tmp_path, "--dry-run")
    assert res.returncode == 0, res.stderr
    assert "no law from chute-Dr3-Sr0.25-theta17" in res.stdout and "not steady" in res.stdout
    assert "4 jobs: 0 complete, 4 to run" in res.stdout
    # a kept failed result (a slope where the mixture does not flow steadily) is not run again
    # and does not make the call fail (what starts from it is skipped when the jobs run)
    res = friction(src, "--methods", "b", "--dry-run")
    name = next(ln.split()[2] for ln in res.stdout.splitlines() if ln.startswith("  c run"))
    failed = h5schema.read_run(src)
    h5schema.write_run(tmp_path / name, dataclasses.replace(
        failed, attrs=dict(failed.attrs, status="failed: overlap", theta=21.0)))
    res = friction(src, "--methods", "b", "--dry-run")
    assert res.returncode == 0, res.stderr
    assert f"failed before, kept, not run again: {name}" in res.stdout
    # and the law stops below it: 18 deg added, the ramps to 19 deg (c: 21, 19, 18; b: 2)
    assert "5 jobs: 0 complete, 4 to run" in res.stdout
    assert "-theta18-" in res.stdout and "ramp+0.005-to19" in res.stdout
    assert "to21" not in res.stdout
    # with a deadline nothing starts that cannot end by it, nor what waits on such a job
    res = friction(src, "--methods", "abc", "--until", "+0.1")
    assert res.returncode == 0, res.stderr
    assert "start " not in res.stdout
    assert "left for the next sitting: chute-Dr4-Sr0.75-theta19" in res.stdout
    assert "left for the next sitting: ramps/" in res.stdout and "(after " in res.stdout
    assert "job(s) left for the next sitting" in res.stdout
    res = friction(src, "--until", "7 pm")
    assert res.returncode == 2 and "--until='7 pm'" in res.stderr


def test_campaigns_friction_continues_a_law_run_still_flowing_at_its_cap(tmp_path):
    """Dr 2 Sr 1/4 at 19 deg: complete, not steady by 1500 t0 (an oscillation slower than the
    detector's span). It ran to its end, so it is not run again; its continuation is planned
    after it and no slope is added."""
    import dataclasses
    from lib.run import h5schema
    from tests.test_analysis import bagnold_run
    run, _ = bagnold_run(17.0, 0.25, 2.0)
    src = tmp_path / "chute-Dr2-Sr0.25-theta17-H30-seed1-graded1.h5"
    h5schema.write_run(src, dataclasses.replace(run, attrs=dict(run.attrs, graded=1)))
    res = friction(src, "--dry-run")
    name = next(ln.split()[2] for ln in res.stdout.splitlines() if "-theta19-" in ln)
    h5schema.write_run(tmp_path / name, dataclasses.replace(
        run, attrs=dict(run.attrs, theta=19.0, steady="not steady")))
    res = friction(src, "--dry-run")
    assert res.returncode == 0, res.stderr
    assert "3 jobs: 1 complete, 2 to run" in res.stdout
    assert f"{name[:-3]}-continued.h5 (after {name})" in res.stdout
    assert "-theta18-" not in res.stdout


@pytest.mark.parametrize("tau_noise, short", [(0.0, False), (0.3, True)])
def test_campaigns_friction_to_targets_adds_a_slope_below_then_extends_the_points(
        tmp_path, tau_noise, short):
    """A law whose three runs have ended: with --to-targets, if its fit misses the targets
    (mu* scattered by 30 % per block), a run 1 deg under its start slope first, then, once
    that has ended, the extensions the design picks among its points (the one below
    included); nothing for a law that meets them. The plan without the option is unchanged, another method refused."""
    import dataclasses
    from lib.run import h5schema
    from tests.test_analysis import bagnold_run
    src = tmp_path / "chute-Dr2-Sr0.25-theta17-H30-seed1-graded1.h5"

    def write(path, theta, seed, **attrs):
        run, _ = bagnold_run(theta, 0.25, 2.0, n_blocks=4, seed=seed, tau_noise=tau_noise)
        h5schema.write_run(path, dataclasses.replace(run, attrs=dict(
            run.attrs, graded=1, t_reached=600.0, t_avg_from=200.0, **attrs)), overwrite=True)

    def planned(res, what):
        return [ln.split()[2] for ln in res.stdout.splitlines()
                if ln.startswith("  c run") and what in ln]

    write(src, 17.0, 0)
    names = planned(friction(src, "--dry-run"), "")
    assert len(names) == 2
    for k, n in enumerate(names):
        write(tmp_path / n, 19.0 if "-theta19-" in n else 21.0, k + 1)
    assert "2 jobs: 2 complete, 0 to run" in friction(src, "--dry-run").stdout
    res = friction(src, "--to-targets", "--dry-run")
    assert res.returncode == 0, res.stderr
    if not short:
        assert "2 jobs: 2 complete, 0 to run" in res.stdout and "0 jobs to the targets" in res.stdout
        return
    low, = planned(res, "")
    assert "-theta16-" in low and f"(after {src.name})" in res.stdout
    assert "3 jobs: 2 complete, 1 to run" in res.stdout and "1 jobs to the targets: " in res.stdout
    write(tmp_path / low, 16.0, 9)
    res = friction(src, "--to-targets", "--dry-run")
    ext = planned(res, "-extended.h5")
    # the design (lib.study.frictionmethods.extension_spans) extends some of the four points,
    # each after its point; a point that barely constrains the short parameter gets no job
    assert 1 <= len(ext) < 4 and f"{3 + len(ext)} jobs: 3 complete, {len(ext)} to run" in res.stdout
    points = [src.name, low] + names
    for n in ext:
        assert n.replace("-extended", "") in points
        assert f"  c run {n} (after {n.replace('-extended', '')})" in res.stdout
    # all of it run (one extension not steady) and still short: the points it left out get
    # no job, 2 deg under the start from the start state instead
    for k, n in enumerate(ext):
        theta = next(t for t in (16.0, 17.0, 19.0, 21.0) if f"-theta{t:g}-" in n)
        write(tmp_path / n, theta, 20 + k, init=str(tmp_path / n.replace("-extended", "")),
              init_theta=theta, detectSteady=0, steady="not steady" if k == 0 else "steady")
    res = friction(src, "--to-targets", "--dry-run")
    lower, = planned(res, "")
    assert "-theta15-" in lower and "init_" + src.name[:-3] in lower
    assert "1 jobs to the targets: " in res.stdout
    write(tmp_path / lower, 15.0, 30, init=str(src), init_theta=17.0)
    res = friction(src, "--to-targets", "--dry-run")
    # once that has ended, extensions of points not extended yet (the new one among them),
    # designed again with it, or, if the design wants none of them, a degree lower again
    extended = {n.replace("-extended", "") for n in ext}
    again = planned(res, "")
    assert again and all(n.replace("-extended", "") in set(points + [lower]) - extended
                         if n.endswith("-extended.h5") else "-theta14-" in n for n in again)
    # where the mixture stops, nothing lower is tried
    write(tmp_path / lower, 15.0, 30, init=str(src), init_theta=17.0, steady="stopped")
    res = friction(src, "--to-targets", "--dry-run")
    assert planned(res, "") == [] and "0 jobs to the targets" in res.stdout
    with pytest.raises(ValueError, match="steps must be a whole number"):
        fm.below(str(src), h5schema.read_attrs(src), lambda p: "x.h5", 0)
    res = friction(src, "--to-targets", "--methods", "abc", "--dry-run")
    assert res.returncode == 2 and "--to-targets extends method c" in res.stderr


def test_the_design_reads_a_measurement_at_the_digits_it_carries():
    from lib.study import frictionmethods as fm
    assert list(fm.carried([0.123456, 0.31, 2.0], [0.0012, 0.05, float("nan")])) == [0.1235, 0.31, 2.0]
    # a resumed twin's last digits do not move the design
    i, ie = np.array([0.04, 0.08, 0.12]), np.array([0.002, 0.002, 0.002])
    mu, me = 0.27 + 0.9 * i, np.array([0.006, 0.006, 0.006])
    a = fm.extension_spans((i, ie, mu, me), [600.0] * 3, [1.0] * 3)
    b = fm.extension_spans((i * (1 + 1e-13), ie, mu, me * (1 - 1e-13)), [600.0] * 3, [1.0] * 3)
    assert a.sum() > 0 and list(a) == list(b)
