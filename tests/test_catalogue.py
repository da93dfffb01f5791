"""lib.study.catalogue: what each result is, read once."""
import collections
import math
import os

import pytest

from lib.physics import params
from lib.study import catalogue, cost
from tests.conftest import ROOT

PAPER = os.path.join(ROOT, "campaigns", "results", "paper")

BASE = dict(Dr=2.0, Sr=0.25, theta=17.0, seed=1, graded=1, layered=0, init="",
            status="complete", steady="steady", detectSteady=1)


@pytest.mark.parametrize("attrs,role", [
    ({}, "profile"),
    (dict(seed=2), "replica"),
    (dict(init="p.h5", init_theta=17.0, deposit_theta=17.0), "continued"),
    (dict(init="p.h5", init_theta=17.0, deposit_theta=17.0, detectSteady=0), "extension"),
    (dict(theta=19.0, init="p.h5", init_theta=17.0, deposit_theta=17.0), "law"),
    (dict(theta=16.0, init="p.h5", init_theta=17.0, deposit_theta=17.0), "below"),
    (dict(theta=19.0, init="l.h5", init_theta=19.0, deposit_theta=17.0), "law-continued"),
])
def test_the_chain_rules_give_older_results_their_role(attrs, role):
    assert catalogue.role_of(dict(BASE, **attrs)) == role


def test_a_recorded_role_wins_and_ramps_are_ramps():
    law_like = dict(BASE, theta=19.0, init="p.h5", init_theta=17.0)
    assert catalogue.role_of(dict(law_like, role="replica")) == "replica"
    assert catalogue.role_of(law_like, kind="ramp") == "ramp"


def test_a_role_outside_the_vocabulary_is_refused_before_any_work():
    assert params.validate({"role": "law"})["role"] == "law"
    with pytest.raises(params.ParamError, match="role='lawpoint' is not a role; known: profile"):
        params.validate({"role": "lawpoint"})
    assert set(catalogue.ROLES) == set(params.ROLES)
    assert "role" in params.BOOKKEEPING          # what a result is for does not change it


def test_the_committed_paper_folder_reads_into_every_role(monkeypatch):
    import h5py
    opens = collections.Counter()

    class Counting(h5py.File):
        def __init__(self, name, *args, **kw):
            opens[os.path.abspath(name)] += 1
            super().__init__(name, *args, **kw)
    monkeypatch.setattr(h5py, "File", Counting)
    cat = catalogue.read(PAPER)
    monkeypatch.undo()
    assert set(opens.values()) == {1} and len(opens) == len(cat)     # each file opened once
    roles = collections.Counter(e.role for e in cat)
    assert {"profile", "replica", "law", "below", "extension", "ramp"} <= set(roles)
    files = [n for d in (PAPER, os.path.join(PAPER, "ramps")) for n in os.listdir(d)
             if n.endswith(".h5")]
    assert len(cat) == len(files) and roles["ramp"] == len(os.listdir(os.path.join(PAPER, "ramps")))
    row = cat.profile_row((4, 0.75))
    assert row.name == "chute-Dr4-Sr0.75-theta17-H30-seed1-graded1" and row.steady
    assert row.run.summary is not None and row.mixture == (4.0, 0.75)
    assert cat.profile_row((1, 0)) is cat.profile_row((7, 0))        # the mono layer's key
    assert all(e.start for e in cat.of_role("law", "below", "extension"))
    with pytest.raises(ValueError, match="unknown role"):
        cat.of_role("lawpoint")


def test_work_is_the_cost_model_at_the_time_reached():
    a = dict(params.defaults(dict(Dr=3.0, Sr=0.25)), t_reached=700.0)
    one = cost.job_cost(params.defaults(dict(Dr=3.0, Sr=0.25, tEnd=1.0)), cost.calibrated_rate())[2]
    assert cost.work_seconds(a) == pytest.approx(700 * one, rel=1e-12)
    assert math.isnan(cost.work_seconds({"Dr": 3.0}))


def _as_written(job, start_attrs):
    """The root attributes a planned chute job's result gets (lib.run.runfiles: its validated
    parameters, with ``init_theta`` and ``deposit_theta`` of the result it starts from)."""
    from lib.campaigns import batch
    from lib.run import runfiles
    p = batch.job_params(batch.table_row(job.params))          # the row campaigns/run runs
    a = dict(p, status="complete", steady="steady")
    if p["init"]:
        a.update(init_theta=float(start_attrs["theta"]),
                 deposit_theta=runfiles.deposit_theta(start_attrs))
    return a


def test_every_planned_role_is_recorded_and_is_what_the_chain_rules_infer():
    """Each kind of job lib.study.frictionmethods plans records its role, and an older result
    of that job without the attribute would be given the same one (lib.study.catalogue.role_of)."""
    from lib.campaigns import batch
    from lib.study import frictionmethods as fm
    src = "campaigns/results/paper/chute-Dr4-Sr0.75-theta17-H30-seed1-graded1.h5"
    profile_p = params.defaults(dict(Dr=4.0, Sr=0.75, graded=1, role="profile"))
    profile = dict(profile_p, status="complete", steady="steady")
    law = fm.law_run(src, profile, 19.0, batch.result_name)
    below = fm.below(src, profile, batch.result_name)
    planned = {"law": (law, profile), "below": (below, profile)}
    law_a = _as_written(law, profile)
    planned["law-continued"] = (fm.continuation(law, "campaigns/results/paper",
                                                batch.result_name), law_a)
    planned["extension"] = (fm.extension(src, dict(profile, t_reached=900.0, t_avg_from=300.0),
                                         batch.result_name, 600.0), profile)
    planned["continued"] = (fm.continuation(fm.Job("c", "run", dict(
        {k: profile_p[k] for k in params.GRAIN_DEFINING}, theta=17.0, role="profile"), "p.h5"),
                                            "campaigns/results/paper", batch.result_name), profile)
    for role, (job, start) in planned.items():
        a = _as_written(job, start)
        assert a["role"] == role
        assert catalogue.role_of(dict(a, role="")) == role, role
    replica = dict(profile, seed=2, role="")
    assert catalogue.role_of(replica) == "replica" and catalogue.role_of(dict(profile, role="")) == "profile"


def test_a_role_column_of_a_table_is_a_parameter_of_its_rows(tmp_path):
    """A ``role`` column (a quoted word) reaches the job's parameters and its row written out
    for YADE; rows without one leave it empty, to be inferred; an unknown one is refused."""
    from lib.campaigns import batch
    t = tmp_path / "t.table"
    t.write_text("Dr Sr theta seed role\n3 0.5 17 1 'profile'\n= = = 2 'replica'\n= = = 3 *\n")
    rows = [r for _, r in batch.read_table(t)]
    got = [batch.job_params(r)["role"] for r in rows]
    assert got == ["profile", "replica", ""]
    p = batch.job_params(rows[1])
    assert batch.job_params(batch.table_row(p))["role"] == "replica"   # the row campaigns/run writes
    assert "role" not in batch.job_name(rows[1], p)                   # not in the result's name
    assert batch.job_name(rows[0], batch.job_params(rows[0])) == batch.job_name(rows[2], batch.job_params(rows[2])).replace("seed3", "seed1")
    with pytest.raises(params.ParamError, match="not a role"):
        batch.job_params(dict(rows[0], role="'lawpoint'"))


def test_replicas_and_the_paper_table_record_their_roles():
    from lib.campaigns import batch
    for table in ("replicas.table", "paper.table"):
        for _, row in batch.read_table(os.path.join(ROOT, "campaigns", table)):
            p = batch.job_params(row)
            inferred = catalogue.role_of(dict(p, role="", init_theta=p["theta"],
                                              deposit_theta=p["theta"]))
            assert p["role"] == inferred, (table, row)
