import pytest

from lib.physics import params
from lib.physics.params import ParamError


def test_defaults_are_valid():
    p = params.validate(params.defaults())
    assert set(p) == {s.name for s in params.SPEC}


@pytest.mark.parametrize("name, value, words", [
    ("theta", 60, ["theta=60", "(0, 45)", "deg"]),
    ("Sr", 1.0, ["Sr=1.0", "[0, 1)"]),
    ("Dr", 0.5, ["Dr=0.5", "[1, 10]"]),
    ("e", 0.0, ["e=0.0", "(0, 1)"]),
    ("dtFrac", 0.5, ["dtFrac=0.5", "[0.001, 0.3]"]),
    ("seed", 1.5, ["seed=1.5", "integer"]),
    ("kn", float("nan"), ["kn", "finite"]),
])
def test_out_of_range_names_parameter_range_and_value(name, value, words):
    with pytest.raises(ParamError) as err:
        params.validate(params.defaults({name: value}))
    for w in words:
        assert w in str(err.value)


def test_unknown_name_is_refused_with_known_names():
    with pytest.raises(ParamError, match="unknown parameter.*thetta.*known: Dr"):
        params.validate(params.defaults({"thetta": 3}))


def test_cross_checks():
    with pytest.raises(ParamError, match="tAvg"):
        params.validate(params.defaults({"tAvg": 500, "tEnd": 100, "detectSteady": 0}))
    with pytest.raises(ParamError, match="nBlocks"):
        params.validate(params.defaults({"tAvg": 2, "sampleEvery": 0.5}))
    with pytest.raises(ParamError, match="detectSteady=1 needs tEnd"):
        params.validate(params.defaults({"tEnd": 100, "detectSteady": 1}))
    with pytest.raises(ParamError, match="L="):
        params.validate(params.defaults({"Dr": 10, "Sr": 0.5, "L": 20}))


def test_parse_cli_types():
    assert params.parse_cli(["theta=22", "seed=3", "out=a=b.h5"]) == {
        "theta": 22, "seed": 3, "out": "a=b.h5"}
    with pytest.raises(ParamError, match="NAME=VALUE"):
        params.parse_cli(["theta"])
    with pytest.raises(ParamError, match="not a number"):
        params.parse_cli(["theta=steep"])


def test_markdown_table_lists_every_parameter():
    table = params.markdown_table()
    for s in params.SPEC:
        assert f"| `{s.name}` |" in table


def test_doctests():
    import doctest
    assert doctest.testmod(params).failed == 0


def test_default_out_names_differ_for_different_runs():
    a = params.default_out(params.validate(params.defaults()))
    b = params.default_out(params.validate(params.defaults({"kn": 2e5})))
    c = params.default_out(params.validate(params.defaults({"resume": 1})))
    assert a == "runs/chute-Dr3-Sr0.5-theta17-H30-seed1.h5"
    assert b != a and "kn200000" in b
    assert c == a


def test_init_must_be_complete_and_have_the_same_grains():
    p = params.validate(params.defaults({"init": "runs/a.h5", "theta": 20, "kn": 2e4}))
    same = dict(params.defaults(), status="complete")
    params.check_init(p, same)                      # slope and contacts may differ
    with pytest.raises(params.ParamError, match="not a complete run"):
        params.check_init(p, dict(same, status="failed: blew up"))
    with pytest.raises(params.ParamError, match=r"other grains.*'Sr'"):
        params.check_init(p, dict(same, Sr=0.25))
    assert params.default_out(p) == "runs/chute-Dr3-Sr0.5-theta20-H30-seed1-kn20000-init_a.h5"


@pytest.mark.parametrize("given, start", [({}, ["graded=1"]), ({"theta": 20}, ["graded=1"]),
                                          ({"Sr": 0}, []), ({"graded": 0}, []),
                                          ({"layered": 1}, []), ({"init": "runs/a.h5"}, [])])
def test_the_main_job_starts_graded_unless_told_otherwise(given, start):
    assert params.main_job_start(given) == start
    params.validate(params.defaults(params.parse_cli(
        [f"{k}={v}" for k, v in given.items()] + start)))          # never a conflict


def test_a_parameter_given_twice_is_refused():
    with pytest.raises(ParamError, match=r"theta is given twice \(theta=20, theta=25\)"):
        params.parse_cli(["theta=20", "Dr=2", "theta=25"])
