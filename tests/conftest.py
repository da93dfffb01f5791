"""Shared helpers: the repository root on sys.path, and running YADE scripts headless."""
import os
import shutil
import subprocess
import sys
import tempfile

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)


#: yade with its listeners bound to loopback (tools/loopback/sitecustomize.py)
YADE = os.path.join(ROOT, "tools", "yade")


def _yade_command(script, args):
    if shutil.which("yade") is None:
        pytest.skip("yade is not installed")
    env = dict(os.environ, OMP_NUM_THREADS="1")
    env.pop("YADE_BATCH", None)
    return [YADE, "-n", "-j", "1", "-x", os.path.join(ROOT, script), *args], env


def run_yade(script, *args, cwd=None, timeout=900):
    """Run ``yade -n -x script args`` (single-threaded); return CompletedProcess (text)."""
    cmd, env = _yade_command(script, args)
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=cwd or ROOT,
                          env=env)


def run_yade_all(calls, timeout=900):
    """Run several ``(script, *args)`` at once, each in its own process as run_yade does: their
    CompletedProcess in order. For short runs (refusals): YADE's start, about a second of CPU,
    is most of their cost, and the machine has more than one core."""
    procs = []
    for script, *args in calls:
        cmd, env = _yade_command(script, args)
        out, err = tempfile.TemporaryFile("w+"), tempfile.TemporaryFile("w+")
        procs.append((cmd, out, err, subprocess.Popen(cmd, stdout=out, stderr=err, text=True,
                                                      cwd=ROOT, env=env)))
    done = []
    for cmd, out, err, proc in procs:
        code = proc.wait(timeout=timeout)
        out.seek(0)
        err.seek(0)
        done.append(subprocess.CompletedProcess(cmd, code, out.read(), err.read()))
        out.close()
        err.close()
    return done


#: A short steady flow: a 10 d_s quasi-monodisperse layer at 21 deg, 160 t0 (100 t0 averaged,
#: sampled every 0.025 t0). tests/test_yade_flow.py checks its momentum balance; it is also the
#: flowing start state of tests/test_yade_init.py and tests/test_yade_benchmark.py, which read it
#: only (one YADE run instead of one per module: the suite's time budget).
SHORT_FLOW = dict(Sr=0, H=10, L=20, theta=21, kn=2e4, detectSteady=0, tEnd=160, tAvg=100,
                  sampleEvery=0.025, seed=2)


@pytest.fixture(scope="session")
def short_flow(tmp_path_factory):
    """Path of the SHORT_FLOW result (run once per session; do not write to it)."""
    out = tmp_path_factory.mktemp("short_flow") / "short.h5"
    res = run_yade("yade_scripts/chute.py", *[f"{k}={v}" for k, v in SHORT_FLOW.items()],
                   f"out={out}")
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    return out
