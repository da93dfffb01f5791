"""A law's plan to its targets from a results folder (lib.study.laws): the extension designs
against the uniform rule, and the committed extensions recognised."""
import dataclasses

import numpy as np

from lib.campaigns import batch
from lib.run import h5schema
from lib.study import catalogue, frictionmethods as fm, laws
from tests.test_analysis import bagnold_run

STEM = "chute-Dr2-Sr0.25-theta{:g}-H30-seed1-graded1"


def write(folder, theta, seed, **attrs):
    """A steady Dr 2 Sr 1/4 point at ``theta`` averaged 400 t0, mu* scattered by 30 % a block."""
    run, _ = bagnold_run(theta, 0.25, 2.0, n_blocks=4, seed=seed, tau_noise=0.3)
    path = folder / (STEM.format(theta) + attrs.pop("suffix", "") + ".h5")
    h5schema.write_run(path, dataclasses.replace(run, attrs=dict(
        run.attrs, graded=1, t_reached=600.0, t_avg_from=200.0, **attrs)), overwrite=True)
    return path


def test_a_short_law_gets_a_design_no_dearer_than_the_uniform_rule_and_its_committed_one(
        tmp_path):
    src = write(tmp_path, 17.0, 0)
    for k, theta in enumerate((19.0, 21.0)):
        write(tmp_path, theta, k + 1, init=str(src), init_theta=17.0)
    # no run below yet: its extensions are not known
    assert laws.extension_designs(catalogue.read(str(tmp_path)), batch.result_name) == []
    write(tmp_path, 16.0, 9, init=str(src), init_theta=17.0, role="below")
    d, = laws.extension_designs(catalogue.read(str(tmp_path)), batch.result_name)
    assert sorted(d["thetas"].tolist()) == [16.0, 17.0, 19.0, 21.0]
    assert np.all(d["t_avg"] == 400.0) and np.all(d["committed"] == 0.0)
    assert np.all((d["optimal"] == 0) | (d["optimal"] >= 400.0))
    assert d["optimal"] @ d["cost"] <= d["uniform"] @ d["cost"]
    assert np.all(d["uniform"] >= 400.0)
    # one committed extension: recognised by its name, whatever its length
    i = int(np.argmax(d["optimal"]))
    theta = d["thetas"][i]
    point = tmp_path / (STEM.format(theta) + ".h5")
    write(tmp_path, theta, 30, suffix=fm.EXTEND_SUFFIX, init=str(point), init_theta=theta,
          detectSteady=0, tEnd=1234.0, role="extension")
    d2, = laws.extension_designs(catalogue.read(str(tmp_path)), batch.result_name)
    assert d2["committed"][i] == 1234.0 and d2["optimal"].tolist() == d["optimal"].tolist()
