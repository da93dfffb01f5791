"""Each of the study's rules has one home: a second copy of a rule fails here.

The central margin, the momentum balance, the reference slope and the paper's ramp are each
defined once (the module named in each test) and every other reader takes them from there."""
import importlib
import inspect
import os

import numpy as np
import pytest

from lib.physics import rheology

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LAYERS = ("physics", "run", "study")


def lib_functions():
    """(qualified name, function) of every function and method defined in lib's physics, run
    and study layers."""
    out = []
    for layer in LAYERS:
        for name in sorted(os.listdir(os.path.join(ROOT, "lib", layer))):
            if not name.endswith(".py") or name == "__init__.py":
                continue
            mod = importlib.import_module(f"lib.{layer}.{name[:-3]}")
            for qual, obj in vars(mod).items():
                if inspect.isfunction(obj) and obj.__module__ == mod.__name__:
                    out.append((f"{mod.__name__}.{qual}", obj))
                elif inspect.isclass(obj) and obj.__module__ == mod.__name__:
                    out += [(f"{mod.__name__}.{qual}.{m}", f) for m, f in vars(obj).items()
                            if inspect.isfunction(f)]
    return out


def test_every_central_margin_default_is_the_constant():
    """A ``margin`` default is rheology.CENTRAL_MARGIN itself, not another 5.0."""
    found = []
    for qual, fn in lib_functions():
        p = inspect.signature(fn).parameters.get("margin")
        if p is not None and p.default is not inspect.Parameter.empty:
            assert p.default is rheology.CENTRAL_MARGIN, f"{qual}: margin={p.default!r}"
            found.append(qual)
    assert rheology.CENTRAL_MARGIN == 5.0
    assert len(found) >= 10 and "lib.physics.rheology.central_part" in found


def _is_python(path):
    if path.endswith(".py"):
        return True
    with open(path, "rb") as f:
        first = f.readline()
    return first.startswith(b"#!") and b"python" in first


def sources(*folders):
    """(path relative to the root, text) of every Python file under ``folders`` (the
    campaign commands included: scripts without a suffix), committed results left out."""
    out = []
    for folder in folders:
        for dirpath, dirs, names in os.walk(os.path.join(ROOT, folder)):
            dirs[:] = [d for d in dirs if d not in ("results", "__pycache__")]
            paths = [os.path.join(dirpath, n) for n in sorted(names)]
            out += [(os.path.relpath(p, ROOT), open(p).read()) for p in paths if _is_python(p)]
    return out


def test_no_margin_is_written_as_a_number():
    """Within rheology.py a literal 5.0 would be the constant's own object (one module, one
    constant pool), so the source is read too."""
    import re
    bad = [p for p, text in sources("lib", "analysis", "campaigns", "yade_scripts")
           if re.search(r"\bmargin\s*=\s*5(\.0*)?\b", text)]
    assert bad == []


def test_claim_iv_is_the_momentum_balance():
    """claims.weight_balance reads eq. (3) from rheology.momentum_balance over balance_bins."""
    import dataclasses
    from lib.physics import claims
    from tests.test_analysis import bagnold_run
    run, _ = bagnold_run(20)
    pr = dataclasses.replace(run.profiles, sigma=run.profiles.sigma * 0.9)
    bal = rheology.momentum_balance(pr, 20, rheology.balance_bins(pr))
    assert claims.weight_balance(pr, 20) == (bal.rel_max, bal.mu, bal.tan_theta)
    assert bal.rel_max == pytest.approx(0.1, abs=0.01)


def test_check_run_prints_the_balance_and_the_summary_every_reader_sees(tmp_path, capsys):
    """analysis/check_run.py has no balance or flow point of its own: it prints
    rheology.momentum_balance and lib.run.summary.of (the error model applied)."""
    from analysis import check_run
    from lib.run import h5schema, summary
    from tests.test_analysis import bagnold_run
    run, _ = bagnold_run(20)
    run.attrs.update(wall_time=1.0, steps=1, particle_steps_per_s=1.0)
    h5schema.write_run(tmp_path / "r.h5", run)
    assert check_run.main([str(tmp_path / "r.h5")]) in (None, 0)
    out = capsys.readouterr().out
    s = summary.of(h5schema.read_run(tmp_path / "r.h5"))
    assert f"<I_D>={s['I_D']:.4f} +- {s['I_D_err']:.4f}" in out
    bal = rheology.momentum_balance(run.profiles, 20, rheology.balance_bins(run.profiles))
    assert f"sum tau / sum P over the bulk = {bal.mu:.4f} +- {bal.mu_err:.4f}" in out
    text = open(os.path.join(ROOT, "analysis", "check_run.py")).read()
    assert "flow_point(" not in text and "weight_balance(" not in text


def test_no_reader_divides_by_the_weight_itself():
    """P / P_w - 1 and its block errors are rheology.momentum_balance's (rel, rel_err): the
    consistent fields' balance table (lib.reports.consistent.balance) reads them too."""
    import re
    from lib.reports import consistent
    from tests.test_analysis import bagnold_run
    bad = [p for p, text in sources("lib", "analysis", "campaigns")
           if not p.endswith(os.path.join("physics", "rheology.py"))
           and re.search(r"/\s*p_?w\b", text)]
    assert bad == []
    pr = bagnold_run(20)[0].profiles
    bal = rheology.momentum_balance(pr, 20, rheology.balance_bins(pr))
    dev, err, z, _ = consistent.balance(pr, 20)
    assert dev == bal.rel_max and err == pytest.approx(np.median(bal.rel_err))


def test_the_reference_slope_is_params_theta0():
    """17 deg is written once, lib.physics.params.THETA0: theta's default, the docs' slope,
    the figures' and the consistent claims' defaults, and slurm's final step take it."""
    import re
    from analysis import locality_tables, study_docs
    from lib.physics import params
    from lib.study import frictionmethods
    assert params.THETA0 == 17.0 and params.defaults()["theta"] == params.THETA0
    assert study_docs.THETA is params.THETA0
    assert inspect.signature(locality_tables.claims_rows).parameters["theta"].default is params.THETA0
    assert not hasattr(frictionmethods, "THETA0")           # no alias: one name
    bad = [(p, m.group(0)) for p, text in sources("lib", "analysis", "campaigns", "yade_scripts")
           for m in re.finditer(r"(default=|THETA0?\s*=\s*|\"theta\",\s*)17(\.0)?\b", text)
           if not p.endswith(os.path.join("physics", "params.py"))]
    assert bad == []


def test_the_ramp_is_defined_once_in_params():
    """The study's ramp (0.001 deg/t0 up to 23 deg, 20 t0 windows) is RAMP_SPEC's defaults,
    lib.physics.params.RAMP_RATE and RAMP_TO: friction method a and the commands that plan
    ramps take it from there, none writes it as a number."""
    import re
    from lib.physics import params
    from lib.study import frictionmethods
    d = params.ramp_defaults()
    assert d["rate"] is params.RAMP_RATE == 0.001 and d["thetaEnd"] is params.RAMP_TO == 23.0
    assert frictionmethods.RATE_SLOW is params.RAMP_RATE
    pattern = re.compile(r"--(ramp-)?(rate|to|window)\",\s*type=float,\s*default=\d")
    bad = [(p, m.group(0)) for p, text in sources("lib", "analysis", "campaigns", "yade_scripts")
           for m in pattern.finditer(text)]
    assert bad == []
    text = open(os.path.join(ROOT, "campaigns", "ramps")).read()
    assert "default=params.RAMP_RATE" in text and "default=params.RAMP_TO" in text


def test_the_product_never_speaks_of_its_development():
    """No 'issue' or 'session' in code, docs, tables or generated text: docs/history (the
    notebook), the tests and the committed results aside. A resumed run's stretch of wall time
    is 'since its last start'; the ``wall_session`` names stay (checkpoints store them)."""
    import re
    word = re.compile(r"\b(issue|session)s?\b", re.IGNORECASE)
    skip = {os.path.join("docs", "history"), "tests", os.path.join("campaigns", "results"),
            ".git", "__pycache__", ".pytest_cache"}
    found = []
    for dirpath, dirs, names in os.walk(ROOT):
        rel = os.path.relpath(dirpath, ROOT)
        dirs[:] = [d for d in dirs if os.path.normpath(os.path.join(rel, d)) not in skip
                   and d not in skip]
        for n in names:
            path = os.path.join(dirpath, n)
            try:
                text = open(path, encoding="utf-8").read()
            except (UnicodeDecodeError, OSError):
                continue                                   # figures, HDF5: no prose
            found += [f"{os.path.relpath(path, ROOT)}: {m.group(0)}" for m in word.finditer(text)]
    assert found == []
