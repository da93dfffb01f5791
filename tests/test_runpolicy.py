"""lib.run.runpolicy: the run's decisions on the synthetic flows of tests/test_steady.py, chunk by
chunk as chute.py calls it, without YADE."""
import numpy as np
import pytest

from lib.run import h5schema
from lib.physics import params
from lib.run.runpolicy import RunPolicy
from lib.physics.steady import STOPPED_VX
from tests.test_steady import _slow_flow, noisy


def series(t, vx, mean_overlap=1e-4):
    """Time series of a layer of constant height whose mean velocity is ``vx``."""
    n = len(t)
    ts = {name: np.zeros(n) for name in h5schema.TIMESERIES}
    ts.update(t=t, vx_mean=vx, ekin=400 * vx ** 2, h_flow=np.full(n, 30.0),
              y_large=np.full(n, np.nan), mean_overlap=np.full(n, mean_overlap))
    return ts


def until(ts, t_now):
    return {k: v[ts["t"] <= t_now + 1e-9] for k, v in ts.items()}


def drive(policy, ts, chunk, i_d_from=None, t_first=None):
    """Check every ``chunk`` t0 as chute.py does until the policy says done; [(t_now, event)]."""
    out = []
    for t_now in np.arange(t_first or chunk, ts["t"][-1] + 1e-9, chunk):
        out += [(t_now, ev) for ev in policy.check(until(ts, t_now), t_now, i_d_from)]
        if policy.precision_reached:
            break
    return out


def p_of(**kw):
    return params.validate(params.defaults(kw))


def test_transient_then_steady_then_precise():
    rng = np.random.default_rng(0)
    t = np.arange(0, 1000, 0.5)
    ts = series(t, noisy(t, 5 * (1 - np.exp(-t / 80.0)) + 1e-3, rng, amp=0.01))
    p = p_of(detectSteady=1, tEnd=1000, tAvg=100, steadyWindow=50, steadyTol=0.02)
    policy, asked = RunPolicy(p), []

    def i_d_from(t_from):
        asked.append(t_from)
        return 0.05, 0.0005                    # 1 % <= precision 2 %

    events = drive(policy, ts, 10.0, i_d_from)
    kinds = [ev.kind for _, ev in events]
    assert kinds.count("steady") == 1 and kinds[-1] == "precision"
    t_now, steady = next((tn, ev) for tn, ev in events if ev.kind == "steady")
    assert steady.t == pytest.approx(t_now - 150) and policy.t_steady == steady.t
    assert 5 * np.exp(-steady.t / 80.0) < 0.2 and "steady since" in steady.message
    # frames are dropped only while no steady state is known, never inside a possible window
    drops = [(tn, ev.t) for tn, ev in events if ev.kind == "drop_before"]
    assert drops and all(tn < t_now and cut == pytest.approx(tn - 150 - 0.5) for tn, cut in drops)
    # the precision is asked for the window from t_steady, once tAvg of it is there
    assert set(asked) == {steady.t} and events[-1][0] - steady.t >= 100 - 1e-9
    assert policy.verdict(until(ts, events[-1][0]), events[-1][0])[0] == "steady"
    assert policy.t_avg_from(events[-1][0]) == steady.t


def test_an_imprecise_average_goes_on():
    rng = np.random.default_rng(0)
    t = np.arange(0, 1000, 0.5)
    ts = series(t, noisy(t, np.full(len(t), 3.0), rng, amp=0.01))
    policy = RunPolicy(p_of(detectSteady=1, tEnd=1000, tAvg=100, steadyWindow=50))
    events = drive(policy, ts, 10.0, lambda t_from: (0.05, 0.01))        # 20 % > 2 %
    assert "precision" not in [ev.kind for _, ev in events] and not policy.precision_reached
    assert policy.t_steady == pytest.approx(0.0, abs=10)


def test_accelerating_flow_is_never_steady():
    rng = np.random.default_rng(1)
    t = np.arange(0, 1000, 0.5)
    ts = series(t, noisy(t, 1 + 0.02 * t, rng))
    policy = RunPolicy(p_of(detectSteady=1, tEnd=1000, tAvg=100, steadyWindow=50))
    events = drive(policy, ts, 10.0, lambda t_from: pytest.fail("no precision test"))
    assert {ev.kind for _, ev in events} == {"drop_before"}
    assert policy.t_steady is None and policy.t_avg_from(1000) == 900
    assert policy.verdict(ts, 1000)[0] == "not steady"


def test_a_layer_that_stops_is_done_after_one_still_window():
    t = np.arange(0, 400, 0.5)
    vx = np.where(t < 100, 1.0, np.exp(-(t - 100) / 10))     # arrests from t = 100
    ts = series(t, vx)
    policy = RunPolicy(p_of(detectSteady=1, tEnd=1000, tAvg=100, steadyWindow=50))
    events = drive(policy, ts, 10.0)
    t_now, stopped = events[-1]
    assert stopped.kind == "stopped" and "the layer has stopped" in stopped.message
    assert policy.precision_reached and policy.t_steady == pytest.approx(t_now - 50)
    still = vx[(t >= t_now - 50 - 1e-9) & (t <= t_now)]
    assert abs(still.mean()) < STOPPED_VX and t_now < 200
    assert policy.verdict(until(ts, t_now), t_now)[0] == "stopped"


def test_a_steady_flow_that_starts_to_drift_loses_its_window():
    t, s = _slow_flow(3, drift=0.15, amp=0.01)
    ts = series(t, s["vx"][0])
    p = p_of(detectSteady=1, tEnd=3000, tAvg=100, steadyWindow=40, steadyTol=0.01)
    policy = RunPolicy(p, t_steady=240.0)
    assert policy.check(until(ts, 1800), 1800) == []           # still steady, no precision asked
    events = policy.check(until(ts, 3000), 3000)
    assert events[0].kind == "lost" and "averaging starts again" in events[0].message
    assert policy.t_steady is None or policy.t_steady > 2000     # found again later, if at all


def test_the_overlap_warning_is_given_once_while_averaging():
    t = np.arange(0, 100, 0.5)
    ts = series(t, np.full(len(t), 2.0), mean_overlap=2e-3)
    policy = RunPolicy(p_of(detectSteady=0, tEnd=100, tAvg=20))
    assert policy.check(until(ts, 50), 50) == []                 # not averaging yet
    assert not policy.keeps_frame(79.5) and policy.keeps_frame(80.0)
    events = policy.check(until(ts, 90), 90)
    assert [ev.kind for ev in events] == ["overlap"] and "overlapWarn=0.001" in events[0].message
    assert policy.check(until(ts, 100), 100) == []
    assert policy.rigid_limit().startswith("exceeded")
    assert RunPolicy(policy.p, **policy.state()).overlap_warned     # a checkpoint keeps it


def test_without_detection_the_window_is_the_last_tavg():
    t = np.arange(0, 100, 0.5)
    rng = np.random.default_rng(4)
    ts = series(t, 2 + 0.01 * rng.normal(size=len(t)))
    policy = RunPolicy(p_of(detectSteady=0, tEnd=100, tAvg=20))
    assert policy.t_avg_from(30) == 80 and not policy.averaging(79) and policy.averaging(80)
    assert policy.verdict(ts, 100)[0] == "steady" and policy.rigid_limit() == "ok"


def test_the_precision_stop_is_judged_on_the_honest_error(monkeypatch):
    from lib.physics import errors
    rng = np.random.default_rng(0)
    t = np.arange(0, 1000, 0.5)
    ts = series(t, noisy(t, np.full(len(t), 3.0), rng, amp=0.01))
    p = p_of(detectSteady=1, tEnd=1000, tAvg=100, steadyWindow=50)
    monkeypatch.setitem(errors.FLOOR, "I_D", 0.05)           # 5 % between scenes
    # 1 % block error: 5.1 % honest, not 2 %; but averaging longer cannot help: done
    events = drive(RunPolicy(p), ts, 10.0, lambda t_from: (0.05, 0.0005))
    assert events[-1][1].kind == "precision" and "error floor" in events[-1][1].message
    # 3 % block error: neither 2 % nor below half the floor (2.5 %): goes on
    policy = RunPolicy(p)
    drive(policy, ts, 10.0, lambda t_from: (0.05, 0.0015))
    assert not policy.precision_reached


def test_eta_of_a_run_that_stops_on_precision():
    """A run steady since t = 400 t0 whose <I_D> is known to 4 % at t = 600 t0 reaches 2 % after
    (4/2)^2 = 4 times its 200 t0 of averaging (errors as 1/sqrt(T)): it ends at 1200 t0, not
    at its 3000 t0 cap, and the progress line says both, naming which is which."""
    from lib.run import monitor
    p = p_of()                              # detectSteady=1, precision 0.02, tEnd 3000
    policy = RunPolicy(p, t_steady=400.0)
    assert policy.expected_end(500.0) is None               # no precision test yet
    t = np.arange(0.5, 600.0 + 1e-9, 0.5)
    events = policy.check(series(t, np.full(len(t), 2.0)), 600.0, lambda t_from: (0.1, 0.004))
    assert [e.kind for e in events] == [] and not policy.precision_reached
    assert policy.expected_end(600.0) == pytest.approx(1200.0)
    # simulated at 1 t0 per wall second: 600 s to the precision, 2400 s to the cap
    line = monitor.progress_line(600.0, 3000.0, 600.0, 0.0, 2.0, 1e-3,
                                 t_stop=policy.expected_end(600.0), cap=True)
    assert "ETA 10m00s (precision) / 40m00s (cap)" in line
    # an error that would need longer than the cap: the cap is the end
    policy.check(series(t, np.full(len(t), 2.0)), 600.0, lambda t_from: (0.1, 0.1))
    assert policy.expected_end(600.0) == 3000.0
    assert "ETA 40m00s (cap)" in monitor.progress_line(600.0, 3000.0, 600.0, 0.0, 2.0, 1e-3,
                                                       t_stop=3000.0, cap=True)
    # detectSteady=0: the run ends at tEnd, no estimate
    assert RunPolicy(p_of(detectSteady=0)).expected_end(600.0) is None
