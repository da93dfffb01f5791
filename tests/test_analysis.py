"""analysis/ scripts on synthetic run files with known answers (no YADE)."""
import csv
import dataclasses
import os
import subprocess

import numpy as np
import pytest

from lib.run import h5schema
from lib.physics import params
from lib.physics.profiles import Profiles
from lib.study import catalogue
from tests.conftest import ROOT

PHI, B = 0.26, 0.6


def bagnold_run(theta, sr=0.0, dr=1.0, h=30.0, n_blocks=8, seed=0, beta=1.0, tau_noise=0.0):
    """A steady run whose profiles are an exact Bagnold layer with I = (tan theta - PHI) / B,
    I taken with the length d_s D(y)^beta (beta = 1: I_D of eq. 6 is constant); its blocks'
    shear stress scattered by the relative ``tau_noise`` besides (errors on mu*)."""
    rng = np.random.default_rng(seed)
    th = np.radians(theta)
    i_true = (np.tan(th) - PHI) / B
    edges = np.arange(0.0, h + 1)
    y = 0.5 * (edges[1:] + edges[:-1])
    nu = np.full(len(y), 0.8)
    nu_l = nu * sr * (y / h) * 2 if sr else np.zeros(len(y))     # large grains towards the top
    nu_l = np.minimum(nu_l, nu)
    nu_s = nu - nu_l
    d = (nu_s + dr * nu_l) / nu
    p = 0.8 * np.cos(th) * (h - y)
    gd = i_true * np.sqrt(p) / d ** beta
    vx = np.concatenate([[0.0], np.cumsum(0.5 * (gd[1:] + gd[:-1]) * np.diff(y))]) + gd[0] * y[0]
    sigma = np.zeros((len(y), 2, 2))
    sigma[:, 1, 1] = p
    sigma[:, 0, 1] = sigma[:, 1, 0] = -p * np.tan(th)
    z = np.zeros(len(y))
    noise = 1 + 0.005 * rng.normal(size=(n_blocks, 1))
    blocks = {"nu": np.tile(nu, (n_blocks, 1)), "nu_s": np.tile(nu_s, (n_blocks, 1)),
              "nu_l": np.tile(nu_l, (n_blocks, 1)), "vx": vx * noise,
              "sigma": sigma * (1 + 0.005 * rng.normal(size=(n_blocks, 1, 1, 1)))}
    if tau_noise:
        shear = 1 + tau_noise * rng.normal(size=(n_blocks, 1))
        blocks["sigma"][:, :, 0, 1] *= shear
        blocks["sigma"][:, :, 1, 0] *= shear
    pr = Profiles(edges=edges, y=y, nu=nu, nu_s=nu_s, nu_l=nu_l, vx=vx, sigma=sigma,
                  sigma_kin=0 * sigma, nu_err=z, nu_s_err=z, nu_l_err=z, vx_err=0.005 * vx,
                  sigma_err=0.005 * np.abs(sigma), n_samples=100, t_first=0, t_last=100,
                  blocks=blocks)
    attrs = dict(params.validate(params.defaults({"theta": theta, "Sr": sr, "Dr": dr})),
                 status="complete", steady="steady", H_measured=h, t_avg_from=0.0)
    ts = {k: np.linspace(0, 1, 50) for k in h5schema.TIMESERIES}
    return h5schema.Run(attrs=attrs, profiles=pr, timeseries=ts), i_true


def test_friction_law_recovers_phi_and_b(tmp_path):
    files = []
    for k, theta in enumerate((17, 19, 21, 23)):
        for sr, dr in ((0.0, 1.0), (0.5, 3.0)):
            run, _ = bagnold_run(theta, sr, dr, seed=k)
            path = tmp_path / f"r{theta}-{sr}.h5"
            h5schema.write_run(path, run)
            files.append(str(path))
    bad, _ = bagnold_run(25)
    bad.attrs["steady"] = "not steady"                    # must be left out
    h5schema.write_run(tmp_path / "bad.h5", bad)
    files.append(str(tmp_path / "bad.h5"))
    # a campaign's summary table, as DIR/*.h5 picks it up: skipped, not a crash
    h5schema.write_table(tmp_path / "summary.h5", [{"I_D": 0.1}], {"I_D": "1"})
    files.append(str(tmp_path / "summary.h5"))
    res = subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "analysis", "friction_law.py"),
                          *files, "--out", str(tmp_path / "out")], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert "skip" in res.stderr and "bad.h5" in res.stderr
    assert "summary.h5: not a chute or ramp result" in res.stderr
    rows = list(csv.DictReader(open(tmp_path / "out" / "friction_law.csv")))
    steady = [r for r in rows if r["kind"] == "c"]          # method c: steady runs
    assert {(float(r["Dr"]), float(r["Sr"])) for r in steady} == {(1.0, 0.0), (3.0, 0.5)}
    for r in steady:
        assert float(r["n"]) == 4
        assert float(r["phi"]) == pytest.approx(PHI, abs=3 * float(r["phi_err"]) + 2e-3)
        assert float(r["b"]) == pytest.approx(B, abs=3 * float(r["b_err"]) + 1e-2)
    assert (tmp_path / "out" / "friction_law.png").stat().st_size > 10000


def test_paper_figures_and_table(tmp_path):
    d = tmp_path / "camp"
    d.mkdir()
    for theta in (17, 20, 23):
        for sr, dr in ((0.0, 1.0), (0.25, 2.0), (0.75, 4.0)):
            run, _ = bagnold_run(theta, sr, dr)
            h5schema.write_run(d / f"r{theta}-{sr}.h5", run)
    pile, _ = bagnold_run(17, 0.5, 6.0)                  # a mixture that does not flow at 17 deg
    pile = dataclasses.replace(pile, attrs=dict(pile.attrs, steady="stopped"))
    h5schema.write_run(d / "pile.h5", pile)
    out = tmp_path / "figs"
    res = subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "analysis", "paper_figures.py"),
                          str(d), "--out", str(out)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    for f in ("fig2b.png", "fig3a.png", "collapse.png", "fig3b.png", "friction_law.csv",
              "paper_table.md"):
        assert (out / f).exists(), f
    assert not (out / "methods.png").exists()          # no ramp: no methods to compare
    table = (out / "paper_table.md").read_text()
    assert "| 2 | 0.25 |" in table and "| 4 | 0.75 |" in table
    assert "I_D agrees with mono" in table          # same I_D by construction
    assert "I differs from mono" in table           # I = I_D D(y) is not
    assert "| 1.00 ± 0.00, 0.81 ± 0.00 |" in table   # I_D collapses, I does not (Dr 2)
    assert "| 1.00 ± 0.00, 0.34 ± 0.00 |" in table   # (Dr 4)
    assert "| 1.00 ± 0.00 (1.1-1.4) |" in table and "| 1.00 ± 0.00 (1.8-4.0) |" in table  # beta
    assert table.count("0.0000 ± 0.0001") + table.count("0.0001 ± 0.0001") == 2  # on the law
    assert (out / "collapse.png").stat().st_size > 10000
    assert "D rises" in table
    assert "| 6 | 0.5 |" in table and "no steady flow at theta=17 deg (flow 'stopped')" in table


@pytest.mark.parametrize("beta", [0.0, 1.0, 1.5])
def test_collapse_finds_the_length_that_makes_the_inertial_number_flat(beta):
    from lib.physics import rheology
    mono, i_true = bagnold_run(17)
    mono_short, _ = bagnold_run(17, h=28.0)            # compared at equal P, not equal y
    mix, _ = bagnold_run(17, sr=0.5, dr=4.0, beta=beta, seed=1)
    c = rheology.collapse(mix.profiles, 4.0, mono.profiles)
    assert c.beta == pytest.approx(beta, abs=0.02)
    assert c.beta_err < 0.05                            # 0.5 % noise per block
    loc = rheology.local_rheology(mix.profiles.y, mix.profiles.nu_s, mix.profiles.nu_l,
                                  mix.profiles.vx, mix.profiles.sigma, 4.0)
    _, _, central = rheology.central_part(mix.profiles)
    d = loc["D"][central]
    assert c.n == central.sum() == 20
    assert c.D_lo == pytest.approx(d.min()) and c.D_hi == pytest.approx(d.max())
    assert c.I_D_ratio == pytest.approx(np.mean(d ** (1 - beta)), rel=0.01)
    assert c.I_ratio == pytest.approx(np.mean(d ** -beta), rel=0.01)
    assert 0 < c.I_D_ratio_err < 0.05
    # a thinner reference: the deepest bins lie beyond its pressures and are left out
    short = rheology.collapse(mix.profiles, 4.0, mono_short.profiles)
    assert 15 <= short.n < 20 and short.D_lo > c.D_lo
    assert short.beta == pytest.approx(beta, abs=0.02)
    same = rheology.collapse(mono.profiles, 1.0, mono.profiles)
    assert same.I_D_ratio == pytest.approx(1.0) and np.isnan(same.beta)   # D does not vary


def test_offset_from_a_friction_law_carries_the_fit_covariance():
    from lib.physics import lawfit
    rng = np.random.default_rng(2)
    x = np.linspace(0.03, 0.14, 6)
    fit = lawfit.fit_friction_law(x, PHI + B * x + 0.002 * rng.normal(size=6),
                                    np.full(6, 0.002))
    d, err = lawfit.offset(PHI + B * 0.05 + 0.01, 0.0, 0.05, 0.0, fit)
    assert d == pytest.approx(0.01, abs=3 * err)
    # the law's own error at x: from the covariance, smaller than phi_err + x b_err
    assert 0 < err < fit.phi_err + 0.05 * fit.b_err
    d2, err2 = lawfit.offset(PHI + B * 0.05, 0.003, 0.05, 0.001, fit)
    assert err2 > np.hypot(0.003, fit.b * 0.001)


def test_ramp_vs_steady_flags_a_lagging_ramp(tmp_path):
    from analysis import ramp_vs_steady
    from lib.physics import rheology
    steady = []
    for theta in (17, 21):
        run, _ = bagnold_run(theta)
        h5schema.write_run(tmp_path / f"s{theta}.h5", run)
        steady.append(str(tmp_path / f"s{theta}.h5"))
    theta = np.linspace(16.5, 21.5, 11)
    i_d = (np.tan(np.radians(theta)) - PHI) / B

    def ramp(path, lag):
        pts = {k.split("/")[1]: np.zeros(len(theta)) for k in h5schema.RAMP_DATASETS}
        pts.update(theta=theta, I_D=i_d - lag, I_D_err=np.full(11, 0.004),
                   mu_star=np.tan(np.radians(theta)), mu_star_err=np.full(11, 0.01))
        attrs = dict(params.validate(params.defaults({"Sr": 0})), status="complete", ramp_rate=0.01)
        h5schema.write_ramp(path, attrs, pts)

    ramp(tmp_path / "slow.h5", 0.0)
    ramp(tmp_path / "fast.h5", 0.03)            # the flow lags behind the slope
    _, rows = ramp_vs_steady.compare(str(tmp_path / "slow.h5"), steady)
    assert [r["theta"] for r in rows] == [17, 21]
    assert all(abs(r["z_I_D"]) < 2 and abs(r["z_mu_star"]) < 2 for r in rows)
    _, rows = ramp_vs_steady.compare(str(tmp_path / "fast.h5"), steady)
    assert all(r["z_I_D"] < -2 for r in rows)


def test_friction_points_skip_a_ramp_too_short_to_measure_its_scatter(tmp_path, capsys):
    from analysis import friction_law
    theta = np.array([17.0, 17.1, 17.2])
    pts = {k.split("/")[1]: np.zeros(3) for k in h5schema.RAMP_DATASETS}
    pts.update(theta=theta, I_D=np.full(3, 0.04), I_D_err=np.full(3, 0.004),
               mu_star=np.tan(np.radians(theta)), mu_star_err=np.full(3, 0.01))
    attrs = dict(params.validate(params.defaults({"Sr": 0})), status="complete", ramp_rate=0.001)
    h5schema.write_ramp(tmp_path / "short.h5", attrs, pts)
    run, _ = bagnold_run(17)
    h5schema.write_run(tmp_path / "s17.h5", run)
    got = friction_law.load_points([str(tmp_path / "short.h5"), str(tmp_path / "s17.h5")])
    assert [p[1] for p in got] == ["c"]                 # the steady point only
    err = capsys.readouterr().err
    assert "skip" in err and "short.h5" in err and "finite windows" in err


def test_ramp_value_at_a_slope_follows_the_trend_and_widens_for_correlated_windows():
    from analysis.ramp_vs_steady import ramp_value_at
    from tests.test_rheology_stats import _ar1
    theta = np.linspace(20.5, 21.5, 50)
    trend = 0.1 + 0.02 * (theta - 21)                       # I_D rising along the ramp
    v, e = ramp_value_at(theta, trend, np.full(50, 1e-3), 21.0)
    assert v == pytest.approx(0.1) and e == pytest.approx(0.0, abs=1e-12)
    # windows correlated over ~5 windows: the error is wider than the independent-scatter one
    x = theta - 21
    a = np.vstack([np.ones_like(x), x]).T
    ratios = []
    for seed in range(20):
        noisy = trend + 1e-3 * _ar1(np.random.default_rng(seed), 50, np.exp(-1 / 5.0))
        v, e = ramp_value_at(theta, noisy, np.full(50, 1e-3), 21.0)
        resid = noisy - a @ np.linalg.lstsq(a, noisy, rcond=None)[0]
        plain = np.sqrt(np.sum(resid ** 2) / 48 * np.linalg.inv(a.T @ a)[0, 0])
        ratios.append(e / plain)
    assert np.median(ratios) > 1.5


def test_compare_runs_gives_z_against_the_first_run(tmp_path):
    from analysis import compare_runs
    a, _ = bagnold_run(17, 0.25, 2.0, seed=1)
    b, _ = bagnold_run(17, 0.25, 2.0, seed=2)                 # same state, other noise
    c, _ = bagnold_run(19, 0.25, 2.0, seed=3)                 # a faster flow
    rows = compare_runs.summary_rows([a, b, c], ["a", "b", "c"])
    assert abs(rows[1]["z_I_D"]) < 3 and abs(rows[1]["z_mu_star"]) < 3
    assert rows[2]["z_I_D"] > 10 and rows[2]["z_mu_star"] > 10
    assert "z_I_D" not in rows[0]
    assert rows[0]["t_from"] == 0.0
    for name, run in zip("abc", (a, b, c)):
        h5schema.write_run(tmp_path / f"{name}.h5", run)
    res = subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "analysis", "compare_runs.py"),
                          *(str(tmp_path / f"{n}.h5") for n in "abc"), "--out", str(tmp_path / "o"),
                          "--labels", "random,layered,steeper", "--name", "starts"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    md = (tmp_path / "o" / "starts.md").read_text()
    assert md.count("\n") == 5 and "| layered | complete | steady |" in md
    assert (tmp_path / "o" / "starts.png").stat().st_size > 10000


def test_profile_rank_picks_the_campaign_run_of_a_mixture():
    from lib.study import aggregate
    base = dict(Dr=4.0, Sr=0.75, theta=17.0, seed=1, graded=1, layered=0, init="")
    rank = lambda **kw: catalogue.profile_rank(dict(base, **kw), 17.0)  # noqa: E731
    assert rank() < rank(seed=2) < rank(graded=0)               # own start before any seed
    assert rank(graded=0, seed=1) > rank(seed=4)
    assert rank(theta=18.0) > rank(graded=0, seed=9)            # the campaign's slope first
    assert rank(init="a.h5") is None and rank(theta=19.0) is None and rank(theta=15.0) is None
    mono = dict(base, Dr=1.0, Sr=0.0, graded=0)
    assert catalogue.profile_rank(mono, 17.0) < catalogue.profile_rank(dict(mono, graded=1), 17.0)


def test_an_extension_is_a_law_point_of_its_own_never_a_profile_run():
    """lib.study.frictionmethods.extension: from a steady result at its slope, averaged whole."""
    from lib.study import aggregate
    from lib.run import runfiles
    profile = dict(Dr=2.0, Sr=0.25, theta=17.0, seed=1, graded=1, layered=0, init="",
                   status="complete", steady="steady", detectSteady=1)
    ext = dict(profile, graded=0, init="p.h5", init_theta=17.0, deposit_theta=17.0,
               detectSteady=0)
    assert catalogue.is_extension(ext) and not catalogue.is_continuation(ext)
    assert catalogue.profile_rank(ext, 17.0) is None and catalogue.profile_rank(profile, 17.0)
    assert not catalogue.is_extension(dict(ext, detectSteady=1))   # a continuation, detected
    assert not catalogue.is_extension(profile)
    assert catalogue.is_extension(dict(ext, theta=19.0, init_theta=19.0))   # of a law run
    below = dict(ext, theta=16.0, detectSteady=1)               # a run under a law's start
    assert catalogue.is_run_below(below) and not catalogue.is_run_below(ext)
    up = dict(below, theta=19.0)                                # a law run above its start
    assert catalogue.is_run_up(up) and not catalogue.is_run_up(below)
    assert not catalogue.is_run_up(ext) and not catalogue.is_run_up(profile)
    assert not catalogue.is_run_below(dict(below, theta=19.0)) and not catalogue.is_run_below(
        profile)
    assert catalogue.profile_rank(below, 17.0) is None and not catalogue.is_continuation(below)


def test_a_continuation_at_its_slope_is_a_profile_run_and_wins_over_an_unsteady_one():
    """Dr 3 Sr 1/4: not steady by its cap, continued from its final state at 17 deg."""
    from lib.study import aggregate
    from lib.run import runfiles
    base = dict(Dr=3.0, Sr=0.25, theta=17.0, seed=1, graded=1, layered=0, init="",
                status="complete", steady="not steady")
    cont = dict(base, graded=0, init="a.h5", init_theta=17.0, steady="steady")
    law = dict(cont, theta=19.0)
    assert catalogue.is_continuation(cont) and not catalogue.is_continuation(law)
    assert not catalogue.is_continuation(dict(cont, init_theta=15.0))
    old = {k: v for k, v in cont.items() if k != "init_theta"}     # written before init_theta
    assert not catalogue.is_continuation(old) and catalogue.profile_rank(old, 17.0) is None
    # a law run continued at its slope (lib.study.frictionmethods.continuation) is a law run
    law_cont = dict(law, init_theta=19.0, deposit_theta=17.0)
    assert runfiles.deposit_theta(law_cont) == 17.0 and not catalogue.is_continuation(law_cont)
    assert catalogue.continues_at_its_slope(law_cont) and catalogue.continues_at_its_slope(cont)
    assert not catalogue.continues_at_its_slope(law) and not catalogue.continues_at_its_slope(base)
    assert catalogue.is_continuation(dict(cont, deposit_theta=17.0))
    assert runfiles.deposit_theta(base) == 17.0 and runfiles.deposit_theta(cont) == 17.0
    rank = catalogue.profile_rank
    assert rank(law, 17.0) is None and rank(law_cont, 19.0) is None
    assert rank(cont, 17.0) < rank(base, 17.0)                  # usable before unusable
    steady = dict(base, steady="steady")
    assert rank(steady, 17.0) < rank(cont, 17.0)                # the run itself, if steady
    assert rank(steady, 17.0, has_profiles=False) > rank(cont, 17.0)


def test_profile_rank_at_another_slope_takes_that_slope_only():
    """paper_figures.py --theta 20: the runs at 20 deg, not the 17 deg campaign's start slopes."""
    from lib.study import aggregate
    a = dict(Dr=4.0, Sr=0.75, theta=20.0, seed=1, graded=1, layered=0, init="")
    assert catalogue.profile_rank(a, 20.0) is not None
    assert catalogue.profile_rank(dict(a, theta=17.0), 20.0) is None
    assert catalogue.profile_rank(dict(a, theta=18.0), 20.0) is None


def test_fig2a_draws_the_paper_grid_of_fifteen_mixtures(tmp_path):
    """One panel per mixture of D_r {2, 3, 4, 6, 8} by S_r {1/4, 1/2, 3/4}; the
    quasi-monodisperse layer is not one of them, a mixture without a result is left empty."""
    import types
    from analysis import paper_figures
    from tests.test_results import _start
    rng = np.random.default_rng(4)

    def run():
        return types.SimpleNamespace(final=_start(rng, n=20), attrs=dict(L=50.0, theta=17.0,
                                                                        t_reached=100.0))
    runs = {(dr, sr): run() for dr in (2.0, 3.0, 4.0, 6.0, 8.0) for sr in (0.25, 0.5, 0.75)}
    runs[(1.0, 0.0)] = run()
    drawn = paper_figures.fig2a(runs, tmp_path / "a.png", 17.0)
    assert len(drawn) == 15 and (1.0, 0.0) not in drawn and (tmp_path / "a.png").exists()
    del runs[(8.0, 0.75)]
    assert len(paper_figures.fig2a(runs, tmp_path / "b.png", 17.0)) == 14
