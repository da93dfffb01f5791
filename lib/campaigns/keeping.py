"""A campaign's finished results kept as data: brought into the committed results folder and
committed as soon as they are there (campaigns/keep; its module docstring says why).

Decisions: where a campaign's results are kept (:func:`destination`), what is new to bring
and to commit (:func:`to_commit`), what a commit says (:func:`commit_message`) and which files
are reported unreadable, once each (:func:`report_unreadable`). The processes: git, and YADE
for a schema-1 run's final state; :func:`drive` is the command itself, a pass or a watch.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

from lib.campaigns import driver
from lib.run import h5schema, inputs, summary
from lib.study import results

__all__ = ["TOOL", "destination", "read_final_with_yade", "untracked", "describe",
           "commit_message", "to_commit", "report_unreadable", "one_pass", "alive", "drive"]

TOOL = "campaigns/keep"


def destination(src, into=None, root=driver.ROOT):
    """The committed results folder of the campaign folder ``src``: ``into`` if given, ``src``
    itself if it is under ROOT/campaigns/results/, else campaigns/results/<name of src>."""
    results_root = os.path.join(root, "campaigns", "results")
    if into:
        return into
    if os.path.abspath(src).startswith(results_root + os.sep):
        return src
    return os.path.join(results_root, os.path.basename(os.path.abspath(src)))


def read_final_with_yade(src):
    """The final configuration of a schema-1 result, read from its scene by YADE (or None)."""
    with tempfile.TemporaryDirectory() as tmp:
        npz = os.path.join(tmp, "final.npz")
        proc = subprocess.run([os.path.join(driver.ROOT, "tools", "yade"), "-n", "-j", "1", "-x",
                               os.path.join(driver.ROOT, "yade_scripts", "final_arrays.py"), src,
                               npz], capture_output=True, text=True)
        if proc.returncode != 0 or not os.path.exists(npz):
            print(f"keep: {src}: no final configuration ({proc.stderr.strip()[-200:]})",
                  file=sys.stderr)
            return None
        return results.start_from_npz(npz)


def untracked(dest, root=driver.ROOT):
    """Absolute paths of the files under ``dest`` that git does not track (nor ignores)."""
    out = subprocess.run(["git", "-C", root, "ls-files", "--others", "--exclude-standard",
                          "--", os.path.abspath(dest)], capture_output=True, text=True).stdout
    return [os.path.join(root, p) for p in out.split()]


def describe(path):
    """A result in the words of a commit message: name, status, steadiness, <I_D> +- its error
    at the time reached (t0); a ramp by its name."""
    if results.kind_of(path) == "ramp":
        return f"{os.path.basename(path)[:-3]} (ramp)"
    run = h5schema.read_run(path)
    s = summary.of(run)
    return (f"{os.path.basename(path)[:-3]}: {run.attrs['status']}, {run.attrs['steady']}, "
            f"<I_D> = {s['I_D']:.4g} +- {s['I_D_err']:.2g} at t = {run.attrs['t_reached']:.0f}")


def commit_message(new, dest, root=driver.ROOT, describe=describe):
    """The message of the commit of the results ``new`` in ``dest``: a count and the folder,
    then one line per result (:func:`describe`)."""
    return (f"results: {len(new)} finished job(s) of {os.path.relpath(dest, root)}, kept as soon "
            f"as they ended\n\n" + "\n".join(describe(p) for p in new))


def to_commit(untracked_paths, finished_paths, bad=()):
    """The ``untracked_paths`` that are finished results (``finished_paths``) and not among the
    unreadable ones ``bad`` (absolute paths): what a pass commits."""
    finished = {os.path.abspath(p) for p in finished_paths}
    return [p for p in untracked_paths if os.path.abspath(p) in finished
            and os.path.abspath(p) not in bad]


#: each file's verdict, read again only once it changed (lib.study.results.unreadable)
_SEEN = {}


def report_unreadable(folders, reported, seen=_SEEN):
    """Print one line for each unreadable file of ``folders`` not in ``reported`` (a set of
    (path, reason), updated); returns the absolute paths of all of them, to be left alone."""
    paths = set()
    for folder in dict.fromkeys(os.path.abspath(f) for f in folders):
        if not os.path.isdir(folder):
            continue
        for err in results.unreadable(folder, seen):
            paths.add(os.path.abspath(err.path))
            if (err.path, err.reason) not in reported:
                reported.add((err.path, err.reason))
                print(inputs.report("keep", err) + "; neither brought nor committed",
                      file=sys.stderr, flush=True)
    return paths


def one_pass(src, dest, commit, reported):
    """Bring what is new from ``src`` into ``dest`` and (``commit``) commit it; files that
    cannot be read are reported once (``reported``) and left alone."""
    bad = report_unreadable([src, dest], reported)
    if os.path.abspath(src) != os.path.abspath(dest):
        for path in results.finished(src):
            if os.path.abspath(path) in bad:
                continue
            got = results.bring(path, dest, read_final_with_yade)
            if got:
                print(f"keep: {path} -> {got}", flush=True)
    if not commit:
        return
    new = to_commit(untracked(dest), results.finished(dest), bad)
    if not new:
        return
    msg = commit_message(new, dest)
    for attempt in range(5):                # another git command may hold the index lock
        add = subprocess.run(["git", "-C", driver.ROOT, "add", "--"] + new, capture_output=True,
                             text=True)
        done = add.returncode == 0 and subprocess.run(
            ["git", "-C", driver.ROOT, "commit", "-q", "-m", msg, "--"] + new,
            capture_output=True, text=True).returncode == 0
        if done:
            print("keep: committed " + ", ".join(os.path.basename(p) for p in new), flush=True)
            return
        time.sleep(3)
    print(f"keep: could not commit {new} (git busy?); the next pass tries again", file=sys.stderr)


def alive(pid):
    """True while the process ``pid`` exists."""
    try:
        os.kill(pid, 0)
        return True
    except OSError:
        return False


def drive(src, into=None, *, commit=False, watch=0.0, while_pid=None):
    """campaigns/keep (its docstring): one pass, or (``watch``, seconds) a pass every ``watch``
    s until the process ``while_pid`` has ended, then a last one. Exit status 2 if an
    unreadable file was met (named once, left alone), 2 if ``src`` is no folder, else 0."""
    if not os.path.isdir(src):
        print(f"{TOOL}: SRC={src!r} is not a directory", file=sys.stderr)
        return driver.REFUSED
    dest = destination(src, into)
    reported = set()

    def guarded_pass():
        try:
            one_pass(src, dest, commit, reported)
        except Exception as err:        # a watch outlives one bad pass: the next tries again
            if not watch:
                raise
            print(f"{TOOL}: this pass failed ({type(err).__name__}: {err}); the next "
                  f"one tries again", file=sys.stderr, flush=True)
    while True:
        guarded_pass()
        if not watch or (while_pid is not None and not alive(while_pid)):
            break
        time.sleep(watch)
    if watch:
        guarded_pass()
    return inputs.EXIT_BAD_INPUT if reported else driver.DONE
