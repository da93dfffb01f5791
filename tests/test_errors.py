"""lib.physics.errors: the floor adds in quadrature, and the precision stop is judged on the honest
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
