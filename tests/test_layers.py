"""lib/ is a package of layers, each importing only the ones below it:
physics < run < study < campaigns < reports (lib/__init__.py says what each holds)."""
import ast
import importlib
import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LIB = os.path.join(ROOT, "lib")
LAYERS = ("physics", "run", "study", "campaigns", "reports")


def modules():
    """(layer, dotted name, path) of every module under lib/."""
    out = []
    for layer in LAYERS:
        for name in sorted(os.listdir(os.path.join(LIB, layer))):
            if name.endswith(".py"):
                mod = f"lib.{layer}" + ("" if name == "__init__.py" else f".{name[:-3]}")
                out.append((layer, mod, os.path.join(LIB, layer, name)))
    return out


def lib_imports(path, package):
    """Dotted lib names that the module at ``path`` (in ``package``) imports, function-local
    imports included."""
    found = set()
    for node in ast.walk(ast.parse(open(path).read())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                found.add(f"{base}.{node.module}" if node.module else base)
            elif node.module and node.module.split(".")[0] == "lib":
                found.add(node.module)
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == "lib"}
    return found


def test_lib_holds_only_layers():
    """No module is left at lib/'s top: each lives in the layer of what it knows."""
    loose = [n for n in os.listdir(LIB) if n.endswith(".py") and n != "__init__.py"]
    assert loose == []
    assert {d for d in os.listdir(LIB) if os.path.isdir(os.path.join(LIB, d))
            and not d.startswith("__")} == set(LAYERS)


@pytest.mark.parametrize("layer,mod,path", modules(), ids=[m for _, m, _ in modules()])
def test_no_import_runs_back_up(layer, mod, path):
    importlib.import_module(mod)
    package = mod if path.endswith("__init__.py") else mod.rsplit(".", 1)[0]
    above = {f"lib.{up}" for up in LAYERS[LAYERS.index(layer) + 1:]}
    bad = sorted(i for i in lib_imports(path, package)
                 if i == "lib" or any(i == a or i.startswith(a + ".") for a in above))
    assert bad == [], f"{mod} ({layer}) imports from above or from lib itself: {bad}"


def test_the_check_itself_fails_on_an_upward_import(tmp_path):
    p = tmp_path / "m.py"
    p.write_text("from lib.campaigns import batch\ndef f():\n    from ..study import results\n")
    assert lib_imports(str(p), "lib.run") == {"lib.campaigns", "lib.study"}


def _campaign_scripts():
    d = os.path.join(ROOT, "campaigns")
    return sorted(n for n in os.listdir(d) if os.path.isfile(os.path.join(d, n))
                  and open(os.path.join(d, n), errors="replace").readline().startswith("#!")
                  and "python" in open(os.path.join(d, n), errors="replace").readline())


@pytest.mark.parametrize("name", _campaign_scripts())
def test_campaign_scripts_use_lib_only(name):
    """Imports go one way: the campaign command lines use lib, never analysis/ (the reports)."""
    found = set()
    for node in ast.walk(ast.parse(open(os.path.join(ROOT, "campaigns", name)).read())):
        if isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module.split(".")[0])
        elif isinstance(node, ast.Import):
            found |= {a.name.split(".")[0] for a in node.names}
    assert "analysis" not in found, f"campaigns/{name} imports analysis/"
