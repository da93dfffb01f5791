"""lib.physics.errors: widen is the one rule that widens a run's errors, the floor adds in
quadrature, and the precision stop is judged on the honest
error but does not wait for what averaging cannot give."""
import math

import pytest

from lib.physics import errors


@pytest.fixture
def floor(monkeypatch):
    monkeypatch.setitem(errors.FLOOR, "I_D", 0.03)


def test_without_a_floor_errors_are_unchanged():
    assert errors.honest_error("mu_star", 2.0, 0.1) == 0.1
    s = {"mu_star": 2.0, "mu_star_err": 0.1}
    assert errors.honest(s) == s


def test_floor_adds_in_quadrature(floor):
    assert errors.honest_error("I_D", 0.05, 0.002) == pytest.approx(math.hypot(0.002, 0.0015))
    out = errors.honest({"I_D": 0.05, "I_D_err": 0.002, "I": 0.02, "I_err": 0.001})
    assert out["I_err"] == 0.001 and out["I_D_err"] > 0.002


def test_precision_stop_on_the_honest_error(floor):
    assert errors.precision_reached("I_D", 0.05, 0.0005, 0.04)[::2] == (True, "precision")
    done, rel, why = errors.precision_reached("I_D", 0.05, 0.002, 0.02)
    assert not done and rel > 0.03                       # 2 % is not 2 % when the floor is 3 %
    done, rel, why = errors.precision_reached("I_D", 0.05, 0.0007, 0.02)
    assert done and why == "floor" and rel == pytest.approx(math.hypot(0.014, 0.03))
    assert errors.precision_reached("I_D", math.nan, 0.001, 0.02)[0] is False


def test_ratio_floor_combines_both_runs(floor, monkeypatch):
    monkeypatch.setitem(errors.FLOOR, "I", 0.04)
    assert errors.honest_ratio_error(1.0, 0.01, "I_D", "I") == pytest.approx(math.hypot(0.01, 0.05))
    assert errors.honest_ratio_error(1.0, 0.01, "mu_star", "mu_star") == 0.01


def test_widen_is_the_one_rule_that_widens_a_runs_errors():
    # errors.widen takes a run's time series and picks the record itself; nothing else in
    # lib/ or analysis/ calls the mechanism (lib.physics.profiles.widen_errors) directly
    import ast
    import os
    import numpy as np
    from tests.test_profiles import lattice, snapshot
    from tests.test_rheology_stats import _ar1
    from lib.physics.profiles import ProfileAccumulator, widen_errors
    pos, r = lattice()
    acc = ProfileAccumulator(np.arange(8.0))
    for k in range(20):
        acc.add(snapshot(pos, np.tile([1.0 + 0.01 * k, 0.0], (len(pos), 1)), r, t=30.0 * k))
    pr = acc.result(10)
    t = np.arange(0.0, 600.0, 0.5)
    ts = {"t": t, "vx_mean": 5 + 0.1 * _ar1(np.random.default_rng(1), len(t), np.exp(-0.5 / 100.0)),
          "h_flow": np.full(len(t), 30.0)}
    assert errors.widen(pr, ts).err_factor == widen_errors(pr, t, ts["vx_mean"]).err_factor > 1.3
    assert errors.widen(None, ts) is None
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    callers = []
    for top in ("lib", "analysis", "campaigns", "yade_scripts"):
        for base, _, files in os.walk(os.path.join(root, top)):
            for name in files:
                path = os.path.join(base, name)
                if not name.endswith(".py") or path.endswith(os.path.join("physics", "errors.py")):
                    continue
                for node in ast.walk(ast.parse(open(path).read())):
                    if isinstance(node, ast.Call) and getattr(node.func, "id", getattr(
                            node.func, "attr", "")) == "widen_errors":
                        callers.append(os.path.relpath(path, root))
    assert callers == []
