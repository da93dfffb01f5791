import numpy as np
import pytest

from lib.physics import rheology
from lib.physics.profiles import ProfileAccumulator, Snapshot


def snapshot(pos, vel, radius, large=None, contacts=(), t=0.0, length=10.0, omega=None):
    pos = np.asarray(pos, float)
    n = len(pos)
    radius = np.broadcast_to(np.asarray(radius, float), (n,)).copy()
    c = list(contacts)
    return Snapshot(
        t=t, length=length, pos=pos, vel=np.asarray(vel, float),
        omega=np.zeros(n) if omega is None else np.asarray(omega, float),
        radius=radius, mass=np.pi * radius ** 2,
        large=np.zeros(n, bool) if large is None else np.asarray(large, bool),
        c_pos1=np.array([x[0] for x in c], float).reshape(len(c), 2),
        c_branch=np.array([x[1] for x in c], float).reshape(len(c), 2),
        c_force=np.array([x[2] for x in c], float).reshape(len(c), 2),
        c_overlap=np.zeros(len(c)))


def lattice(n_x=10, n_y=6, r=0.5):
    x, y = np.meshgrid(np.arange(n_x) + 0.5, np.arange(n_y) + 0.5)
    return np.column_stack([x.ravel(), y.ravel()]), r


def test_uniform_translation_has_zero_kinetic_stress():
    pos, r = lattice()
    vel = np.tile([2.0, 0.3], (len(pos), 1))
    acc = ProfileAccumulator(np.arange(7.0))
    for k in range(4):
        acc.add(snapshot(pos, vel, r, t=k))
    pr = acc.result(n_blocks=2)
    np.testing.assert_allclose(pr.sigma_kin, 0.0, atol=1e-12)
    np.testing.assert_allclose(pr.vx, 2.0)
    np.testing.assert_allclose(pr.nu, np.pi / 4)           # square lattice of touching disks
    np.testing.assert_allclose(pr.nu_err, 0.0, atol=1e-15)


def test_kinetic_stress_of_known_fluctuations():
    # one disk per bin; its velocity alternates +-u in x between frames: sigma_xx = m u^2 / A
    pos = np.array([[5.0, 0.5]])
    u, r, length = 0.7, 0.3, 10.0
    acc = ProfileAccumulator([0.0, 1.0])
    for k in range(10):
        acc.add(snapshot(pos, [[u * (-1) ** k, 0.0]], r, t=k, length=length))
    pr = acc.result(n_blocks=5)
    m = np.pi * r ** 2
    assert pr.sigma_kin[0, 0, 0] == pytest.approx(m * u ** 2 / length)
    assert pr.sigma_kin[0, 1, 1] == pytest.approx(0.0)
    assert pr.vx[0] == pytest.approx(0.0, abs=1e-15)


def test_contact_stress_of_one_vertical_contact():
    # disk 1 at y = 0.5 under disk 2 at y = 1.5; repulsion F pushes 1 down, friction T along -x
    f, t = 3.0, 0.4
    snap = snapshot([[5, 0.5], [5, 1.5]], np.zeros((2, 2)), 0.5,
                    contacts=[((5, 0.5), (0, 1.0), (-t, -f))])
    acc = ProfileAccumulator([0.0, 1.0, 2.0])
    acc.add(snap)
    acc.add(snap)
    pr = acc.result(n_blocks=2)
    # branch half in each slab of area 10: sigma_yy = F * 1 * 0.5 / 10, compressive positive
    np.testing.assert_allclose(pr.sigma[:, 1, 1], [0.05 * f, 0.05 * f])
    np.testing.assert_allclose(pr.sigma[:, 0, 1], [0.05 * t, 0.05 * t])   # -(-T) * l_y
    np.testing.assert_allclose(pr.sigma[:, 1, 0], 0.0)


def test_static_column_pressure_equals_weight_above():
    # a vertical stack of n disks on a fixed bed disk at y = -0.5; g = 1 along -y
    n, length = 8, 4.0
    m = np.pi / 4
    pos = np.column_stack([np.full(n, 2.0), np.arange(n) + 0.5])
    contacts = []
    for k in range(n):            # contact below disk k carries the weight of disks k..n-1
        w = (n - k) * m
        below = (2.0, k - 0.5)
        contacts.append((below, (0.0, 1.0), (0.0, -w)))     # force on the lower body
    acc = ProfileAccumulator(np.arange(n + 2.0))
    acc.add(snapshot(pos, np.zeros((n, 2)), 0.5, contacts=contacts, length=length))
    acc.add(snapshot(pos, np.zeros((n, 2)), 0.5, contacts=contacts, length=length, t=1))
    pr = acc.result(n_blocks=2, trim=False)
    p_weight, tau = rheology.weight_above(pr.edges, pr.nu, theta_deg=0.0)
    np.testing.assert_allclose(pr.sigma[:, 1, 1], p_weight, atol=1e-12)
    np.testing.assert_allclose(tau, 0.0)


def test_large_grain_spans_bins_and_is_counted_as_large():
    snap = snapshot([[5.0, 2.0], [1.0, 0.5]], np.zeros((2, 2)), [1.5, 0.5], large=[True, False])
    acc = ProfileAccumulator(np.arange(5.0))
    acc.add(snap)
    acc.add(snap)
    pr = acc.result(n_blocks=2)
    assert np.count_nonzero(pr.nu_l) == 4
    assert np.sum(pr.nu_l) * 10 == pytest.approx(np.pi * 1.5 ** 2)
    assert np.sum(pr.nu_s) * 10 == pytest.approx(np.pi * 0.25)


def test_errors_from_blocks_and_state_roundtrip():
    pos, r = lattice(n_y=3)
    rng = np.random.default_rng(0)
    acc = ProfileAccumulator(np.arange(4.0))
    for k in range(40):
        acc.add(snapshot(pos, rng.normal(size=(len(pos), 2)) + [1, 0], r, t=k))
    pr = acc.result(n_blocks=8)
    assert np.all(pr.vx_err > 0) and np.all(np.abs(pr.vx - 1) < 5 * pr.vx_err)
    again = ProfileAccumulator.from_state(acc.state()).result(n_blocks=8)
    np.testing.assert_array_equal(again.sigma, pr.sigma)
    np.testing.assert_array_equal(again.vx_err, pr.vx_err)


def test_result_before_samples_is_an_error():
    with pytest.raises(RuntimeError, match="no samples"):
        ProfileAccumulator([0.0, 1.0]).result(2)


def test_trim_drops_bins_above_the_highest_grain():
    snap = snapshot([[5.0, 0.5]], [[1.0, 0.0]], 0.5)
    acc = ProfileAccumulator(np.arange(11.0))
    acc.add(snap)
    acc.add(snap)
    assert len(acc.result(2).y) == 1


def test_widen_errors_for_a_correlated_flow(tmp_path):
    import dataclasses
    from lib.run import h5schema
    from lib.physics import params
    from lib.physics.profiles import widen_errors
    from tests.test_rheology_stats import _ar1
    pos, r = lattice()
    acc = ProfileAccumulator(np.arange(8.0))
    for k in range(20):
        acc.add(snapshot(pos, np.tile([1.0 + 0.01 * k, 0.0], (len(pos), 1)), r, t=30.0 * k))
    pr = acc.result(10)                                  # 10 blocks over t = 0 ... 570
    t = np.arange(0.0, 600.0, 0.5)
    slow = 5 + 0.1 * _ar1(np.random.default_rng(1), len(t), np.exp(-0.5 / 100.0))
    wide = widen_errors(pr, t, slow)
    assert 1.3 < wide.err_factor < 2.2 and np.isfinite(wide.tau_vx)
    np.testing.assert_allclose(wide.vx_err, pr.vx_err * wide.err_factor)
    np.testing.assert_allclose(wide.sigma_err, pr.sigma_err * wide.err_factor)
    again = widen_errors(wide, t, slow)                  # idempotent, not compounding
    np.testing.assert_allclose(again.vx_err, wide.vx_err)
    fast = widen_errors(pr, t, 5 + 0.1 * np.random.default_rng(2).normal(size=len(t)))
    assert fast.err_factor == pytest.approx(1.0, abs=0.05)
    assert widen_errors(dataclasses.replace(pr, blocks=None), t, slow).err_factor == 1.0
    # what a reader gets is widened; the file keeps plain block errors
    attrs = dict(params.validate(params.defaults()), status="complete", steady="steady", dt=1e-4)
    ts = {name: slow for name in h5schema.TIMESERIES}
    ts["t"] = t
    h5schema.write_run(tmp_path / "r.h5", h5schema.Run(attrs=attrs, profiles=pr, timeseries=ts))
    back = h5schema.read_run(tmp_path / "r.h5").profiles
    assert back.err_factor == pytest.approx(wide.err_factor)
    np.testing.assert_allclose(back.vx_err, wide.vx_err)
