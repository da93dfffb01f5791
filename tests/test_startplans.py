"""lib.study.startplans: the chain against independent starts, on synthetic results."""
import dataclasses
import math
import types

import pytest

from lib.study import catalogue, frictionmethods, startplans

PHI, B = 0.27, 0.9          #: the law every synthetic point lies on (eq. 7)
I_OF = {17.0: 0.04, 19.0: 0.08, 21.0: 0.12}


def _entry(name, theta, role, start="", t=1000.0, work=600.0, init=""):
    attrs = dict(Dr=4.0, Sr=0.5, theta=theta, seed=1, graded=1, layered=0, init=init,
                 status="complete", steady="steady", detectSteady=1, role=role)
    if init:
        attrs.update(init_theta=17.0, deposit_theta=17.0)
    return catalogue.Entry(path=f"/r/{name}.h5", name=name, kind="run", role=role, start=start,
                           mixture=(4.0, 0.5), theta=theta, H=30.0, L=50.0, seed=1,
                           status="complete", usable="", t_reached=t, work=work, attrs=attrs,
                           run=types.SimpleNamespace(profiles=True))


def _points(db=0.0):
    """points_of(entry): one point on the law, those of independent starts on a law ``db``
    steeper through the 17 deg point."""
    def points_of(e):
        i = I_OF[e.theta]
        mu = PHI + B * i + (db * (i - I_OF[17.0]) if not e.start and e.theta != 17.0 else 0.0)
        return [(e.mixture, "c", e.theta, i, 0.0005, mu, 0.0005)]
    return points_of


def _catalogues():
    row = _entry("p17", 17.0, "profile", t=1500.0, work=900.0)
    chain = [_entry(f"c{th:g}", th, "law", start="p17.h5", init="p17.h5", t=t, work=w)
             for th, t, w in ((19.0, 800.0, 500.0), (21.0, 1100.0, 700.0))]
    other = _entry("below16", 16.0, "below", start="p17.h5", init="p17.h5")
    ind = [_entry(f"i{th:g}", th, "law", t=t, work=w)
           for th, t, w in ((19.0, 1300.0, 800.0), (21.0, 1400.0, 850.0))]
    return catalogue.Catalogue([row, *chain, other]), catalogue.Catalogue(ind)


def test_the_first_round_is_the_profile_row_and_the_law_runs_from_it():
    paper, ind = _catalogues()
    row, runs = startplans.first_round(paper, (4, 0.5))
    assert row.name == "p17" and [e.name for e in runs] == ["c19", "c21"]    # not the run below
    assert [e.name for e in startplans.independent_points(ind, (4, 0.5))] == ["i19", "i21"]
    assert startplans.first_round(paper, (8, 0.75)) == (None, [])


def test_the_chain_waits_for_its_row_and_independent_starts_do_not():
    paper, ind = _catalogues()
    c = startplans.compare(paper, ind, (4, 0.5), points_of=_points())
    assert c.chain.path_t0 == 1500.0 + 1100.0 and c.chain.path_work == 900.0 + 700.0
    assert c.independent.path_t0 == 1500.0 and c.independent.path_work == 900.0   # the row's
    assert c.path_ratio == pytest.approx(1600.0 / 900.0)
    assert c.chain.work == 900.0 + 500.0 + 700.0 and c.independent.work == 900.0 + 800.0 + 850.0
    assert c.independent.names == ("p17", "i19", "i21")
    for plan in (c.chain, c.independent):
        assert plan.fit["phi"] == pytest.approx(PHI, abs=1e-9)
        assert plan.fit["b"] == pytest.approx(B, abs=1e-7)
    assert abs(c.z_phi) < 1e-3 and abs(c.z_b) < 1e-3 and c.within_targets


def test_a_law_moved_by_its_start_is_seen_in_z_and_against_the_targets():
    paper, ind = _catalogues()
    c = startplans.compare(paper, ind, (4, 0.5), points_of=_points(db=0.2))
    assert c.independent.fit["b"] == pytest.approx(B + 0.2, abs=1e-6) and c.z_b > 5
    assert not c.within_targets
    assert frictionmethods.TARGET["b_err"] < c.independent.fit["b"] - c.chain.fit["b"]


def test_no_comparison_without_steady_points_in_both_plans():
    paper, ind = _catalogues()
    unsteady = catalogue.Catalogue([dataclasses.replace(e, usable="flow 'not steady'")
                                    for e in ind])
    assert startplans.compare(paper, unsteady, (4, 0.5), points_of=_points()) is None
    assert startplans.compare(paper, catalogue.Catalogue([]), (4, 0.5), points_of=_points()) is None


def test_the_work_factor_is_the_median_ratio_of_a_point_from_the_deposit_to_the_chain():
    paper, ind = _catalogues()
    c = startplans.compare(paper, ind, (4, 0.5), points_of=_points())
    assert startplans.work_factor([c]) == pytest.approx((800 / 500 + 850 / 700) / 2)
    assert startplans.work_factor([]) != startplans.work_factor([])          # NaN


def test_the_study_estimate_with_independent_starts_drops_the_wait_for_the_row():
    from lib.campaigns import estimate
    paper, _ = _catalogues()
    chain = estimate.study_estimate(paper, 64, "work")
    ind = estimate.study_estimate(paper, 64, "work", from_deposit=1.5)
    assert chain["critical"] == pytest.approx(900.0 + 700.0 + estimate.ROUND_S + 600.0)
    # the run below still waits for the row and a planning job after the laws (1.5 x 700)
    assert ind["critical"] == pytest.approx(1.5 * 700.0 + estimate.ROUND_S + 600.0)
    assert ind["core_h"] == pytest.approx(chain["core_h"] + 0.5 * (500 + 700) / 3600)


def _split_catalogues():
    """A law (17, 19, 21 deg) whose 19 and 21 deg points were extended, and the two parts of
    each extension from the same state."""
    row = _entry("p17", 17.0, "profile", t=1500.0, work=900.0)
    pts = [_entry(f"c{th:g}", th, "law", start="p17.h5", init="p17.h5") for th in (19.0, 21.0)]
    ext = [_entry(f"x{th:g}", th, "extension", start=f"c{th:g}.h5", init=f"c{th:g}.h5",
                  t=t, work=w) for th, t, w in ((19.0, 900.0, 300.0), (21.0, 600.0, 200.0))]
    parts = [_entry(f"x{th:g}p{k}", th, "extension", start=f"c{th:g}.h5", init=f"c{th:g}.h5",
                    t=t, work=w) for th, t, w in ((19.0, 540.0, 180.0), (21.0, 410.0, 140.0))
             for k in (1, 2)]
    return catalogue.Catalogue([row, *pts, *ext]), catalogue.Catalogue(parts)


def _split_points(shift=0.0):
    """points_of: every point on the law, the parts of the 21 deg extension ``shift`` above it
    in mu* (errors 0.0005 each)."""
    def points_of(e):
        i = I_OF[e.theta]
        mu = PHI + B * i + (shift if "p" in e.name[1:] and e.theta == 21.0 else 0.0)
        return [(e.mixture, "c", e.theta, i, 0.0005, mu, 0.0005)]
    return points_of


def test_an_extension_split_into_parts_is_compared_point_by_point_and_law_by_law():
    paper, split = _split_catalogues()
    pairs = startplans.split_parts(paper, split, (4, 0.5))
    assert [(x.name, [p.name for p in ps]) for x, ps in pairs] == [
        ("x19", ["x19p1", "x19p2"]), ("x21", ["x21p1", "x21p2"])]
    c = startplans.compare_split(paper, split, (4, 0.5), points_of=_split_points())
    assert c.serial.names == ("p17", "c19", "c21", "x19", "x21")
    assert c.split.names == ("p17", "c19", "c21", "x19p1", "x19p2", "x21p1", "x21p2")
    p19, p21 = c.points
    assert (p19.serial_t0, p19.part_t0, p19.n_parts, p19.n_steady, p19.works) == (
        900.0, 540.0, 2, 2, (300.0, 360.0))
    assert c.serial.path_t0 == 900.0 and c.split.path_t0 == 540.0     # the slowest of each
    assert abs(p21.z_mu) < 1e-9 and abs(c.z_b) < 1e-6 and c.within_targets
    moved = startplans.compare_split(paper, split, (4, 0.5), points_of=_split_points(0.002))
    # the mean of two parts (error 0.0005/sqrt 2) 0.002 above the extension (0.0005)
    assert moved.points[1].z_mu == pytest.approx(0.002 / math.hypot(0.0005 / math.sqrt(2), 0.0005))
    assert moved.z_b > 0 and moved.split.fit["b"] > moved.serial.fit["b"]
    assert startplans.compare_split(paper, catalogue.Catalogue([]), (4, 0.5)) is None
    # a part that fails its own steadiness test is paid for and gives no point
    bad = [dataclasses.replace(e, usable="flow 'not steady'") if e.name == "x21p2" else e
           for e in split]
    c = startplans.compare_split(paper, catalogue.Catalogue(bad), (4, 0.5),
                                 points_of=_split_points())
    assert (c.points[1].n_parts, c.points[1].n_steady, c.points[1].works[1]) == (2, 1, 280.0)

