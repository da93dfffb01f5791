import math

import pytest

from lib.physics import contact


def test_undamped_collision_is_elastic_with_half_period():
    m, k = 0.3, 1e4
    e, t_c = contact.collide_exact(k, 0.0, m)
    assert e == pytest.approx(1.0, abs=1e-9)
    assert t_c == pytest.approx(math.pi * math.sqrt(m / k), rel=1e-9)


def test_force_cutoff_raises_restitution_above_the_paper_formula():
    # The paper's zeta(e) is exact without the cut-off; with it e is about 0.25 for e = 0.1.
    m = float(contact.disk_mass(1.0))
    zeta = contact.zeta_paper(0.1, m, 1e5)
    e, _ = contact.collide_exact(1e5, zeta, m / 2)
    assert 0.24 < e < 0.27


def test_discrete_converges_to_exact():
    m, k, c = 0.39, 1e5, 300.0
    e_exact, t_c = contact.collide_exact(k, c, m)
    mean, _, _, _ = contact.restitution_over_phases(k, c, m, t_c / 2000, n_phases=8)
    assert mean == pytest.approx(e_exact, abs=2e-3)


@pytest.mark.parametrize("e", [0.1, 0.5, 0.9])
@pytest.mark.parametrize("dt_frac", [0.02, 0.05])
def test_calibration_hits_target(e, dt_frac):
    cal = contact.calibrate(e, 1e5, 0.5, dt_frac, 3.0)
    assert abs(cal.e_mean["small-small"] - e) < 3e-4
    assert cal.dt == pytest.approx(dt_frac * cal.t_c)
    assert cal.ks == pytest.approx(0.5e5)
    # heavier reduced masses see relatively less damping: restitution grows
    assert cal.e_mean["small-small"] < cal.e_mean["small-large"] < cal.e_mean["large-large"]


def test_entry_phase_spread_grows_with_dt():
    s1 = contact.calibrate(0.1, 1e5, 0.5, 0.02, 1.0).e_std["small-small"]
    s2 = contact.calibrate(0.1, 1e5, 0.5, 0.1, 1.0).e_std["small-small"]
    assert 0 < s1 < s2


def test_pair_masses():
    m1, m2 = contact.pair_masses("small-large", 8.0)
    assert m2 / m1 == pytest.approx(64.0)          # 2D disks: mass ~ d^2
    assert contact.reduced_mass(*contact.pair_masses("grain-bed", 3.0)) == pytest.approx(m1)


@pytest.mark.parametrize("e, dt_frac, words", [
    # below what any damping reaches: e named with its range, and the range at this dtFrac
    (1e-6, 0.1, ["e=1e-06 is outside [0.00062, 1)", "at dtFrac=0.1, e must be in [0.033, 1)"]),
    # reachable with a smaller step: both ranges (README: e = 0.1 up to dtFrac = 0.153)
    (0.1, 0.29, ["e=0.1 at dtFrac=0.29 cannot be calibrated", "e must be in [0.298, 1)",
                 "for e=0.1, dtFrac must be in [0.001, 0.153]"]),
    # the two refusals benchmarks/stress.table held (dt-Dr8-e0.1-0.2, e0.01)
    (0.1, 0.2, ["e=0.1 at dtFrac=0.2 cannot be calibrated", "for e=0.1, dtFrac must be in [0.001, 0.153]"]),
    (0.01, 0.1, ["e=0.01 at dtFrac=0.1", "e must be in [0.033, 1)", "dtFrac must be in [0.001, 0.0729]"]),
])
def test_an_uncalibratable_restitution_names_e_dtfrac_and_their_ranges(e, dt_frac, words):
    with pytest.raises(contact.CalibrationError) as err:
        contact.calibrate(e, 1e5, 0.5, dt_frac, 3.0)
    for w in words:
        assert w in str(err.value)
    assert "different signs" not in str(err.value)


def test_calibration_limits_are_where_calibration_starts_to_fail():
    e_min, dt_max = contact.calibration_limits(0.05, 0.1)
    contact.calibrate(0.05, 1e5, 0.5, 0.999 * dt_max, 1.0)
    with pytest.raises(contact.CalibrationError):
        contact.calibrate(0.05, 1e5, 0.5, 1.01 * dt_max, 1.0)
    contact.calibrate(1.01 * e_min, 1e5, 0.5, 0.1, 1.0)
    assert dt_max == pytest.approx(0.115, abs=0.002)          # README: e = 0.05 up to 0.115
