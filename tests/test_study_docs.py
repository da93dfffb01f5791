"""docs/study.md and docs/benchmark.md hold exactly what the committed results give."""
import os
import subprocess
import sys

import pytest

from analysis import markdown, method_tables, replica_tables, study_docs, study_tables
from tests.conftest import ROOT


def test_the_study_pages_are_what_the_committed_results_give():
    res = subprocess.run([sys.executable, os.path.join(ROOT, "analysis", "study_docs.py"),
                          "--check"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]


def test_a_hand_written_number_is_found_and_generated_ones_are_not():
    text = ("We find 0.0341 here.\n<!-- generated:x -->\n| 0.12 |\n<!-- /generated:x -->\n"
            "<!-- generated:few-large -->\n| 3.24 |\n<!-- /generated:few-large -->\n"
            "`tAvg=0.5` and θ = 17° are fine\n```\nrun 2.5\n```\n")
    assert markdown.hand_numbers(text) == ["We find 0.0341 here."]


def test_fill_replaces_one_block_and_refuses_a_missing_one():
    text = "a\n<!-- generated:t -->\nold\n<!-- /generated:t -->\nb"
    assert markdown.fill(text, "t", "new") == "a\n<!-- generated:t -->\nnew\n<!-- /generated:t -->\nb"
    with pytest.raises(ValueError, match="no block"):
        markdown.fill(text, "u", "x")


def test_tables_from_synthetic_results_of_two_seeds(tmp_path):
    """The generator's tables on Bagnold layers: the mixture's row, its claims, and replica
    rows for the two seeds of one scene."""
    import numpy as np

    from lib.run import h5schema, summary
    from tests.test_analysis import bagnold_run
    from tests.test_results import _start
    for seed in (1, 2):
        for key in ((1.0, 0.0), (4.0, 0.5)):
            run, _ = bagnold_run(17, sr=key[1], dr=key[0], seed=seed)
            run.attrs.update(seed=seed, graded=1 if key[1] else 0, wall_time=600.0,
                             t_reached=900.0, t_steady=300.0)
            run.final = _start(np.random.default_rng(seed))
            run.summary = dict(summary.flow_summary(run), error_model=summary.ERROR_MODEL)
            h5schema.write_run(tmp_path / f"r-{key[0]:g}-{key[1]:g}-{seed}.h5", run)
    gen = study_docs.blocks([str(tmp_path)])
    table = gen[(study_docs.STUDY, "mixtures")]
    assert "| 4 | 0.5 | graded | steady | 300 / 900 |" in table
    assert "| 8 | 0.75 | – | not yet run |" in table
    assert "1 of the paper's 15 mixtures and the quasi-monodisperse layer" in table
    claims = gen[(study_docs.STUDY, "claims")]
    assert "(i) three layers" in claims and "| confirmed" in claims.split("(ii)")[0].split("(i)")[1]
    rep = gen[(study_docs.BENCHMARK, "replicas")]
    assert "| Dr 4 Sr 0.5 17° | I_D | 2 |" in rep and "| mono 17° | vx_mean | 2 |" in rep
    diag = gen[(study_docs.BENCHMARK, "replica-diagnostics")]
    assert "| Dr 4 Sr 0.5 17° | 2 |" in diag
    # a random start of the mixture (seed 1): claim (ix) compares it with the graded one, and
    # it is neither the mixture's row nor one of its replicas
    run, _ = bagnold_run(17, sr=0.5, dr=4.0, seed=1)
    run.attrs.update(seed=1, graded=0, wall_time=60.0, t_reached=900.0, t_steady=300.0)
    h5schema.write_run(tmp_path / "r-random.h5", run)
    gen = study_docs.blocks([str(tmp_path)])
    ix = [ln for ln in gen[(study_docs.STUDY, "claims")].splitlines() if ln.startswith("| (ix)")][0]
    assert "Dr 4 Sr 0.5 random: +0.0σ, +0.0σ" in ix and ix.endswith("| confirmed |")
    assert "| 4 | 0.5 | graded | steady | 300 / 900 |" in gen[(study_docs.STUDY, "mixtures")]


def test_a_continuation_takes_the_row_of_a_run_not_steady_and_a_longer_cell_is_compared(
        tmp_path):
    """Dr 3 Sr 1/4: its run not steady, its continuation at 17 deg (init=, init_theta) is the
    mixture's row and a profile run in the cost; a run in L = 100 (campaigns/cell.table) is set
    beside the mixture's L = 50 run in the cell block, not mixed into its row."""
    import numpy as np

    from lib.run import h5schema, summary
    from tests.test_analysis import bagnold_run
    from tests.test_results import _start

    def write(path, **attrs):
        run, _ = bagnold_run(17, sr=0.25, dr=3.0, seed=1)
        run.attrs.update(dict(seed=1, graded=1, wall_time=600.0, t_reached=2000.0,
                              t_steady=300.0), **attrs)
        run.final = _start(np.random.default_rng(1))
        run.summary = dict(summary.flow_summary(run), error_model=summary.ERROR_MODEL)
        path.parent.mkdir(exist_ok=True)
        h5schema.write_run(path, run)

    write(tmp_path / "p" / "first.h5", steady="not steady", t_steady=float("nan"))
    gen = study_docs.blocks([str(tmp_path / "p")], cell=str(tmp_path / "none"))
    assert "| 3 | 0.25 | graded | not steady | – / 2000 |" in gen[(study_docs.STUDY, "mixtures")]
    assert gen[(study_docs.STUDY, "cell")] == "No run in a longer cell yet."
    assert "| Dr 3 Sr 0.25 seed 1 at 17° (graded, 2000 t0) | 10 |" in gen[
        (study_docs.STUDY, "unsteady")]
    write(tmp_path / "p" / "cont.h5", graded=0, init="first.h5", init_theta=17.0,
          t_reached=700.0, wall_time=300.0)
    write(tmp_path / "c" / "long.h5", L=100.0, wall_time=1200.0)
    gen = study_docs.blocks([str(tmp_path / "p")], cell=str(tmp_path / "c"))
    assert "| 3 | 0.25 | continued | steady | 300 / 700 |" in gen[(study_docs.STUDY, "mixtures")]
    first, = [ln for ln in gen[(study_docs.STUDY, "unsteady")].splitlines() if "Dr 3" in ln]
    then = summary.of(h5schema.read_run(tmp_path / "p" / "cont.h5"))   # what the row reports
    assert first.endswith(f"| steady, 300 / 700, {markdown.pm(then['I_D'], then['I_D_err'])} |")
    cost = gen[(study_docs.STUDY, "cost")]
    assert "| profiles: each scene's campaign run | 2 | 0.25 |" in cost
    assert "| cell length: the mixtures with fewest large grains in L = 100 | 1 | 0.33 |" in cost
    cell = gen[(study_docs.STUDY, "cell")].splitlines()
    assert len(cell) == 4 and cell[2].startswith("| Dr 3 Sr 0.25 | 50 |")
    assert cell[3].startswith("| Dr 3 Sr 0.25 | 100 |") and cell[3].endswith(
        "| +0.0σ, +0.0σ, +0.0σ |")
    data = gen[(study_docs.STUDY, "data")]
    assert "p`: 2 result files" in data and "c`: 1 result files" in data
    # a law run at 19 deg and its continuation there (lib.study.frictionmethods.continuation): both
    # law runs, not profiles; the paper's parts against the target, in work
    write(tmp_path / "p" / "law.h5", theta=19.0, init="cont.h5", init_theta=17.0,
          t_reached=1500.0, steady="not steady")
    write(tmp_path / "p" / "law-continued.h5", theta=19.0, init="law.h5", init_theta=19.0,
          deposit_theta=17.0, t_reached=1300.0)
    gen = study_docs.blocks([str(tmp_path / "p")], cell=str(tmp_path / "none"))
    cost = gen[(study_docs.STUDY, "cost")]
    assert "| friction laws: method c steady runs from a 17° state | 2 | 0.33 |" in cost
    assert "| profiles: each scene's campaign run | 2 | 0.25 |" in cost
    from lib.physics import params
    from lib.study import cost as cost_model
    one = cost_model.job_cost(params.defaults(dict(Dr=3.0, Sr=0.25, tEnd=1.0)))[2]
    work = one * (2000 + 700 + 1500 + 1300) / 3600
    assert (f"(the parts *profiles* and *friction laws*: 4 results) cost 0.58 core-hours of "
            f"wall time, {work:.2f} core-hours of work") in cost
    assert f"{work / study_tables.PAPER_TARGET_CORE_HOURS:.1f} times the budget of" in cost
    # a run in the longer cell not steady by its cap is listed with the others, its L said
    write(tmp_path / "c2" / "slow.h5", L=100.0, steady="not steady", t_steady=float("nan"))
    gen = study_docs.blocks([str(tmp_path / "p")], cell=str(tmp_path / "c2"))
    assert "Dr 3 Sr 0.25 seed 1 at 17° (graded, L = 100, 2000 t0) | 10 |" in gen[
        (study_docs.STUDY, "unsteady")]
    # a law point averaged longer (lib.study.frictionmethods.extension) is the laws' work, its own part
    write(tmp_path / "p" / "law-extended.h5", theta=19.0, init="law-continued.h5",
          init_theta=19.0, deposit_theta=17.0, detectSteady=0, t_reached=400.0, wall_time=360.0)
    gen = study_docs.blocks([str(tmp_path / "p")], cell=str(tmp_path / "none"))
    cost = gen[(study_docs.STUDY, "cost")]
    assert ("| friction laws: to the targets, runs below the start and extensions "
            "(campaigns/friction --to-targets) | 1 | 0.10 |") in cost
    assert "| friction laws: method c steady runs from a 17° state | 2 | 0.33 |" in cost
    assert "(the parts *profiles* and *friction laws*: 5 results)" in cost
    ext = gen[(study_docs.STUDY, "extensions")].splitlines()
    assert ext[2].startswith("| Dr 3 Sr 0.25 | 19 | ") and ext[2].endswith(" | +0.0 |")
    assert ext[-2] == "| I_D | 1 | 0.00 | 5.02 | – |" and ext[-1].startswith("| mu_star | 1 | ")
    assert "| 3 | 0.25 | continued | steady | 300 / 700 |" in gen[(study_docs.STUDY, "mixtures")]


def test_the_error_model_in_force_is_the_one_the_committed_replicas_give():
    from lib.physics import errors
    from lib.study import replicas
    runs = study_docs.load(study_docs.DEFAULT_RESULTS)
    assert replicas.calibrate(replica_tables.replica_scenes(runs)) == errors.FLOOR


def test_the_campaign_friction_method_is_the_one_the_committed_comparison_chooses():
    """lib.study.frictionmethods.CAMPAIGN must be the method the committed comparison chooses (once
    some mixture has all three measured), as errors.FLOOR must be what the replicas give."""
    import glob
    from analysis import friction_law
    from lib.study import frictionmethods
    d = study_docs.DEFAULT_RESULTS[0]
    files = sorted(glob.glob(os.path.join(d, "*.h5")) + glob.glob(os.path.join(d, "ramps", "*.h5")))
    costs = {}
    pts = friction_law.load_points(files, costs=costs)
    best, why = frictionmethods.choose(method_tables.method_rows(pts, friction_law.fit_groups(pts), costs))
    assert best in (None, frictionmethods.CAMPAIGN), why


def test_claim_viii_from_the_campaign_method_laws():
    law = lambda dr, sr, phi, b: dict(kind="c", Dr=dr, Sr=sr, phi=phi, phi_err=0.003, b=b,  # noqa: E731
                                      b_err=0.05)
    fits = [law(1.0, 0.0, 0.26, 1.1), law(2.0, 0.25, 0.261, 1.09), law(2.0, 0.75, 0.28, 0.9),
            law(8.0, 0.25, 0.29, 0.8), law(8.0, 0.75, 0.30, 0.5), dict(law(4.0, 0.5, 0.5, 9.0), kind="a")]
    text = study_tables.claims_table({}, fits)
    viii = [ln for ln in text.splitlines() if ln.startswith("| (viii)")]
    assert "partly: fails for Dr 2 Sr 0.25" in viii[0]        # the only law like the mono one
    assert "Dr 4" not in viii[0]                              # not the campaign's method
    assert viii[1].endswith("| confirmed |") and "4 mixtures" in viii[1]


def test_laws_table_says_which_law_misses_the_targets_and_the_work_that_would_meet_them():
    from tests.test_reports import law_missing_b
    pts, fits, costs, left = law_missing_b()                 # left: its extensions, core-s
    table = method_tables.laws_table(pts, fits, costs, left).splitlines()
    assert len(table) == 5                                   # the campaign's method only
    assert table[2] == ("| Dr 4 Sr 0.75 | 3 | 17, 19, 21 | 0.2700 ± 0.0040 | 0.90 ± 0.16 | 1.00 "
                        "| b no | 10 | 3, 60 |")
    assert table[4] == ("1 of 1 laws miss the targets; the jobs that would bring them there not "
                        "run yet: 3, at most 1.0 core-hours at the unloaded rate "
                        "(`campaigns/friction --table campaigns/paper.table --to-targets`; a "
                        "law's extensions are known once its run below has ended).")
    table = method_tables.laws_table(pts, fits, costs, {(4.0, 0.75): []}).splitlines()
    assert table[2].endswith("| b no | 10 | none (all run) |")
    assert table[4].startswith("1 of 1 laws miss the targets, with nothing left to run in the "
                               "plan") and table[4].endswith(': "none (all run)".')
    fits[0].update(b_err=0.05)                               # a law that meets them
    table = method_tables.laws_table(pts, fits, costs, left).splitlines()
    assert table[2].endswith("| yes | 10 | – |") and table[4].startswith("0 of 1 laws miss")
