"""Campaign results kept as data: which finished results a folder holds, bringing them into
the committed results folder (campaigns/results/<campaign>/) in schema 2, and their sizes.

A result is *finished* when its file is a readable chute or theta-ramp result whose status is
'complete' (steady or not) or 'failed: ...' (a numerically broken run is a measurement too:
it says where the scene breaks). Interrupted runs have no result file yet, only a checkpoint.

:func:`upgraded` turns a schema-1 run into schema 2: the flow summary computed by
lib.run.summary and the final configuration given (from the run's YADE scene, read by
yade_scripts/final_arrays.py, the only step that needs YADE).
"""
from __future__ import annotations

import dataclasses
import glob
import os
import shutil

import numpy as np

from lib.run import h5schema, inputs, summary
from lib.physics.scene import Bed, Grains, Start

__all__ = ["why_unusable", "result_paths", "is_finished", "finished", "kind_of", "state", "run_status", "complete", "failed_before",
           "outcome", "ran_to_end", "upgraded", "start_to_npz", "start_from_npz", "bring", "sizes",
           "unreadable", "tracked", "committed_problem"]


def why_unusable(attrs, has_profiles=True):
    """'' if a result is a measured steady flow (complete, 'steady', with profiles), else why
    not: the one filter of every analysis that takes mixture points from chute results."""
    if attrs.get("status") != "complete":
        return f"status {attrs.get('status')!r}"
    if attrs.get("steady") != "steady":
        return f"flow {attrs.get('steady')!r}"
    if not has_profiles:
        return "no profiles"
    return ""


def kind_of(path):
    """'run', 'ramp', or None (not a result: a summary table, a temporary, unreadable or
    foreign file); lib.run.inputs.kind_of tells the kinds apart."""
    name = os.path.basename(path)
    if name.startswith((".tmp", "summary")) or not name.endswith(".h5"):
        return None
    try:
        kind = inputs.kind_of(path)
    except inputs.BadInput:
        return None
    return {"chute run": "run", "theta ramp": "ramp"}.get(kind)


def state(path):
    """(kind, status, root attributes) of the result at ``path`` (kind as :func:`kind_of`);
    (None, None, None) if there is no readable result there."""
    try:
        kind = kind_of(path) if os.path.exists(path) else None
        if kind is None:
            return None, None, None
        attrs = h5schema.read_ramp(path)[0] if kind == "ramp" else h5schema.read_attrs(path)
        return kind, str(attrs["status"]), attrs
    except (OSError, KeyError, ValueError):
        return None, None, None


def run_status(path):
    """The status of the chute result at ``path`` as campaigns/run and campaigns/status judge
    a table row by it: None without a file, its ``status`` attribute, or 'failed: unreadable
    result (<reason>)' for a file that cannot be read (kept, and the row run again)."""
    if not os.path.exists(path):
        return None
    try:
        return str(h5schema.read_run(path).attrs["status"])
    except Exception as err:
        return f"failed: unreadable result ({err})"


def complete(path):
    """True for a complete ramp, or a complete chute run that is a measured steady flow."""
    kind, status, attrs = state(path)
    return status == "complete" and (kind == "ramp" or not why_unusable(attrs))


def failed_before(path):
    """True if ``path`` holds a finished result whose status says it failed."""
    return (state(path)[1] or "").startswith("failed")


def outcome(path):
    """How the chute run at ``path`` ended, as a friction law plans on it
    (lib.study.frictionmethods.plan): None (no finished run there), 'steady' (a measured steady
    flow), 'unsteady' (complete and still flowing, but no steady state by its cap: it drifts or
    oscillates slower than the detector's span), or 'lost' (failed, stopped, no profiles)."""
    from lib.study.frictionmethods import LOST, STEADY, UNSTEADY
    kind, status, attrs = state(path)
    if kind != "run" or status is None:
        return None
    if not why_unusable(attrs):
        return STEADY
    return UNSTEADY if status == "complete" and attrs.get("steady") == "not steady" else LOST


def ran_to_end(path):
    """True if ``path`` holds a result whose job ran to its end (status 'complete', a steady
    flow or not): there is nothing to run again, what it means is the plan's to decide."""
    return state(path)[1] == "complete"


def result_paths(directory):
    """Sorted paths of the files named as results directly in ``directory`` and in its
    ``ramps/`` subfolder: ``*.h5``, temporaries (``.tmp*``) and summary tables left out."""
    paths = glob.glob(os.path.join(directory, "*.h5")) + glob.glob(
        os.path.join(directory, "ramps", "*.h5"))
    return [p for p in sorted(paths) if not os.path.basename(p).startswith((".tmp", "summary"))]


def is_finished(status):
    """True for the ``status`` of a finished result: 'complete' (steady or not) or
    'failed: ...' (a numerically broken run is a measurement too)."""
    return status == "complete" or status.startswith("failed")


def finished(directory):
    """Sorted paths of the finished results (runs and ramps) directly in ``directory`` and in
    its ``ramps/`` subfolder."""
    out = []
    for p in result_paths(directory):
        kind = kind_of(p)
        if kind is None:
            continue
        try:
            with h5schema.opened(p) as f:
                status = f.attrs.get("status", "")
        except h5schema.Unreadable:
            continue
        if is_finished(status.decode() if isinstance(status, bytes) else str(status)):
            out.append(p)
    return out


def unreadable(directory, seen=None):
    """[lib.run.inputs.BadInput] of the files directly in ``directory`` and its ``ramps/`` that are
    named as results (``*.h5``, not a temporary or a summary table) but cannot be read whole as
    a chute or theta-ramp result (damaged, truncated, foreign): what a folder's readers must
    report instead of passing over (a campaign table, ``kind`` 'campaign table', is not one).
    ``seen``, a dict kept by a caller that asks again (a watch), remembers each file's verdict
    by (path, size, mtime), so that a file is read again only once it has changed."""
    bad = []
    for p in result_paths(directory):
        try:
            st = os.stat(p)
        except FileNotFoundError:
            continue
        key = (p, st.st_size, st.st_mtime_ns)
        if seen is None or key not in seen:
            verdict = None
            try:
                kind = inputs.kind_of(p)
                if kind == "theta ramp":
                    inputs.read_ramp(p)
                elif kind != "campaign table":
                    inputs.read_run(p)
            except inputs.BadInput as err:
                verdict = err
            if seen is None:
                seen = {}
            seen[key] = verdict
        if seen[key] is not None:
            bad.append(seen[key])
    return bad


def tracked(paths):
    """The set of ``paths`` that git tracks in the repository each lies in (committed
    results); empty without git or outside a repository."""
    import subprocess
    out = set()
    by_folder = {}
    for p in paths:
        by_folder.setdefault(os.path.dirname(os.path.abspath(p)), []).append(p)
    for folder, ps in by_folder.items():
        try:
            res = subprocess.run(["git", "-C", folder, "ls-files", "-z", "--"]
                                 + [os.path.basename(p) for p in ps],
                                 capture_output=True, text=True, timeout=60)
        except (OSError, subprocess.SubprocessError):
            continue
        names = set(res.stdout.split("\0")) if res.returncode == 0 else set()
        out |= {p for p in ps if os.path.basename(p) in names}
    return out


def committed_problem(path, status):
    """One line on the committed result ``path`` that a driver would otherwise set aside and
    run again, its ``status`` (lib.study.results.run_status, or 'complete but with other
    parameters ...') saying why: what is wrong and what the user can do."""
    if status.startswith("failed: unreadable result"):
        return (f"{path} is a committed result and cannot be read "
                f"({status[len('failed: unreadable result ('):-1]}): `git checkout -- {path}` "
                f"restores it")
    return (f"{path} is a committed result ({status}); it is not moved: `git rm {path}` (or "
            f"move it) to run it again")


def upgraded(run: h5schema.Run, final: Start | None) -> h5schema.Run:
    """``run`` with its flow summary (lib.run.summary, current error model) and ``final``."""
    new = dataclasses.replace(run, final=final if final is not None else run.final)
    new.summary = dict(summary.flow_summary(new), error_model=summary.ERROR_MODEL)
    return new


def start_to_npz(path, start: Start):
    """Write a lib.physics.scene.Start to ``path`` (.npz), the hand-over from the YADE reader."""
    np.savez(path, pos=start.grains.pos, d=start.grains.d, large=start.grains.large,
             vel=start.vel, omega=start.omega, bed_x=start.bed.x, bed_d=start.bed.d,
             ly=start.ly)


def start_from_npz(path) -> Start:
    with np.load(path) as z:
        return Start(grains=Grains(d=z["d"], large=z["large"].astype(bool), pos=z["pos"]),
                     vel=z["vel"], omega=z["omega"], bed=Bed(x=z["bed_x"], d=z["bed_d"]),
                     ly=float(z["ly"]))


def bring(src, dest_dir, final_reader=None):
    """Put the finished result ``src`` into ``dest_dir`` (same name; ramps into dest_dir/ramps)
    in schema 2; return the destination path, or None if it is already there.

    A schema-2 file is copied as it is. A schema-1 run gets its summary and, if it is complete,
    its final configuration from ``final_reader(src)`` (a lib.physics.scene.Start, or None when the
    scene file is missing). An existing destination is never replaced.
    """
    sub = "ramps" if kind_of(src) == "ramp" else ""
    dest = os.path.join(dest_dir, sub, os.path.basename(src))
    if os.path.exists(dest):
        return None
    os.makedirs(os.path.dirname(dest), exist_ok=True)
    if sub:
        return _copied(src, dest)
    run = h5schema.read_run(src, widen=False)    # the stored errors are what is written back
    if run.summary is not None and (run.final is not None or run.attrs["status"] != "complete"):
        return _copied(src, dest)
    final = None
    if run.attrs["status"] == "complete" and run.final is None and final_reader is not None:
        final = final_reader(src)
    h5schema.write_run(dest, upgraded(run, final))
    return dest


def _copied(src, dest):
    """Copy ``src`` to ``dest`` through a temporary name (never a half file at ``dest``)."""
    shutil.copyfile(src, dest + ".part")
    os.replace(dest + ".part", dest)
    return dest


def sizes(directory):
    """{relative path: bytes} of the results kept in ``directory``: the finished results of
    :func:`finished` (the folder and its ramps/), not what campaigns/run sets aside in
    failed/ (git-ignored) or anything else there."""
    return {os.path.relpath(p, directory): os.path.getsize(p) for p in finished(directory)}
