"""One chute run: a bidisperse layer of disks flowing down a rough incline, headless.

    yade -n -x yade_scripts/chute.py [NAME=VALUE ...]          # names: lib/physics/params.py, README
    yade-batch TABLE yade_scripts/chute.py                     # table columns: the same names

Builds a one-particle-thick periodic chute of spheres constrained to the xy plane (dynamically 2D
disks), a rough bed of fixed disks clumped into one body, YADE's frictional viscoelastic law
calibrated to the restitution e, deposits the grains at random without overlap or velocity and
lets them flow under gravity g (sin theta, -cos theta). A PyRunner samples the state every
``sampleEvery``: time series always, profiles while averaging. The run's decisions (steady,
lost, stopped, precision, overlap warning) are lib.run.runpolicy's; its files (checks of the result
place, checkpoints, the result) lib.run.runfiles'. Writes one HDF5 file (lib/run/h5schema.py)
atomically. Exit codes: 0 complete (steady or not), 2 refused before anything was built (or no
usable checkpoint to resume), 3 stopped as numerically broken (the file says why and keeps what
was measured), 4 interrupted by SIGTERM/SIGINT (the run pauses at once and writes a
checkpoint; ``resume=1`` continues; a second signal kills), 5 the result could not be written (the finished run is
kept in its checkpoint; ``resume=1`` writes the result without simulating again).
"""
import os
import sys
import time

# Under ``yade -x`` __file__ is /usr/bin/yade; the script path is sys.argv[0].
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(sys.argv[0])))
sys.path.insert(0, ROOT)

import numpy as np  # noqa: E402
from yade import O, PyRunner, utils  # noqa: E402
from yade.config import version as yade_version  # noqa: E402

from lib.physics import cg, params, scene  # noqa: E402
from lib.run import h5schema, monitor, runfiles  # noqa: E402
from lib.run.frames import FrameRecorder  # noqa: E402
from lib.run.runcontrol import hold_lock, release_all, stop_on_signal  # noqa: E402
from lib.run.runpolicy import RunPolicy  # noqa: E402
from lib.physics.profiles import ProfileAccumulator, frames_per_pack  # noqa: E402
from yade_scripts import build, state  # noqa: E402

EXIT_REFUSED, EXIT_BROKEN, EXIT_INTERRUPTED, EXIT_UNWRITTEN = 2, 3, 4, 5
#: seconds between two looks at a running chunk: a signal's handler runs within this
POLL = 0.05


def read_params(argv):
    """CLI NAME=VALUE pairs, then a yade-batch table line if any: (validated parameters,
    lib.physics.contact.Calibration); ParamError names the parameter, its range and the value."""
    over = params.parse_cli(argv)
    utils.readParamsFromTable(noTableOk=True, unknownOk=True, **params.defaults(over))
    from yade.params import table
    return runfiles.checked_params({k: getattr(table, k) for k in table.__all__})


class Chute:
    """A run in YADE: samples the scene (``tick``, the PyRunner callback), feeds the run policy
    after every chunk (``check``), advances to the end (``run``), checkpoints (``save``) and
    assembles the result (``result``). The decisions are ``self.policy``'s (lib.run.runpolicy)."""

    def __init__(self, p, cal, cell, meta):
        self.p, self.cal, self.cell, self.meta = p, cal, cell, meta
        self.ids, self.large = state.grain_ids()
        self.acc = ProfileAccumulator(scene.profile_edges(p), cg_width=cg.WIDTH,
                                      pack=frames_per_pack(p["sampleEvery"], p["tAvg"], p["nBlocks"]))
        self.series = {name: [] for name in h5schema.TIMESERIES}
        self.frames = FrameRecorder(p["framesEvery"], p["sampleEvery"])   # none if 0
        self.policy = RunPolicy(p)
        self.failure = None
        self.wall_before = 0.0          # wall time before the last start (a resumed run)
        self.wall_session, self.steps_session = 0.0, 0
        self.interrupted = None         # name of the signal that asked the run to stop
        self.finished = False           # tEnd or the precision reached (a signal then changes nothing)

    def restore(self, saved):
        """Continue from a lib.run.runfiles.Saved checkpoint (its scene already loaded); True if
        it holds a finished run (its result only remains to be written)."""
        self.acc, self.series = saved.accumulator(), saved.series()
        self.frames = saved.frames(self.p["framesEvery"], self.p["sampleEvery"])
        self.wall_before = saved.info["wall"]
        self.policy = RunPolicy(self.p, **{k: saved.info.get(k, v)
                                           for k, v in self.policy.state().items()})
        done = saved.info.get("finished")
        if done:
            status = done["status"]
            self.failure = None if status == "complete" else status[len("failed: "):]
            self.wall_session, self.steps_session = done["wall_session"], done["steps_session"]
            self.wall_before -= self.wall_session
        return bool(done)

    def tick(self):
        snap = state.read_state(self.ids, self.large)
        scalars = monitor.frame_scalars(snap)
        for name in self.series:
            self.series[name].append(scalars[name])
        problem = monitor.health_problem(snap, scene.BED_Y, self.cell.y_top_max, self.p["overlapMax"])
        if problem:
            self.failure = problem
            O.pause()
            return
        if self.policy.keeps_frame(snap.t):
            self.acc.add(snap)
        if self.frames.due(snap.t):
            self.frames.add(snap)

    def check(self):
        for event in self.policy.check(self.series, O.time, lambda t_from: runfiles.i_d_from(
                self.acc, self.series, self.p, t_from)):
            if event.kind == "drop_before":
                self.acc.drop_before(event.t)
            else:
                print(event.message, flush=True)

    def run(self, ckpts):
        p = self.p
        t_end = p["tEnd"]
        n_total = int(round(t_end / O.dt))
        chunk = max(int(round(p["progressEvery"] * n_total)), 1)
        wall0 = time.time()
        t0, iter0 = O.time, O.iter
        last_ckpt = wall0
        if self.interrupted is not None:        # a signal while the scene was built: keep it
            self.save(ckpts, self.wall_before)
        while (O.iter < n_total and self.failure is None and not self.policy.precision_reached
               and self.interrupted is None):
            # to the next multiple of chunk: a run stopped by a signal mid-chunk resumes to
            # the same chunk ends (and checks) as one never stopped
            self.run_chunk(min(chunk - O.iter % chunk, n_total - O.iter))
            if self.failure is None and self.interrupted is None:
                self.check()
            s = self.series
            print(monitor.progress_line(O.time, t_end, time.time() - wall0, t0,
                                        s["vx_mean"][-1] if s["vx_mean"] else 0.0,
                                        max(s["max_overlap"]) if s["max_overlap"] else 0.0,
                                        t_stop=self.policy.expected_end(O.time),
                                        cap=bool(p["detectSteady"])),
                  flush=True)
            if self.failure is None and (self.interrupted is not None
                                         or time.time() - last_ckpt > p["ckptEvery"]):
                try:
                    self.save(ckpts, self.wall_before + time.time() - wall0)
                except Exception as err:           # a full disk: go on, the last one is kept
                    print(f"chute.py: warning: checkpoint not saved ({err})", file=sys.stderr)
                last_ckpt = time.time()
        self.wall_session, self.steps_session = time.time() - wall0, O.iter - iter0
        self.finished = O.iter >= n_total or self.policy.precision_reached

    def run_chunk(self, n):
        """Run ``n`` steps in YADE's own thread and wait for them in sleeps of POLL s: Python
        runs a signal's handler only between its own bytecodes, never inside O.run(n, True),
        so this is what lets a SIGTERM pause the run within a fraction of a second, whatever
        the chunk's length. Raises if the simulation stopped by itself (an engine raised: YADE
        printed why)."""
        target = O.iter + n
        O.run(n, False)
        while O.running:
            time.sleep(POLL)
        if O.iter < target and self.failure is None and self.interrupted is None:
            raise RuntimeError(f"the simulation stopped at step {O.iter} of {target} (an "
                               f"engine raised: its traceback is above)")

    def save(self, ckpts, wall, finished=None):
        """Checkpoint: the scene, then the sidecar naming it; ``finished`` (dict: status and
        the wall time and steps since the last start) marks the end of the run, ready to be
        written."""
        name = ckpts.scene_name(O.iter, finished=bool(finished))
        info = dict(p=self.p, meta=self.meta, cell=self.cell.__dict__, wall=wall, iter=O.iter,
                    t=O.time, scene=name, finished=finished, **self.policy.state())
        ckpts.commit(info, {**{f"acc_{k}": v for k, v in self.acc.state().items()},
                            **{f"ts_{k}": np.asarray(v, float) for k, v in self.series.items()},
                            **{f"fr_{k}": v for k, v in self.frames.state().items()}},
                     save_scene=state.save_scene)
        print(f"checkpoint at t={O.time:.5g} -> {name}", flush=True)

    def result(self, status):
        clock = runfiles.Clock(t=O.time, steps=O.iter, wall=self.wall_before + self.wall_session,
                               wall_session=self.wall_session, steps_session=self.steps_session)
        return runfiles.assemble(
            self.p, self.meta, self.cal, self.policy, self.series, self.acc, self.large, status,
            clock, state.read_start() if status == "complete" else None,
            dict(yade_version=str(yade_version), git_commit=runfiles.git_commit(ROOT)),
            frames=self.frames.result(*state.read_bed().T) if len(self.frames) else None)


class _Setup:
    """Stands for the run while its scene is built or loaded: a SIGTERM then (a sitting's
    deadline, a SLURM preemption) is remembered and stops the run at its start, with a
    checkpoint, instead of killing YADE."""
    interrupted = None


def main(argv):
    import __main__
    setup = _Setup()
    stop_on_signal(setup, "chute.py")
    try:
        p, cal = read_params(argv)
        out = p["out"] or params.default_out(p)
        runfiles.check_out(out)
        ckpts = runfiles.Checkpoints(out)
        hold_lock(out)
        if runfiles.existing(out, p, ckpts) == "complete":
            print(f"{out} is already complete: nothing to resume", flush=True)
            return 0
        resuming = bool(p["resume"]) and ckpts.exists()
        init = None if resuming else runfiles.start_of_init(p)
        saved, notes = ckpts.resume(p, state.load_scene) if resuming else (None, [])
    except (params.ParamError, ValueError, OSError) as err:
        print(f"chute.py: refused: {err}", file=sys.stderr, flush=True)
        return EXIT_REFUSED

    print(f"chute: kn={cal.kn:g} cn={cal.cn:.5g} (paper zeta {cal.cn_paper:.5g}) t_c={cal.t_c:.5g} "
          f"dt={cal.dt:.5g}; e small-small {cal.e_mean['small-small']:.4f} "
          f"+- {cal.e_std['small-small']:.4f} over entry phases", flush=True)
    for line in notes:
        print(line, file=sys.stderr if line.startswith("chute.py") else sys.stdout, flush=True)
    done = False
    if saved is not None:
        chute = Chute(p, cal, scene.Cell(**saved.info["cell"]), saved.info["meta"])
        done = chute.restore(saved)
        print(f"resumed from {saved.scene} at t={O.time:.5g}", flush=True)
    else:
        if ckpts.exists():                          # overwrite=1: the run being replaced
            ckpts.remove()
        start = None
        if init is not None:        # a schema-1 result starts from its YADE scene
            start = init.value if init.kind == "arrays" else state.start_from_scene(init.value)
            if p["perturb"]:
                start = scene.perturbed(start, p["perturb"])
            print(f"chute: starting from the final state of {p['init']} at {init.theta:g} deg "
                  f"(t restarts at 0" + (f"; copy {p['perturb']}, velocities perturbed by "
                                         f"{scene.PERTURBATION:g})" if p["perturb"] else ")"),
                  flush=True)
        cell, meta = build.chute_scene(p, cal, p["verletDist"], [
            PyRunner(command="chute_run.tick()", virtPeriod=p["sampleEvery"], label="sampler")],
            start=start)
        if init is not None:
            meta["init_theta"], meta["deposit_theta"] = init.theta, init.deposit_theta
        chute = Chute(p, cal, cell, meta)
        print(f"chute: {int(np.sum(~chute.large))} small + {int(np.sum(chute.large))} large grains, "
              f"{meta['N_bed']} bed disks, deposit nu={meta['nu_deposit']:.3f}, cell "
              f"{cell.lx:g} x {cell.ly:.4g} x {cell.lz:.3g}", flush=True)
    __main__.chute_run = chute                     # the PyRunner's command refers to it
    chute.interrupted = setup.interrupted
    stop_on_signal(chute, "chute.py", O.pause)     # checkpoint and exit 4 instead of losing work
    O.timingEnabled = bool(p["timing"])
    if done:                    # the run was finished but its result not written
        print(f"chute: the run was finished at t={O.time:.5g}: writing its result", flush=True)
    else:
        try:
            chute.run(ckpts)
        except Exception as err:                   # keep what was measured
            chute.failure = f"{type(err).__name__}: {err}"
        if p["timing"]:
            from yade import timing
            timing.stats()
        if chute.interrupted is not None and chute.failure is None and not chute.finished:
            print(f"chute.py: {chute.interrupted}: stopped at t={O.time:.5g} with a checkpoint; "
                  f"resume=1 continues the run", file=sys.stderr, flush=True)
            return EXIT_INTERRUPTED
    status = "complete" if chute.failure is None else f"failed: {chute.failure}"
    return finish(chute, ckpts, out, status, already_saved=done)


def finish(chute, ckpts, out, status, already_saved):
    """Checkpoint the finished run, write its result (and its final scene if saveScene=1);
    remove the checkpoint once the result is written. Returns the exit code."""
    not_saved = None
    if not already_saved:
        try:
            chute.save(ckpts, chute.wall_before + chute.wall_session, finished=dict(
                status=status, wall_session=chute.wall_session, steps_session=chute.steps_session))
        except Exception as err:
            not_saved = err
    try:
        runfiles.write_result(out, chute.result(status), overwrite=bool(chute.p["overwrite"]))
    except runfiles.WriteFailure as err:
        print(f"chute.py: {err}; {ckpts.what_is_kept(not_saved)}", file=sys.stderr, flush=True)
        return EXIT_UNWRITTEN
    if chute.failure is None and chute.p["saveScene"]:
        try:
            state.save_scene(h5schema.final_scene(out))
        except Exception as err:                   # the result holds the final state (/final)
            print(f"chute.py: warning: final scene not saved ({err})", file=sys.stderr, flush=True)
    ckpts.remove()
    if chute.failure is None:
        print(f"complete: {out}", flush=True)
        return 0
    print(f"chute.py: run stopped: {chute.failure}; what was measured is in {out}",
          file=sys.stderr, flush=True)
    return EXIT_BROKEN


if __name__ == "__main__":
    try:
        code = main(sys.argv[1:])
    finally:
        release_all()               # no <out>.lock is left behind, whatever the exit
    utils.waitIfBatch()
    sys.exit(code)
