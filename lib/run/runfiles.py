"""The files of one chute run, as pure functions: where the result goes, what is already there,
where a run starts from, its checkpoints, and the result itself (numpy/h5py only, no YADE).

Next to the result ``<stem>.h5`` (lib.run.h5schema) a run keeps, while it is unfinished, the
checkpoint of :class:`Checkpoints`: the newest sidecar ``<stem>.ckpt.npz`` and the one before
it ``<stem>.ckpt-prev.npz``, each naming its scene ``<stem>.ckpt-<iter>[-end].yade.gz`` by its file
name only, so that a run folder can be moved and resumed. A damaged newest checkpoint (a kill
mid-write cannot make one, a full disk or a copy can) falls back to the previous one.

The run's life, as chute.py follows it:

1. :func:`check_out` (the place), :func:`existing` (a result or checkpoint already there),
   :func:`start_of_init` (``init=``): refusals before anything is built;
2. checkpoints while running (:meth:`Checkpoints.commit`);
3. at the end a checkpoint marked ``finished`` (the whole record), then :func:`write_result`,
   then the final scene, then the checkpoint is removed. A failed write leaves the finished
   checkpoint, from which ``resume=1`` writes the result without simulating again.
"""
from __future__ import annotations

import dataclasses
import errno
import gzip
import json
import math
import os
import shutil
import subprocess
import tempfile
import typing
import zlib

import numpy as np

from lib.physics import contact, errors, params, rheology
from lib.run import h5schema, inputs, summary
from lib.run.frames import FrameRecorder
from lib.physics.profiles import ProfileAccumulator

__all__ = ["checked_params", "check_out", "existing", "start_of_init", "InitStart",
           "read_result", "Checkpoints", "Saved", "resume_conflicts", "Clock", "assemble",
           "i_d_from", "write_result", "guarded_write", "result_bytes", "WriteFailure", "FAIL_WRITE_ENV",
           "git_commit"]

#: set in the environment, the result writer fails as a full disk would (tests); set to an
#: errno name (EIO, EDQUOT, EFBIG) it fails with that error instead
FAIL_WRITE_ENV = "CHUTE_FAIL_WRITE"


class WriteFailure(OSError):
    """The result could not be written (the message says where and why)."""


def checked_params(values: dict):
    """(validated parameters, lib.physics.contact.Calibration): every refusal of lib.physics.params.validate and
    of the calibration, as a campaign table row gets them (lib.campaigns.batch.job_params)."""
    p = params.validate(values)
    cal = contact.checked_calibration(p["e"], p["kn"], p["ktkn"], p["dtFrac"], p["Dr"])
    return p, cal


# --- 1. before anything is built
def check_out(out, what="out"):
    """Refuse (ParamError) a result path the run could not write at its end: a directory, a
    folder that is missing and cannot be made, a place where no file can be created. A missing
    folder that can be made is made (as ``runs/`` on a first run). Side files (final scene,
    checkpoint) must not be directories either."""
    for path in (out, h5schema.final_scene(out), h5schema.checkpoint_sidecar(out)):
        if os.path.isdir(path):
            raise params.ParamError(f"{what}={out}: {path} is a directory, not a file")
    folder = os.path.dirname(os.path.abspath(out))
    up = folder
    while not os.path.exists(up):
        up = os.path.dirname(up)
    if not os.path.isdir(up):
        raise params.ParamError(f"{what}={out}: its folder cannot be made, {up} is a file")
    try:
        os.makedirs(folder, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".probe-", dir=folder)
        os.close(fd)
        os.remove(probe)
    except OSError as err:
        raise params.ParamError(f"{what}={out}: cannot write in {folder} "
                                f"({err.strerror or err})") from None


def existing(out, p, ckpts):
    """What is already at ``out`` for a run of parameters ``p``: None to go on (nothing there,
    or overwrite=1, or a checkpoint to resume), 'complete' when resume=1 finds the same run
    complete (nothing to do); raises ParamError otherwise, saying what to pass."""
    if os.path.exists(out) and not p["overwrite"]:
        differs = {}
        try:
            attrs = h5schema.read_run(out).attrs
            status = str(attrs.get("status", "unknown"))
            differs = params.differing_params(attrs, p)
        except (OSError, ValueError, KeyError):
            status = "not a readable result"
        if p["resume"] and status == "complete" and differs:
            # same name, other physics: a default changed since it was made
            raise params.ParamError(f"out={out} is complete but was made with other "
                                    f"parameters (in it, now): {differs}; pass overwrite=1 "
                                    f"or another out")
        if p["resume"] and status == "complete":
            return "complete"
        raise params.ParamError(f"out={out} exists ({status}); pass overwrite=1 to replace it")
    if ckpts.exists() and not (p["resume"] or p["overwrite"]):
        raise params.ParamError(f"a checkpoint of this run exists ({ckpts.side}); pass resume=1 "
                                f"to continue it or overwrite=1 to start again")
    return None


def deposit_theta(attrs):
    """The slope (deg) of the run from a deposit that a chain of ``init=`` runs began with:
    the run's own ``theta`` without init, else its recorded ``deposit_theta``, else (written
    before that was recorded) its ``init_theta``, NaN if it has neither."""
    if not attrs.get("init"):
        return float(attrs["theta"])
    return float(attrs.get("deposit_theta", attrs.get("init_theta", math.nan)))


class InitStart(typing.NamedTuple):
    """Where a run with ``init=`` starts: ``kind`` 'arrays' (``value`` a lib.physics.scene.Start, a
    schema-2 result) or 'scene' (``value`` the path of a schema-1 result's final YADE scene),
    ``theta`` the init result's slope and ``deposit_theta`` the slope its chain of init= runs
    began at (deg, lib.run.runfiles.deposit_theta): the run records them as ``init_theta`` and
    ``deposit_theta``, the marks of a continuation (lib.study.catalogue.is_continuation)."""

    kind: str
    value: object
    theta: float
    deposit_theta: float


def start_of_init(p):
    """The :class:`InitStart` of a run with ``init=``, or None without init. Refuses
    (ParamError naming init=) a file that is missing, not HDF5, truncated, not a complete run,
    or one with other grains."""
    if not p["init"]:
        return None
    run = read_result(p["init"], "init")
    params.check_init(p, run.attrs)
    theta, deposit = float(run.attrs["theta"]), deposit_theta(run.attrs)
    if run.final is not None:
        return InitStart("arrays", run.final, theta, deposit)
    scene = h5schema.final_scene(p["init"])
    if not os.path.exists(scene):
        raise params.ParamError(f"init={p['init']}: it holds no final configuration (schema 1) "
                                f"and its final scene {scene} is missing")
    return InitStart("scene", scene, theta, deposit)


def read_result(path, what):
    """h5schema.read_run(path), or ParamError '<what>=<path>: <reason>' (one line)."""
    try:
        return inputs.read_run(path)
    except inputs.BadInput as err:
        raise params.ParamError(f"{what}={path}: {err.reason}") from None


# --- 2. checkpoints
#: what a checkpoint's record (its sidecar's ``info``) must hold for a run to resume from it
CHECKPOINT_INFO = ("p", "meta", "cell", "wall", "iter", "t", "scene")


@dataclasses.dataclass
class Saved:
    """One readable checkpoint: its sidecar's ``info`` (JSON dict), ``arrays`` (name -> array)
    and the path of its ``scene`` (next to the sidecar)."""

    sidecar: str
    info: dict
    arrays: dict
    scene: str

    def accumulator(self) -> ProfileAccumulator:
        return ProfileAccumulator.from_state({k[4:]: v for k, v in self.arrays.items()
                                              if k.startswith("acc_")})

    def series(self) -> dict:
        return {k: list(self.arrays[f"ts_{k}"]) for k in h5schema.TIMESERIES}

    def frames(self, every, sample_every) -> FrameRecorder:
        """The run's frames so far (arrays ``fr_*``; none in a run without frames), taking
        frames every ``every`` (t0) from here on."""
        return FrameRecorder.from_state(every, sample_every, {
            k[3:]: v for k, v in self.arrays.items() if k.startswith("fr_")})


class Checkpoints:
    """The checkpoint files of result ``out`` (module docstring). The caller saves the scene
    under :meth:`scene_name` first, then :meth:`commit` s the sidecar that names it: the sidecar
    is the commit point, so a kill at any moment leaves a newest sidecar whose scene exists."""

    def __init__(self, out):
        self.stem = h5schema.result_stem(out)
        self.side = h5schema.checkpoint_sidecar(out)
        self.prev = self.stem + ".ckpt-prev.npz"
        self.folder = os.path.dirname(os.path.abspath(self.side))

    def scene_name(self, it, finished=False):
        """The scene of a checkpoint at step ``it``; the finished run's has its own name (the
        last periodic checkpoint may be at the same step)."""
        return f"{self.stem}.ckpt-{it}{'-end' if finished else ''}.yade.gz"

    def _scenes(self):
        base = os.path.basename(self.stem) + ".ckpt-"
        if not os.path.isdir(self.folder):
            return []
        return [os.path.join(self.folder, f) for f in os.listdir(self.folder)
                if f.startswith(base) and f.endswith(".yade.gz")]

    def exists(self):
        return os.path.exists(self.side) or os.path.exists(self.prev) or bool(self._scenes())

    def commit(self, info: dict, arrays: dict, save_scene=None):
        """Save the scene ``info['scene']`` with ``save_scene(path)`` (unless None: saved
        already), then write the sidecar that names it: the newest becomes the previous one (a
        hard link, so that a newest sidecar exists at every moment), the new one replaces the
        newest, and scenes neither names are deleted. A failure (a full disk) leaves no partial
        files and the older checkpoints as they were."""
        scene = os.path.join(self.folder, os.path.basename(info["scene"]))
        info = dict(info, scene=os.path.basename(scene))
        tmp = self.side[:-4] + "-tmp.npz"
        try:
            if save_scene is not None:
                save_scene(scene)
            np.savez_compressed(tmp, info=np.array(json.dumps(info)), **arrays)
        except BaseException:
            self.discard(scene, tmp)
            raise
        if os.path.exists(self.side):
            tmp_prev = self.prev[:-4] + "-tmp.npz"
            if os.path.exists(tmp_prev):
                os.remove(tmp_prev)
            try:
                os.link(self.side, tmp_prev)
            except OSError:             # a file system without hard links
                shutil.copyfile(self.side, tmp_prev)
            os.replace(tmp_prev, self.prev)
        os.replace(tmp, self.side)                  # the commit point
        keep = {os.path.join(self.folder, info["scene"])}
        old = self._read(self.prev)
        if isinstance(old, Saved):
            keep.add(old.scene)
        for scene in self._scenes():
            if scene not in keep:
                os.remove(scene)

    def discard(self, *paths):
        """Remove the files of a checkpoint that failed half-way (a scene no sidecar names)."""
        named = {g.scene for g in self.readable()[0]}
        for path in paths:
            if os.path.exists(path) and path not in named:
                os.remove(path)

    def what_is_kept(self, not_saved=None):
        """What a run whose result could not be written leaves, in words: its finished
        checkpoint, or (``not_saved``: why that failed) the last one, or nothing."""
        if not_saved is None:
            return (f"the finished run is kept in its checkpoint {self.side}: free the place, "
                    f"then resume=1 writes the result without simulating again")
        good = self.readable()[0]
        last = (f"the last checkpoint {good[0].sidecar} (t={good[0].info['t']:.5g}) is kept: "
                f"resume=1 continues from it") if good else "nothing of this run is kept"
        return f"the finished run could not be checkpointed either ({_first_line(not_saved)}); {last}"

    def _read(self, sidecar):
        """A :class:`Saved`, or the reason (str) why ``sidecar`` cannot be used."""
        if not os.path.exists(sidecar):
            return "missing"
        try:
            with np.load(sidecar) as z:
                arrays = {k: z[k] for k in z.files}
            info = json.loads(str(arrays.pop("info")))
        except Exception as err:       # BadZipFile, EOFError, ValueError, KeyError, OSError ...
            return f"unreadable ({type(err).__name__}: {_first_line(err)})"
        name = os.path.basename(info.get("scene", self.stem + ".ckpt.yade.gz"))   # older: fixed
        scene = os.path.join(os.path.dirname(os.path.abspath(sidecar)), name)
        if not os.path.exists(scene):
            return f"its scene {scene} is missing"
        try:                            # gzip checks its CRC and length at the end
            with gzip.open(scene, "rb") as g:
                while g.read(1 << 20):
                    pass
        except (OSError, EOFError, zlib.error) as err:
            return f"its scene {scene} is damaged ({err})"
        saved = Saved(sidecar=sidecar, info=info, arrays=arrays, scene=scene)
        lacks = [k for k in CHECKPOINT_INFO if k not in info]
        if lacks:
            return f"unreadable (its record lacks {', '.join(lacks)})"
        try:                            # every array a resume restores is there
            saved.accumulator(), saved.series()
        except Exception as err:
            return f"unreadable (its arrays: {type(err).__name__}: {_first_line(err)})"
        return saved

    def readable(self):
        """(usable checkpoints, newest first: [Saved], problems: ['<file>: <why>']) of the
        newest and the previous sidecar."""
        good, bad = [], []
        for side in (self.side, self.prev):
            got = self._read(side)
            if isinstance(got, Saved):
                good.append(got)
            elif got != "missing":
                bad.append(f"{side}: {got}")
        if not good and not bad and self._scenes():
            bad.append(f"{self.side}: missing, but scenes {sorted(self._scenes())} exist")
        return good, bad

    def resume(self, p, load):
        """(Saved, lines to print): the newest usable checkpoint whose scene ``load(scene)``
        accepts, else the previous one. ``load`` loads a scene and returns the step it is at
        (raising if it cannot). Raises ParamError naming each file and what is wrong if none
        is usable, or if ``p`` differs from the checkpoint's parameters (resume_conflicts)."""
        good, bad = self.readable()
        for saved in good:
            changed, length = resume_conflicts(saved.info["p"], p, saved.info["t"])
            if changed:
                raise params.ParamError(f"resume=1 with parameters that differ from the "
                                        f"checkpoint (saved, given): {changed}")
            try:
                it = load(saved.scene)
            except Exception as err:                # a scene YADE cannot read
                bad.append(f"{saved.scene}: YADE cannot load it ({_first_line(err)})")
                continue
            if it != saved.info["iter"]:
                bad.append(f"{saved.sidecar}: its scene is at step {it}, it says {saved.info['iter']}")
                continue
            notes = [f"chute.py: damaged checkpoint {problem}: using {saved.sidecar} "
                     f"(t={saved.info['t']:.5g})" for problem in bad]
            if length:
                notes.append(f"resume: run length changed {length} (averaging not yet begun)")
            return saved, notes
        raise params.ParamError(f"no usable checkpoint to resume: {'; '.join(bad)}; pass "
                                f"overwrite=1 to start again")

    def remove(self):
        for f in [self.side, self.prev, self.stem + ".ckpt.yade.gz"] + self._scenes():
            if os.path.exists(f):
                os.remove(f)


def resume_conflicts(saved, p, t_now):
    """({name: (saved, given)} that forbid resuming, {name: (saved, given)} of accepted run
    length changes) between a checkpoint's parameters ``saved`` and ``p`` at time ``t_now`` (t0).

    The physics must match the checkpoint's. The run length may change when that cannot mix
    windows: with detectSteady=0, tEnd and tAvg if averaging has not begun under the old or the
    new values; with detectSteady=1, tEnd (a cap) if it is still ahead.
    """
    saved = params.defaults(saved)          # parameters added since keep their defaults
    changed = {k: (saved[k], p[k]) for k in p
               if k not in params.BOOKKEEPING and saved[k] != p[k]}
    length = {k: changed.pop(k) for k in ("tEnd", "tAvg") if k in changed}
    if length:
        if p["detectSteady"]:
            ok = "tAvg" not in length and p["tEnd"] > t_now
        else:
            ok = t_now < min(saved["tEnd"] - saved["tAvg"], p["tEnd"] - p["tAvg"])
        if not ok:
            changed.update(length)
            length = {}
    return changed, length


# --- 3. the result
@dataclasses.dataclass(frozen=True)
class Clock:
    """Where a run is: simulated time ``t`` (t0), ``steps`` done, wall time from its first
    start ``wall`` (s), and since its last start (a resume from a checkpoint, or the first)
    ``wall_session`` (s) and ``steps_session`` (names kept: checkpoints store them)."""

    t: float
    steps: int
    wall: float
    wall_session: float
    steps_session: int


def assemble(p, meta, cal, policy, series, acc, large, status, clock, final, versions,
             frames=None):
    """The h5schema.Run of a finished run (with ``frames``, a lib.run.frames.Frames or None).

    p : validated parameters; meta : dict (N_bed, nu_deposit; init_theta, deposit_theta with
    init=) of the scene; cal : lib.physics.contact.Calibration; policy : lib.run.runpolicy.RunPolicy;
    series : {TIMESERIES name: list}; acc : lib.physics.profiles.ProfileAccumulator; large : (N,)
    bool; status : 'complete' or 'failed: ...'; clock : :class:`Clock`; final :
    lib.physics.scene.Start or None; versions : dict (yade_version, git_commit).
    """
    ts = {k: np.asarray(v, float) for k, v in series.items()}
    t_from = policy.t_avg_from(clock.t)
    profiles = None
    if acc.packs_from(t_from) >= p["nBlocks"]:
        profiles = acc.result(p["nBlocks"], t_from=t_from)
    h_meas, nu_bulk = (rheology.flow_height(profiles.edges, profiles.nu) if profiles
                       else (math.nan, math.nan))
    steady, drift = policy.verdict(ts, clock.t)
    in_avg = ts["t"] >= t_from - 1e-9
    attrs = dict(p)
    attrs.update(meta)
    attrs.update(
        status=status, steady=steady, vx_drift=drift,
        t_steady=policy.t_steady if policy.t_steady is not None else math.nan,
        t_avg_from=t_from, precision_reached=int(policy.precision_reached),
        dt=cal.dt, t_c=cal.t_c, kn_contact=cal.kn, ks_contact=cal.ks,
        cn=cal.cn, cn_paper=cal.cn_paper,
        e_measured=json.dumps({k: [cal.e_mean[k], cal.e_std[k], cal.e_min[k], cal.e_max[k]]
                               for k in contact.PAIR_KINDS}),
        N_s=int(np.sum(~large)), N_l=int(np.sum(large)),
        H_measured=h_meas, nu_bulk=nu_bulk,
        overlap_max=float(np.max(ts["max_overlap"])) if len(ts["t"]) else math.nan,
        overlap_mean=float(np.mean(ts["mean_overlap"])) if len(ts["t"]) else math.nan,
        overlap_max_avg=float(np.max(ts["max_overlap"][in_avg])) if in_avg.any() else math.nan,
        t_reached=clock.t, steps=int(clock.steps), wall_time=clock.wall,
        particle_steps_per_s=(len(large) * clock.steps_session / clock.wall_session
                              if clock.wall_session > 0 else math.nan),
        rigid_limit=policy.rigid_limit(), **versions)
    run = h5schema.Run(attrs=attrs, profiles=profiles, timeseries=ts, final=final, frames=frames)
    run.summary = dict(summary.flow_summary(run), error_model=summary.ERROR_MODEL)
    return run


def result_bytes(run):
    """An upper bound (bytes) of the size of ``run``'s HDF5 file: its arrays uncompressed plus
    1 MiB for HDF5's metadata and the attributes (a 1000-grain result is ~0.3 MB)."""
    arrays = list(run.timeseries.values())
    if run.profiles is not None:
        arrays += [v for v in vars(run.profiles).values() if isinstance(v, np.ndarray)]
        arrays += list((run.profiles.blocks or {}).values())
    if run.final is not None:
        f = run.final
        arrays += [f.grains.pos, f.grains.d, f.vel, f.omega, f.bed.x, f.bed.d]
    if run.frames is not None:
        arrays += [run.frames.t, run.frames.pos, run.frames.vel, run.frames.omega]
    return int(sum(np.asarray(a).nbytes for a in arrays) * 1.1) + (1 << 20)


def write_result(out, run, overwrite):
    """h5schema.write_run, with any failure to write raised as :class:`WriteFailure` naming the
    file and the reason (:func:`guarded_write`)."""
    guarded_write(out, lambda: h5schema.write_run(out, run, overwrite=overwrite), result_bytes(run))


def guarded_write(out, write, need):
    """``write()`` the file ``out`` once ``need`` bytes are known to be free in its folder:
    HDF5 meeting a full disk may crash the process instead of raising. Any failure (a full disk,
    the file size limit, a quota, an I/O error; lib.run.h5schema writes the bytes itself, so each
    is an OSError) is raised as :class:`WriteFailure`. With ``$CHUTE_FAIL_WRITE`` set it fails
    as a full disk would, or with the errno it names (tests of what a run keeps when its result
    cannot be written)."""
    try:
        inject = os.environ.get(FAIL_WRITE_ENV)
        if inject:
            raise OSError(getattr(errno, inject, errno.ENOSPC), f"injected by ${FAIL_WRITE_ENV}")
        folder = os.path.dirname(os.path.abspath(out))
        st = os.statvfs(folder)
        free = st.f_bavail * st.f_frsize
        if free < need:
            raise OSError(errno.ENOSPC, f"{free // 1024} kB free in {folder}, the result "
                                        f"needs up to {need // 1024} kB")
        write()
    except (OSError, RuntimeError) as err:      # h5py raises RuntimeError for some I/O errors
        errno_ = getattr(err, "errno", None)
        why = os.strerror(errno_) if errno_ else _first_line(err)
        if (errno_ and err.strerror and err.strerror != why
                and not err.strerror.startswith(("[Errno", "Can't", "Unable"))):
            why += f": {err.strerror}"          # our own detail (free space, injection)
        raise WriteFailure(f"the result {out} could not be written ({why})") from None


def i_d_from(acc, series, p, t_from):
    """(<I_D>, its standard error) of the profiles in ``acc`` (lib.physics.profiles.ProfileAccumulator)
    averaged from ``t_from`` (t0), errors widened for the correlation of the time ``series`` as
    every reader of the result sees them (lib.physics.errors.widen): the numbers
    lib.run.runpolicy's precision test needs."""
    pr = errors.widen(acc.result(p["nBlocks"], t_from=t_from), series)
    fp = rheology.flow_point(pr, p["Dr"])
    return fp.I_D, fp.I_D_err


def _first_line(err):
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__


def git_commit(root):
    """Commit of the package at ``root``, '+dirty' if tracked files changed; 'unknown' without
    git."""
    try:
        rev = subprocess.run(["git", "-C", root, "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "-C", root, "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return (rev or "unknown") + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"
