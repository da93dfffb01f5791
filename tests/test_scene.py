import random

import numpy as np
import pytest

from lib.physics import params, scene


def test_counts_follow_sr_and_h():
    n_s, n_l = scene.grain_counts(dr=4, sr=0.5, h=30, length=50, poly=0.2)
    area_l = n_l * np.pi / 4 * 16 * (1 + 0.04 / 3)
    area_s = n_s * np.pi / 4 * (1 + 0.04 / 3)
    assert area_l / (area_l + area_s) == pytest.approx(0.5, abs=0.02)
    assert (area_l + area_s) / (30 * 50) == pytest.approx(0.8, rel=0.02)
    assert scene.grain_counts(3, 0.0, 30, 50, 0.2)[1] == 0


def test_sizes_are_in_their_ranges():
    p = params.validate(params.defaults({"Dr": 4, "Sr": 0.5}))
    g = scene.draw_grains(p, np.random.default_rng(0))
    assert np.all((g.d[~g.large] >= 0.8) & (g.d[~g.large] <= 1.2))
    assert np.all((g.d[g.large] >= 3.2) & (g.d[g.large] <= 4.8))


def test_bed_tiles_the_period_exactly():
    bed = scene.make_bed(50.0, 0.2, np.random.default_rng(3))
    assert bed.d.sum() == pytest.approx(50.0, rel=1e-14)
    gaps = np.diff(bed.x) - (bed.d[1:] + bed.d[:-1]) / 2      # neighbours just touch
    np.testing.assert_allclose(gaps, 0.0, atol=1e-12)
    assert bed.x[0] - bed.d[0] / 2 == pytest.approx(0.0, abs=1e-12)
    assert bed.x[-1] + bed.d[-1] / 2 == pytest.approx(50.0)
    assert np.all((bed.d > 0.75) & (bed.d < 1.25))


def assert_no_overlap_above_bed(g, length):
    """No two grains of a deposit overlap (periodic along x) and all lie above the bed tops
    (<= 0.1, deposit from y0 = 0.2)."""
    r = g.d / 2
    dx = g.pos[:, None, 0] - g.pos[None, :, 0]
    dx -= length * np.round(dx / length)
    dist = np.hypot(dx, g.pos[:, None, 1] - g.pos[None, :, 1])
    np.fill_diagonal(dist, np.inf)
    assert np.all(dist >= r[:, None] + r[None, :])
    assert np.all(g.pos[:, 1] - r >= 0.2 - 1e-12)


@pytest.mark.parametrize("over", [{"Sr": 0.0}, {"Dr": 4, "Sr": 0.75}])
def test_deposit_has_no_overlap_and_reaches_target_density(over):
    p = params.validate(params.defaults(dict(over, H=15)))
    rng = np.random.default_rng(5)
    g, nu = scene.deposit(scene.draw_grains(p, rng), p["L"], p["nuInit"], rng)
    assert_no_overlap_above_bed(g, p["L"])
    assert 0.4 < nu <= 0.55


@pytest.mark.parametrize("over", [{"Dr": 2, "Sr": 0.25}, {"Dr": 4, "Sr": 0.75}])
def test_layered_deposit_puts_every_large_grain_above_every_small_one(over):
    p = params.validate(params.defaults(dict(over, H=15, layered=1)))
    rng = np.random.default_rng(5)
    g, nu = scene.deposit(scene.draw_grains(p, rng), p["L"], p["nuInit"], rng, layered=True)
    r = g.d / 2
    top_small = np.max(g.pos[~g.large, 1] + r[~g.large])
    bottom_large = np.min(g.pos[g.large, 1] - r[g.large])
    assert bottom_large >= top_small
    assert_no_overlap_above_bed(g, p["L"])
    # each strip is filled near nu_init (less at the interface and the rough tops)
    h_small = top_small - 0.2
    nu_small = np.pi * np.sum(r[~g.large] ** 2) / (p["L"] * h_small)
    assert 0.4 < nu_small <= 0.55 and 0.35 < nu <= 0.55


@pytest.mark.parametrize("s", [0.02, 0.25, 0.5, 0.75, 0.98])
def test_graded_fraction_has_the_mixture_mean_and_rises_with_slope_one(s):
    z = np.linspace(0, 1, 200001)
    f = scene.graded_fraction(z, s)
    assert np.trapz(f, z) == pytest.approx(s, abs=1e-6)
    inside = (f > 0) & (f < 1)
    assert np.allclose(np.diff(f[inside]) / np.diff(z[inside]), 1.0)
    assert np.all(np.diff(f) >= 0) and (f[0] == 0 or f[-1] == 1)


@pytest.mark.parametrize("over", [{"Dr": 2, "Sr": 0.25}, {"Dr": 4, "Sr": 0.5},
                                  {"Dr": 4, "Sr": 0.75}])
def test_graded_deposit_follows_its_profile_without_overlap(over):
    p = params.validate(params.defaults(dict(over, graded=1)))
    rng = np.random.default_rng(3)
    g, nu = scene.deposit(scene.draw_grains(p, rng), p["L"], p["nuInit"], rng, graded=True)
    r = g.d / 2
    a = r ** 2
    assert_no_overlap_above_bed(g, p["L"])
    assert 0.4 < nu <= 0.55
    # the large grains' area-weighted mass centre is the profile's, within a grain's radius
    top = np.max(g.pos[:, 1] + r)
    s = a[g.large].sum() / a.sum()
    z = np.linspace(0, 1, 10001)
    f = scene.graded_fraction(z, s)
    predicted = 0.2 + np.trapz(z * f, z) / np.trapz(f, z) * (top - 0.2)
    y_large = np.sum(a[g.large] * g.pos[g.large, 1]) / a[g.large].sum()
    assert abs(y_large - predicted) < 0.5 * p["Dr"]
    # and it lies strictly between the random (mid-height) and the layered start
    layered_centre = 0.2 + (1 - s / 2) * (top - 0.2)
    assert 0.2 + 0.5 * (top - 0.2) + 1 < y_large < layered_centre - 1


def test_graded_without_large_grains_is_the_random_deposit():
    p = params.validate(params.defaults({"Sr": 0, "H": 10, "graded": 1}))
    runs = []
    for graded in (False, True):
        rng = np.random.default_rng(4)
        g, _ = scene.deposit(scene.draw_grains(p, rng), p["L"], p["nuInit"], rng, graded=graded)
        runs.append(g.pos)
    assert np.array_equal(*runs)


@pytest.mark.parametrize("bad, match", [({"graded": 1, "init": "runs/a.h5"}, "graded=1.*init="),
                                        ({"graded": 1, "layered": 1}, "layered=1 and graded=1")])
def test_graded_is_refused_with_init_or_layered(bad, match):
    with pytest.raises(params.ParamError, match=match):
        params.validate(params.defaults(bad))


def test_layered_is_refused_with_init():
    with pytest.raises(params.ParamError, match="layered=1.*init="):
        params.validate(params.defaults({"layered": 1, "init": "runs/a.h5"}))


def test_same_seed_same_scene_whatever_python_random_does():
    p = params.validate(params.defaults({"H": 10}))

    def build(seed):
        rng = np.random.default_rng(seed)
        random.seed(12345)          # utils.sphere() reseeds Python's random: must not matter
        g = scene.draw_grains(p, rng)
        bed = scene.make_bed(p["L"], p["poly"], rng)
        random.random()
        return scene.deposit(g, p["L"], p["nuInit"], rng)[0], bed

    (g1, b1), (g2, b2) = build(7), build(7)
    np.testing.assert_array_equal(g1.pos, g2.pos)
    np.testing.assert_array_equal(b1.d, b2.d)
    assert not np.array_equal(build(8)[0].pos, g1.pos)


def test_cell_limits():
    p = params.validate(params.defaults({"Dr": 8, "Sr": 0.75, "H": 20}))
    rng = np.random.default_rng(1)
    g, _ = scene.deposit(scene.draw_grains(p, rng), p["L"], p["nuInit"], rng)
    cell = scene.make_cell(p["L"], g, p["verletDist"])
    d_max = g.d.max()
    assert d_max + 2 * p["verletDist"] < cell.lz / 2          # bounding boxes under half the cell
    assert d_max < cell.lz                                   # no grain touches its own image
    top = np.max(g.pos[:, 1] + g.d / 2)
    assert cell.y_top_max > 2 * top                          # room to dilate above the deposit
    assert cell.y_top_max < scene.BED_Y + cell.ly - 0.6      # below the bed's periodic image


def test_bed_dips_of_equal_disks_and_of_a_drawn_bed():
    from lib.physics.scene import Bed, bed_dips, make_bed
    equal = Bed(x=np.arange(50.0) + 0.5, d=np.ones(50))
    np.testing.assert_allclose(bed_dips(equal), np.sqrt(3) / 2)
    bed = make_bed(50.0, 0.2, np.random.default_rng(1))
    h = bed_dips(bed)
    assert len(h) == len(bed.d) and 0.75 < h.min() and h.max() < 0.95
    # a small disk sinks deeper into the gaps than a large one rises above its centre line
    assert np.all(bed_dips(bed, 0.5) < bed_dips(bed, 2.0))


def test_a_perturbed_copy_keeps_the_grains_and_moves_the_velocities_a_little():
    rng = np.random.default_rng(3)
    grains = scene.Grains(pos=rng.random((50, 2)), d=np.ones(50), large=np.zeros(50, bool))
    start = scene.Start(grains=grains, vel=rng.standard_normal((50, 2)),
                        omega=rng.standard_normal(50), bed=None, ly=40.0)
    one, again, two = (scene.perturbed(start, k) for k in (1, 1, 2))
    assert one.grains is start.grains and one.ly == start.ly
    rel = np.abs(one.vel / start.vel - 1)
    assert 0 < rel.max() < 10 * scene.PERTURBATION and rel.mean() > 0.1 * scene.PERTURBATION
    assert np.array_equal(one.vel, again.vel) and not np.array_equal(one.vel, two.vel)
    assert not np.array_equal(one.omega, start.omega)
    with pytest.raises(ValueError, match="k must be a whole number >= 1"):
        scene.perturbed(start, 0)


def test_perturb_needs_a_start_state():
    with pytest.raises(params.ParamError, match="perturb=2 perturbs a start state: it needs init="):
        params.validate(params.defaults({"perturb": 2}))
    assert params.validate(params.defaults({"perturb": 2, "init": "runs/a.h5"}))["perturb"] == 2
