"""Consistent coarse-graining (lib.physics.cg): the momentum balance holds bin by bin by construction."""
import numpy as np
import pytest

from lib.physics import cg, claims, params, rheology
from lib.run import h5schema
from lib.physics.profiles import ProfileAccumulator
from tests.test_profiles import snapshot

BED_Y = -0.5


def _pile(theta_deg, rng, length=20.0):
    """A static pile of columns of disks of two sizes on bed disks (centres at y = -1/2), each
    contact carrying the weight of the column above it along g = (sin, -cos) theta: the exact
    contact forces of a pile at rest. Returns (Snapshot, centres y, masses)."""
    th = np.radians(theta_deg)
    g = np.array([np.sin(th), -np.cos(th)])
    pos, rad, contacts = [], [], []
    for x in np.arange(1.0, length, 2.5):
        r = np.where(rng.random(6) < 0.4, 3.0, 0.5) * rng.uniform(0.8, 1.2, 6)
        r = np.minimum(r, 1.2)                               # columns stay apart along x
        y = BED_Y + 0.5 + r[0] + np.concatenate([[0.0], np.cumsum(r[:-1] + r[1:])])
        m = np.pi * r ** 2
        lower = (x, BED_Y)                                   # the bed disk under the column
        for i in range(len(r)):
            above = m[i:].sum()
            contacts.append((lower, (0.0, y[i] - lower[1]), tuple(above * g)))
            lower = (x, y[i])
        pos += [(x, yi) for yi in y]
        rad += list(r)
    snap = snapshot(pos, np.zeros((len(pos), 2)), rad, contacts=contacts, length=length)
    return snap, np.array(pos)[:, 1], np.pi * np.array(rad) ** 2


@pytest.mark.parametrize("width", [0.25, 1.0, 2.5])
def test_a_pile_at_rest_balances_the_weight_of_its_centres_in_every_bin(width):
    theta = 17.0
    snap, y, m = _pile(theta, np.random.default_rng(3))
    acc = ProfileAccumulator(np.arange(0.0, 30.0), cg_width=width)
    for k in range(4):
        acc.add(snapshot(snap.pos, snap.vel, snap.radius, contacts=zip(
            snap.c_pos1, snap.c_branch, snap.c_force), t=k, length=snap.length))
    pr = acc.result(n_blocks=2, trim=False)
    p, tau = rheology.pressure_shear(pr.sigma)
    p_w, tau_w = rheology.weight_load(pr, theta)
    clear = cg.clears_bed(pr.y, width)                      # kernels above the bed centres
    assert clear.sum() >= 8
    np.testing.assert_allclose(p[clear], p_w[clear], rtol=1e-12, atol=1e-12)
    # the branch's shear -sigma_xy balances sin(theta) W; the columns carry no torque balance, so
    # sigma_yx (branches along y have no x part) is 0 and the symmetric tau is half of it here
    np.testing.assert_allclose(-pr.sigma[clear, 0, 1], tau_w[clear], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(tau[clear], tau_w[clear] / 2, rtol=1e-12, atol=1e-12)
    assert np.all(p_w[clear][:3] > 0)
    # the weight is that of the centres: far above every kernel, nothing; far below, all of it
    assert pr.weight[-1] == pytest.approx(0.0, abs=1e-12)
    dev, _, _ = claims.weight_balance(pr, theta, margin=0.0)
    assert dev == pytest.approx(0.0, abs=1e-9) or not clear[:int(len(clear) / 2)].all()


def test_the_mixed_weight_misses_the_balance_with_large_grains():
    """The same pile with P_weight from nu (disks spread over their area), as recorded before:
    off by far more than a per cent where the large disks are (why the consistent one exists)."""
    theta = 17.0
    snap, _, _ = _pile(theta, np.random.default_rng(3))
    acc = ProfileAccumulator(np.arange(0.0, 16.0))
    acc.add(snap)
    acc.add(snap)
    pr = acc.result(n_blocks=2, trim=False)
    assert pr.weight is None and pr.cg is None
    p, _ = rheology.pressure_shear(pr.sigma)
    p_w, _ = rheology.weight_load(pr, theta)
    ok = (pr.y > 2) & (p_w > 1)
    assert np.max(np.abs(p[ok] / p_w[ok] - 1)) > 0.05


def test_contact_stress_is_the_net_force_on_the_bodies_above():
    """Random grains, bed disks and contacts with arbitrary forces (Newton's third law): the
    branch stress on every kernel is (1/L) sum_i f_i B(y_i), the net contact force on each
    body times the share of the kernel below it (the identity behind the balance)."""
    rng = np.random.default_rng(7)
    length, n, n_c = 30.0, 60, 150
    pos = np.column_stack([rng.uniform(0, length, n), rng.uniform(0.2, 12.0, n)])
    rad = rng.uniform(0.4, 2.0, n)
    bed = np.column_stack([rng.uniform(0, length, 10), np.full(10, BED_Y)])
    bodies = np.vstack([pos, bed])
    i1 = rng.integers(0, n + 10, n_c)
    i2 = (i1 + rng.integers(1, n + 10, n_c)) % (n + 10)
    forces = rng.normal(size=(n_c, 2))
    contacts = [(bodies[a], bodies[b] - bodies[a], f) for a, b, f in zip(i1, i2, forces)]
    snap = snapshot(pos, np.zeros((n, 2)), rad, contacts=contacts, length=length)
    net = np.zeros((n + 10, 2))
    np.add.at(net, i1, forces)
    np.add.at(net, i2, -forces)
    edges = np.arange(0.0, 14.0)
    fine = cg.fine_edges(edges)
    sums = {k: v / length for k, v in cg.frame_sums(snap, fine).items()}
    y_k = 0.5 * (edges[1:] + edges[:-1])
    g = cg.kernel_weights(fine, y_k, 0.75)
    con = cg.fields(sums, g)["sigma"] - cg.fields(sums, g)["sigma_kin"]
    share = np.clip((bodies[:, 1][:, None] - fine[None, :-1]) / cg.BIN, 0.0, 1.0)
    b_k = share @ g.T                                        # (bodies, n): B_k(y_i)
    expect = np.einsum("ia,ik->ka", net, b_k) / length
    clear = cg.clears_bed(y_k, 0.75)
    np.testing.assert_allclose(con[clear, :, 1], expect[clear], atol=1e-12)


def test_kernels_have_unit_integral_and_a_width_at_least_the_slab():
    fine = cg.fine_edges(np.arange(0.0, 21.0))
    assert fine[0] == cg.BOTTOM and np.allclose(np.diff(fine), cg.BIN) and fine[-1] >= 20.0
    g = cg.kernel_weights(fine, [5.0, 10.3], 1.5)
    np.testing.assert_allclose(g.sum(axis=1), 1.0)
    c = 0.5 * (fine[1:] + fine[:-1])
    assert g[0] @ c == pytest.approx(5.0) and g[1] @ c == pytest.approx(10.3, abs=0.02)
    with pytest.raises(ValueError, match="at least the slab width 0.25 d_s, got 0.1"):
        cg.kernel_weights(fine, [5.0], 0.1)


def test_moving_disks_give_the_kernel_velocity_and_kinetic_stress():
    # disks of one row at y = 4.3 moving at +-u in x alternately: V = 0, sigma_xx = rho u^2
    pos = np.column_stack([np.arange(10) + 0.5, np.full(10, 4.3)])
    u, length = 0.6, 10.0
    acc = ProfileAccumulator(np.arange(0.0, 9.0), cg_width=1.0)
    for k in range(6):
        acc.add(snapshot(pos, np.column_stack([u * (-1.0) ** (np.arange(10) + k), np.zeros(10)]),
                         0.5, t=k, length=length))
    pr = acc.result(n_blocks=3, trim=False)
    rho = cg.fields({k: getattr(pr.cg, k) for k in cg.SUMS},
                    cg.kernel_weights(pr.cg.edges, pr.y, 1.0))["rho"]
    assert np.sum(rho) * 1.0 == pytest.approx(10 * np.pi * 0.25 / length, rel=1e-2)  # unit bins
    near = rho > 1e-3
    np.testing.assert_allclose(pr.vx[near], 0.0, atol=1e-12)
    np.testing.assert_allclose(pr.sigma_kin[near, 0, 0], rho[near] * u ** 2)
    np.testing.assert_allclose(pr.sigma_kin[:, 1, 1], 0.0, atol=1e-15)


def test_consistent_fields_round_trip_through_a_result_and_re_derive_at_any_width(tmp_path):
    snap, _, _ = _pile(20.0, np.random.default_rng(5))
    acc = ProfileAccumulator(np.arange(0.0, 16.0), cg_width=cg.WIDTH)
    for k in range(6):
        acc.add(snapshot(snap.pos, np.full((len(snap.pos), 2), 0.01 * k), snap.radius,
                         contacts=zip(snap.c_pos1, snap.c_branch, snap.c_force), t=k,
                         length=snap.length))
    st = ProfileAccumulator.from_state(acc.state())          # a checkpoint keeps the sums
    assert st.cg_width == cg.WIDTH and len(st.frames["cg_fl"]) == 6
    pr = acc.result(n_blocks=3)
    attrs = dict(params.validate(params.defaults()), status="complete", steady="steady", dt=1e-4)
    ts = {name: np.zeros(6) for name in h5schema.TIMESERIES}
    ts["t"] = np.arange(6.0)
    h5schema.write_run(tmp_path / "r.h5", h5schema.Run(attrs=attrs, profiles=pr, timeseries=ts))
    back = h5schema.read_run(tmp_path / "r.h5", widen=False).profiles
    assert back.cg_width == cg.WIDTH
    np.testing.assert_allclose(back.sigma, pr.sigma)
    np.testing.assert_allclose(back.weight, pr.weight)
    np.testing.assert_allclose(back.blocks["weight"], pr.blocks["weight"])
    wider = cg.consistent(back, 2.0)
    assert wider.cg_width == 2.0
    np.testing.assert_allclose(wider.sigma, cg.consistent(pr, 2.0).sigma)
    np.testing.assert_allclose(st.result(n_blocks=3).sigma, pr.sigma)


def test_packs_of_frames_keep_the_averages_and_bound_the_memory():
    snap, _, _ = _pile(17.0, np.random.default_rng(2))
    accs = [ProfileAccumulator(np.arange(0.0, 20.0), cg_width=1.0, pack=k) for k in (1, 5)]
    for t in range(20):
        s = snapshot(snap.pos, np.full((len(snap.pos), 2), np.sin(t)), snap.radius,
                     contacts=zip(snap.c_pos1, snap.c_branch, snap.c_force), t=0.5 * t,
                     length=snap.length)
        for acc in accs:
            acc.add(s)
    one, five = (acc.result(n_blocks=4) for acc in accs)
    assert len(accs[1].times) == 4 and accs[1].n_samples == 20 and five.n_samples == 20
    np.testing.assert_allclose(five.sigma, one.sigma)
    np.testing.assert_allclose(five.vx, one.vx)
    np.testing.assert_allclose(five.weight, one.weight)
    assert (five.t_first, five.t_last) == (0.0, 9.5)
    assert accs[1].packs_from(2.5) == 3 and accs[1].packs_from(2.6) == 2
    back = ProfileAccumulator.from_state(accs[1].state())
    assert back.pack == 5 and back.counts == [5, 5, 5, 5]
    from lib.physics.profiles import frames_per_pack
    assert frames_per_pack(0.5, 100, 10) == 2 and frames_per_pack(0.2, 100, 10) == 5
    assert frames_per_pack(3.0, 100, 10) == 1
    assert frames_per_pack(0.1, 2, 10) == 1           # a 2 t0 window keeps one frame a pack
