"""The theta ramps of a campaign folder: which steady runs a ramp starts from, which ramps are
done or to run again, and running them a few at a time (campaigns/ramps; its module docstring
says why).

Slopes in deg, ramp rates in deg per t0, windows in t0.
"""
from __future__ import annotations

import glob
import os
import subprocess
import sys
import time

from lib.campaigns import driver
from lib.run import h5schema
from lib.study import catalogue, frictionmethods, results

__all__ = ["ramp_sources", "ramp_plan", "ramp_command", "run_ramps", "drive"]


def ramp_sources(directory, theta, only=None):
    """The chute results of ``directory`` a ramp starts from, in name order: complete steady
    runs at ``theta`` (deg) with a final configuration (their /final arrays or a schema-1
    result's .final.yade.gz scene); ``only`` (a file name) keeps that one alone."""
    out = []
    for src in sorted(glob.glob(os.path.join(directory, "*.h5"))):
        if os.path.basename(src).startswith("summary"):
            continue
        if only and os.path.basename(src) != os.path.basename(only):
            continue
        if results.kind_of(src) != "run":
            continue
        run = h5schema.read_run(src)
        if (catalogue.why_unusable(run.attrs) or abs(run.attrs["theta"] - theta) > 1e-6
                or (run.final is None and not os.path.exists(h5schema.final_scene(src)))):
            continue
        out.append(src)
    return out


def ramp_plan(sources, out_dir, rate, theta_end, status=None):
    """(to run [(source, result path)], done [result paths], to set aside [result paths]) of
    the ramps from ``sources`` at ``rate`` (deg/t0) to ``theta_end`` (deg) in ``out_dir``: a
    complete ramp result is done, any other is set aside and its ramp runs again.
    ``status(path)``: a ramp result's status attribute."""
    if status is None:
        def status(path):
            return h5schema.read_ramp(path)[0]["status"]
    todo, done, aside = [], [], []
    for src in sources:
        out = os.path.join(out_dir, frictionmethods.ramp_name(src, rate, theta_end))
        if os.path.exists(out):
            if status(out) == "complete":
                done.append(out)
                continue
            aside.append(out)
        todo.append((src, out))
    return todo, done, aside


def ramp_command(src, out, rate, theta_end, window):
    """yade_scripts/ramp.py from ``src`` to ``out`` through tools/yade (listeners on loopback),
    single-threaded."""
    return [os.path.join(driver.ROOT, "tools", "yade"), "-n", "-j", "1", "-x",
            os.path.join(driver.ROOT, "yade_scripts", "ramp.py"), f"source={src}",
            f"rate={rate}", f"thetaEnd={theta_end}", f"window={window}", f"out={out}"]


def run_ramps(todo, slots, rate, theta_end, window, poll=2.0):
    """Run the ramps ``todo`` [(source, result path)] ``slots`` at a time, each logging next to
    its result; the failed ones' result paths (a ramp failed if ramp.py exited non-zero or
    wrote no result)."""
    todo, running, failed = list(todo), [], []
    while todo or running:
        while todo and len(running) < slots:
            src, out = todo.pop(0)
            log = open(out[:-3] + ".log", "w")
            print("start " + out, flush=True)
            running.append((subprocess.Popen(ramp_command(src, out, rate, theta_end, window),
                                             stdout=log, stderr=subprocess.STDOUT), out))
        time.sleep(poll)
        for proc, out in list(running):
            if proc.poll() is not None:
                running.remove((proc, out))
                ok = proc.returncode == 0 and os.path.exists(out)
                print(("done  " if ok else "FAILED ") + out, flush=True)
                if not ok:
                    failed.append(out)
    return failed


def drive(directory, *, rate, theta_end, window, theta, jobs=2, only=None):
    """campaigns/ramps (its docstring): the ramps of ``directory`` at ``theta`` (deg) to
    ``theta_end`` (deg) at ``rate`` (deg/t0), averaged over ``window`` (t0), ``jobs`` at once,
    results in DIR/ramps/. Exit status 1 if a ramp failed, else 0."""
    out_dir = os.path.join(directory, "ramps")
    os.makedirs(out_dir, exist_ok=True)
    todo, done, aside = ramp_plan(ramp_sources(directory, theta, only), out_dir, rate,
                                  theta_end)
    for out in done:
        print(f"skip {out} (complete)")
    for out in aside:
        os.replace(out, out[:-3] + f".failed-{time.strftime('%Y%m%dT%H%M%S')}.h5")
    failed = run_ramps(todo, jobs, rate, theta_end, window)
    if failed:
        print(f"{len(failed)} ramps failed (logs next to them): {failed}", file=sys.stderr)
        return driver.FAILED
    return driver.DONE
