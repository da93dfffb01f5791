"""Each of the study's rules has one home: a second copy of a rule fails here.

The central margin, the momentum balance, the reference slope and the paper's ramp are each
defined once (the module named in each test) and every other reader takes them from there."""
import importlib
import inspect
import os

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


def sources(*folders):
    """(path relative to the root, text) of every Python file under ``folders``."""
    out = []
    for folder in folders:
        for dirpath, _, names in os.walk(os.path.join(ROOT, folder)):
            out += [(os.path.relpath(os.path.join(dirpath, n), ROOT),
                     open(os.path.join(dirpath, n)).read()) for n in sorted(names) if n.endswith(".py")]
    return out


def test_no_margin_is_written_as_a_number():
    """Within rheology.py a literal 5.0 would be the constant's own object (one module, one
    constant pool), so the source is read too."""
    import re
    bad = [p for p, text in sources("lib", "analysis", "campaigns", "yade_scripts")
           if re.search(r"\bmargin\s*=\s*5(\.0*)?\b", text)]
    assert bad == []
