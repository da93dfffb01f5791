"""The study's tables as data (lib.reports.datatable, lib.reports.sections, lib.reports.consistent), on
small synthetic results: what each table holds, without its markdown."""
import math
import os

import numpy as np
import pytest

from analysis import markdown
from lib.run import h5schema, summary
from lib.study import catalogue, csvtable
from lib.reports import consistent, datatable, sections
from lib.reports.datatable import Column, Measured, Table
from tests.test_analysis import bagnold_run
from tests.test_results import _start
from tests.conftest import ROOT


def _write(path, theta=17.0, dr=4.0, sr=0.5, seed=1, **attrs):
    """A steady Bagnold layer written as a committed result would be."""
    run, _ = bagnold_run(theta, sr=sr, dr=dr, seed=seed)
    run.attrs.update(dict(seed=seed, graded=1 if sr else 0, wall_time=600.0, t_reached=900.0,
                          t_steady=300.0), **attrs)
    run.final = _start(np.random.default_rng(seed))
    run.summary = dict(summary.flow_summary(run), error_model=summary.ERROR_MODEL)
    path.parent.mkdir(exist_ok=True)
    h5schema.write_run(path, run)
    return run


def test_a_table_refuses_a_row_that_does_not_fit_its_columns():
    t = Table(("a", Column("b", ".1f")), [(1, 2.0)], dict(n=1))
    assert t.names == ("a", "b") and t.records() == [{"a": 1, "b": 2.0}] and t.fmt("b") == ".1f"
    assert t.column("b") == [2.0] and len(t) == 1
    with pytest.raises(ValueError, match="2 columns"):
        Table(("a", "b"), [(1,)])


def test_a_measured_number_carries_two_figures_of_its_error_in_markdown_and_csv(tmp_path):
    assert datatable.decimals(0.0014) == 4 and datatable.decimals(0.16) == 2
    assert datatable.decimals(3.0) == 1 and datatable.decimals(30.0) == 0 and datatable.decimals(1e-9) == 6
    assert markdown.cell(Measured(0.045918, 0.001412)) == "0.0459 ± 0.0014"
    assert markdown.cell(None) == "–" and markdown.cell(math.nan, ".2f") == "–"
    assert markdown.cell(True) == "yes" and markdown.cell((1.234, math.nan), ".1f") == "1.2, –"
    t = Table(("name", "x", Column("dev", ".3f"), "ok"),
              [("a", Measured(0.045918, 0.001412), 0.01234, True),
               ("b", None, math.nan, False)])
    datatable.write_csv(t, tmp_path / "t.csv")
    fields, rows = csvtable.read(tmp_path / "t.csv")
    assert fields == ["name", "x", "x_err", "dev", "ok"]
    assert rows == [["a", "0.0459", "0.0014", "0.012", "yes"], ["b", "", "", "", "no"]]


def test_a_csv_does_not_depend_on_the_last_bits_of_a_float(tmp_path):
    """Two machines' fits differ in the 16th digit: written at the precision they carry, the
    files are the same bytes."""
    rows = lambda eps: [("a", Measured(0.2582347 * (1 + eps), 0.00213 * (1 + eps)),  # noqa: E731
                         0.0123456 * (1 + eps))]
    for name, eps in (("one.csv", 0.0), ("two.csv", 3e-15)):
        datatable.write_csv(Table(("n", "phi", Column("dev", ".4f")), rows(eps)), tmp_path / name)
    assert (tmp_path / "one.csv").read_bytes() == (tmp_path / "two.csv").read_bytes()


@pytest.mark.parametrize("holds,verdict", [
    ({}, "not measured"), ({"a": True, "b": True}, "confirmed"),
    ({"a": False}, "refuted"), ({"a": True, "b": False}, "partly")])
def test_a_claims_verdict(holds, verdict):
    assert sections.verdict(holds) == verdict


def test_the_mixtures_table_holds_each_mixtures_row_and_the_missing_ones(tmp_path):
    run = _write(tmp_path / "r" / "mix.h5")
    _write(tmp_path / "r" / "mono.h5", dr=1.0, sr=0.0)
    cat = catalogue.read(str(tmp_path / "r"))
    fits = [dict(kind="c", Dr=4.0, Sr=0.5, phi=0.27, phi_err=0.004, b=0.9, b_err=0.1)]
    t = sections.mixtures(cat, fits)
    assert len(t) == 16 and t.summary["have"] == 1 and t.summary["mono"]
    assert t.summary["core_hours"] == pytest.approx(2 * 600 / 3600)
    rows = {(r["Dr"], r["Sr"]): r for r in t.records()}
    mix, missing = rows[(4.0, 0.5)], rows[(8.0, 0.75)]
    s = summary.of(run)
    assert (mix["start"], mix["state"], mix["t_steady"], mix["t_end"]) == ("graded", "steady",
                                                                           300.0, 900.0)
    assert mix["I_D"] == Measured(s["I_D"], s["I_D_err"]) and mix["phi"] == Measured(0.27, 0.004)
    assert rows[(1.0, 0.0)]["phi"] is None                 # no law given for the mono layer
    assert missing["state"] == "not yet run" and missing["I_D"] is None


def test_claims_of_a_bagnold_mixture_and_of_laws_alone(tmp_path):
    """Claim (ii) holds on a layer whose D rises to D_r at the top; (viii) compares the laws
    of the campaign's method with the mono one, and its trend finds b falling."""
    _write(tmp_path / "r" / "mix.h5", dr=4.0, sr=0.5)
    cat = catalogue.read(str(tmp_path / "r"))
    got = {c.name: c for c in sections.claims_of({(4.0, 0.5): cat[0].run})}
    d_bed, d_top = got["ii"].values[(4.0, 0.5)]
    assert d_bed == pytest.approx(1.0, abs=0.1) and got["ii"].verdict == "confirmed"
    assert got["vii"].values == {} and not got["vii"].extra["mono"]
    assert got["ix"].verdict == "not measured"
    law = lambda dr, sr, phi, b: dict(kind="c", Dr=dr, Sr=sr, phi=phi, phi_err=0.003, b=b,  # noqa: E731
                                      b_err=0.05)
    fits = [law(1.0, 0.0, 0.26, 1.1), law(2.0, 0.25, 0.261, 1.09), law(2.0, 0.75, 0.28, 0.9),
            law(8.0, 0.25, 0.29, 0.8), law(8.0, 0.75, 0.30, 0.5)]
    got = {c.name: c for c in sections.claims_of({}, fits)}
    assert got["viii"].failed == [(2.0, 0.25)] and got["viii"].verdict == "partly"
    assert got["viii"].extra["mono"] == (Measured(0.26, 0.003), Measured(1.1, 0.05))
    trend = got["viii-trend"]
    assert trend.verdict == "confirmed" and trend.extra["laws"] == 4
    assert trend.extra["c_Dr"].value < 0 and trend.extra["c_Sr"].value < 0


def test_an_extension_of_the_same_flow_differs_by_nothing(tmp_path):
    _write(tmp_path / "r" / "point.h5", theta=19.0, init="s.h5", init_theta=17.0,
           deposit_theta=17.0, t_avg_from=300.0)
    _write(tmp_path / "r" / "longer.h5", theta=19.0, init="point.h5", init_theta=19.0,
           deposit_theta=17.0, detectSteady=0, t_reached=1500.0, t_avg_from=900.0)
    pairs, pooled = sections.extensions(catalogue.read(str(tmp_path / "r")).runs())
    (p,) = pairs.records()
    assert (p["mixture"], p["theta"], p["window_point"], p["window_extension"]) == (
        "Dr 4 Sr 0.5", 19.0, 600.0, 600.0)
    assert p["z_I_D"] == pytest.approx(0.0) and p["I_D_point"] == p["I_D_extension"]
    (q,) = [r for r in pooled.records() if r["quantity"] == "I_D"]
    assert q["pairs"] == 1 and q["drift"] is None and q["bound_95"] == pytest.approx(5.02, abs=0.01)


def test_relaxation_finds_a_slower_first_block_of_the_runs_up_the_slope(tmp_path):
    """Law runs from a steady neighbour whose first averaging block is 10 % slower: the first
    block's I_D against the others, and its share of the point's mean (1 / 8 blocks)."""
    start, _ = bagnold_run(17, sr=0.5, dr=4.0)
    start.attrs.update(t_reached=900.0, t_steady=300.0)
    h5schema.write_run(tmp_path / "s17.h5", start)
    for seed, theta in ((1, 19), (2, 21), (3, 19)):
        run, _ = bagnold_run(theta, sr=0.5, dr=4.0, seed=seed)
        run.profiles.blocks["vx"][0] *= 0.9
        run.attrs.update(init=str(tmp_path / "s17.h5"), t_reached=900.0, t_steady=150.0,
                         t_avg_from=100.0)
        if seed != 3:                    # the third was written before init_theta was kept
            run.attrs.update(init_theta=17.0)
        run.summary = dict(summary.flow_summary(run), error_model=summary.ERROR_MODEL)
        h5schema.write_run(tmp_path / f"r{seed}.h5", run)
    (g,) = sections.relaxation(catalogue.read(str(tmp_path)).runs()).records()   # none down
    assert (g["group"], g["runs"], g["t_steady"], g["block"]) == ("up from a gentler slope", 3,
                                                                  150.0, 100.0)
    first, moved = g["first_block_pct"].value, g["mean_moved_pct"].value
    assert first == pytest.approx(-10.0, abs=0.6) and moved == pytest.approx(first / 8, rel=1e-9)
    assert g["move_in_errors"] == pytest.approx(moved / g["point_err_pct"])
    assert len(sections.relaxation([])) == 0


def test_the_halves_of_a_steady_window_and_their_pooled_chi2(tmp_path):
    for seed in (1, 2):
        _write(tmp_path / "r" / f"s{seed}.h5", dr=6.0, sr=0.25, seed=seed, N_l=10)
    _write(tmp_path / "r" / "slope.h5", theta=19.0, dr=6.0, sr=0.25, seed=3)     # not at THETA
    per_run, pooled = sections.halves(catalogue.read(str(tmp_path / "r")).runs())
    assert [(r["mixture"], r["seed"], r["large_grains"]) for r in per_run.records()] == [
        ("Dr 6 Sr 0.25", 1, 10), ("Dr 6 Sr 0.25", 2, 10)]
    (i_d,) = [r for r in pooled.records() if r["quantity"] == "I_D"]
    assert i_d["group"] == "D_r ≥ 6" and i_d["runs"] == 2
    z = [r["z_I_D"] for r in per_run.records()]
    assert i_d["chi2_per_n"] == pytest.approx(np.mean(np.square(z)))


def test_the_cost_table_sums_wall_time_by_part(tmp_path):
    _write(tmp_path / "r" / "mix.h5")
    _write(tmp_path / "r" / "seed2.h5", seed=2, wall_time=1800.0)
    t = sections.costs(catalogue.read(str(tmp_path / "r")))
    parts = {r["part"]: (r["results"], r["core_hours"]) for r in t.records()}
    assert parts == {"profiles: each scene's campaign run": (1, pytest.approx(600 / 3600)),
                     "replicas: further seeds of a scene (docs/benchmark.md)":
                         (1, pytest.approx(0.5))}
    assert t.summary["results"] == 2 and t.summary["paper_results"] == 1
    assert t.summary["ratio_runs"] == 2 and len(t.summary["ratio_quartiles"]) == 3


def test_the_kernel_width_spread_leaves_out_the_widths_that_reach_the_bed():
    cols = consistent.FLOW + (Column("w"), Column("I_D"), Column("deviation"),
                              Column("bins_at_bed"))
    row = lambda name, w, x, e, bed: (name, "mono", 10.0, 19.0, "steady", w,  # noqa: E731
                                      Measured(x, e), 0.01, bed)
    t = Table(cols, [row("a", 0.5, 0.10, 0.01, 0), row("a", 1.0, 0.13, 0.01, 0),
                     row("a", 4.0, 0.05, 0.01, 5),
                     row("b", 0.5, 0.10, 0.01, 0), row("b", 4.0, 0.20, 0.01, 3)])
    got = consistent.spread(t)
    assert got["a"] == pytest.approx(3.0) and math.isnan(got["b"])


@pytest.mark.parametrize("i_d,i,holds", [
    (Measured(1.05, 0.02), Measured(1.6, 0.05), True),
    (Measured(1.20, 0.02), Measured(1.6, 0.05), False),      # beyond 0.15 and 2 sigma
    (Measured(1.20, 0.15), Measured(1.6, 0.05), True),       # within 2 sigma
    (Measured(0.90, 0.02), Measured(1.05, 0.05), False)])    # I itself is closer to 1
def test_claim_vii_collapses_where_I_D_is_near_the_mono_I_and_nearer_than_I(i_d, i, holds):
    assert sections.collapses(i_d, i) == holds


def test_the_points_of_the_law_across_heights_are_the_steady_runs_summaries(tmp_path):
    run = _write(tmp_path / "r" / "h20.h5", H=20.0)
    _write(tmp_path / "r" / "slow.h5", steady="not steady", t_steady=float("nan"))
    runs = catalogue.read(str(tmp_path / "r")).runs()
    (p,) = consistent.points(runs)
    s = summary.of(run)
    assert (p.key, p.H, p.theta, p.I_D, p.mu) == ((4.0, 0.5), 20.0, 17.0, s["I_D"], s["mu_star"])
    assert not p.consistent                       # a Bagnold layer has no centres' weight
    assert consistent.claims_of(runs) == [] and len(consistent.balances(runs)) == 0


def test_the_replica_tables_of_two_seeds_of_a_scene(tmp_path):
    from lib.physics import errors
    from lib.reports import replicareports
    for seed in (1, 2):
        _write(tmp_path / "r" / f"s{seed}.h5", seed=seed)
    runs = catalogue.read(str(tmp_path / "r")).runs()
    ((name, members),) = replicareports.scenes(runs)
    assert name == "Dr 4 Sr 0.5 17°" and len(members) == 2
    per_scene, pooled = replicareports.scatter(runs)
    (i_d,) = [r for r in per_scene.records() if r["quantity"] == "I_D"]
    x = [summary.flow_summary(m, honest=False)["I_D"] for m in members]
    assert i_d["R"] == 2 and i_d["mean"] == pytest.approx(np.mean(x))
    assert i_d["scatter"] == pytest.approx(np.std(x, ddof=1))
    assert i_d["ratio_lo"] <= i_d["ratio_before"] <= i_d["ratio_hi"]
    assert "I_D" in pooled.column("quantity")
    model = replicareports.error_model(runs).records()
    assert model and all(r["scenes"] == 1 and r["floor_in_force"] == errors.FLOOR.get(
        r["quantity"], 0) for r in model)
    assert replicareports.crossval(runs) is None                 # one scene only
    per_replica, corr = replicareports.diagnostics(runs)
    assert per_replica.column("seed") == [1, 2]
    assert corr.column("R") == [2] and math.isnan(corr.column("r_vx_slip")[0])


def law_missing_b():
    """(points, fits, costs, work left) of a campaign law of Dr 4 Sr 3/4 that meets the phi
    target but not b's, with a method-a fit beside it and three extensions left (core-s)."""
    fits = [dict(kind="c", Dr=4.0, Sr=0.75, n=3, phi=0.27, phi_err=0.004, b=0.9, b_err=0.16,
                 chi2=1.0, dof=1),
            dict(kind="a", Dr=4.0, Sr=0.75, n=9, phi=0.27, phi_err=0.001, b=0.9, b_err=0.01,
                 chi2=1.0, dof=7)]
    pts = [((4.0, 0.75), "c", th, 0.04, 0.001, 0.3, 0.002) for th in (17.0, 19.0, 21.0)]
    costs = {((4.0, 0.75), "c"): [(17.0, 600.0, 600.0), (19.0, 300.0, 300.0),
                                  (21.0, 300.0, 300.0)]}
    return pts, fits, costs, {(4.0, 0.75): [600.0, 1200.0, 1800.0]}


def test_a_campaign_law_that_misses_the_b_target_and_the_jobs_left_to_meet_it():
    from lib.reports import lawreports
    pts, fits, costs, left = law_missing_b()
    t = lawreports.campaign_laws(pts, fits, costs, left)
    (r,) = t.records()                                   # the campaign's method only
    assert (r["mixture"], r["points"], r["slopes"]) == ("Dr 4 Sr 0.75", 3, (17.0, 19.0, 21.0))
    assert r["phi_meets"] and not r["b_meets"] and r["chi2_dof"] == 1.0
    assert (r["work_min"], r["jobs_left"], r["left_min"]) == (10.0, 3, 60.0)   # above 17°
    assert t.summary == dict(missing=1, todo_jobs=3, todo_hours=1.0)
    fits[0].update(b_err=0.05)
    (r,) = lawreports.campaign_laws(pts, fits, costs).records()
    assert r["b_meets"] and r["jobs_left"] is None


def test_the_consistent_claims_are_per_flow_and_compare_with_the_mono_layer_of_the_same_height():
    heights = os.path.join(ROOT, "campaigns", "results", "heights")
    got = {c.name: c for c in consistent.claims_of(catalogue.read(heights).runs())}
    mono = consistent.MONO
    assert ((8.0, 0.75), 30.0) in got["iv"].values and (mono, 20.0) in got["iv"].values
    assert got["vii"].extra["mono"] and set(got["vii"].extra["mono"]) <= {10.0, 20.0, 30.0, 50.0}
    for key, H in got["vii"].values:
        assert key != mono and H in got["vii"].extra["mono"]    # the mono layer of its height
    assert {H for _, H in got["iv"].values} >= {20.0, 30.0, 50.0}
