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


def test_the_committed_paper_folder_reads_into_every_role():
    cat = catalogue.read(PAPER)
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
