"""The docs say what the code does: the generated reference is current, the README is a short
entry point whose links resolve, and CI runs the command the README gives."""
import os
import re
import subprocess
import types

from tests.conftest import ROOT
from tools import reference


def read(*path):
    return open(os.path.join(ROOT, *path)).read()


def test_reference_is_the_generators_output():
    assert read("docs", "reference.md") == reference.render(), \
        "docs/reference.md is stale: run `python3 tools/reference.py --write`"


def test_reference_picks_up_every_schema_table():
    # a table added to lib/run/h5schema.py (say /summary) appears without touching the generator
    fake = types.SimpleNamespace(SCHEMA_VERSION=9, DATASETS={"profiles/y": ("n", "d_s", "bins")},
                                 SUMMARY_DATASETS={"summary/I_D": ("", "1", "<I_D> (eq. 6)")},
                                 FINAL={"final/pos": ("N,2", "d_s", "grain centres")},
                                 ATTRS={"t_new": ("t0", "a new attribute")})
    text = reference.render(fake)
    for line in ("| `/summary/I_D` | scalar | 1 | <I_D> (eq. 6) |", "| `/final/pos` | N,2 | d_s |",
                 "| `t_new` | t0 | a new attribute |", "(`h5schema.SUMMARY_DATASETS`)"):
        assert line in text
    names = [n for n, _ in reference.schema_tables()]
    assert {"DATASETS", "DERIVED", "RAMP_DATASETS"} <= set(names)


def test_readme_is_short_and_starts_with_the_two_commands():
    lines = read("README.md").splitlines()
    assert len(lines) <= 150
    top = "\n".join(lines[:25])
    assert "./run_main" in top and "./run_tests" in top


def test_the_main_job_refuses_a_bad_parameter_in_one_line_before_any_work(tmp_path):
    # the README's first command: its parameters are read by lib before YADE starts
    r = subprocess.run([os.path.join(ROOT, "run_main"), "Dr=0", f"out={tmp_path}/x.h5"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode != 0
    assert r.stderr.strip().splitlines()[-1] == (
        "run_main: refused: Dr=0.0 is outside [1, 10] (size ratio d_l/d_s)")
    assert not os.listdir(tmp_path)


def test_readme_holds_no_results():
    # results live in docs/study.md (generated) and docs/benchmark.md: no measured value with an
    # error bar is copied by hand into the README
    text = read("README.md")
    assert not re.search(r"±|\+-|\+/-", text)
    assert "docs/study.md" in text and "docs/benchmark.md" in text


#: the hand-written entry points; docs/study.md is generated and checked by test_study_docs
DOCS = ["README.md", "docs/method.md", "docs/reference.md", "docs/benchmark.md",
        "docs/benchmark/stress.md", "docs/benchmark/dtlong.md"]
#: top-level folders whose files a doc may name in backticks (`docs/...`, `benchmarks/...`)
FOLDERS = ("docs/", "lib/", "analysis/", "campaigns/", "benchmarks/", "yade_scripts/", "tools/",
           "tests/")


def test_every_link_and_named_file_of_the_docs_exists():
    missing = []
    for doc in DOCS:
        text = read(doc)
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text):
            if "://" in target or target.endswith("cluster.md"):   # docs/cluster.md: SLURM branch
                continue
            if not os.path.exists(os.path.join(ROOT, os.path.dirname(doc), target)):
                missing.append(f"{doc} -> {target}")
        for name in re.findall(r"`((?:%s)[^`\s*<>?]+)`" % "|".join(FOLDERS), text):
            name = name.rstrip(".,:;")
            if name.endswith("cluster.md") or name.startswith("campaigns/results/"):
                continue                     # results are data a campaign brings (campaigns/keep)
            if not os.path.exists(os.path.join(ROOT, name)):
                missing.append(f"{doc} names {name}")
    assert not missing


def test_ci_runs_the_readme_test_command():
    ci = read(".ci", "run")
    assert "./run_tests" in ci and "./run_tests" in read("README.md")


def test_every_script_compiles():
    for folder in ("lib", "yade_scripts", "analysis", "tools", "tests", "benchmarks"):
        for base, _, names in os.walk(os.path.join(ROOT, folder)):
            for name in names:
                if name.endswith(".py"):
                    subprocess.run(["/usr/bin/python3", "-m", "py_compile",
                                    os.path.join(base, name)], check=True)
    # the extension-less Python executables of campaigns/ too (shell ones are left to sh -n)
    campaigns = os.path.join(ROOT, "campaigns")
    for name in sorted(os.listdir(campaigns)):
        path = os.path.join(campaigns, name)
        if not os.path.isfile(path) or "." in name:
            continue
        first = open(path).readline()
        cmd = (["/usr/bin/python3", "-m", "py_compile", path] if "python" in first
               else ["sh", "-n", path])
        assert subprocess.run(cmd).returncode == 0, name
