"""One chute run: a bidisperse layer of disks flowing down a rough incline, headless.

    yade -n -x yade_scripts/chute.py [NAME=VALUE ...]          # names: lib/params.py, README
    yade-batch TABLE yade_scripts/chute.py                     # table columns: the same names

Builds a one-particle-thick periodic chute of spheres constrained to the xy plane (dynamically 2D
disks), a rough bed of fixed disks clumped into one body, YADE's frictional viscoelastic law
calibrated to the restitution e, deposits the grains at random without overlap or velocity and
lets them flow under gravity g (sin theta, -cos theta). A PyRunner samples the state every
``sampleEvery``: time series always, profiles over the last ``tAvg``. Writes one HDF5 file
(lib/h5schema.py) atomically. Exit codes: 0 complete (steady or not), 2 refused before anything
was built, 3 stopped as numerically broken (the file says why and keeps what was measured),
4 interrupted by SIGTERM/SIGINT (a checkpoint was written at the end of the current chunk;
``resume=1`` continues).
"""
import json
import math
import os
import subprocess
import sys
import time

# Under ``yade -x`` __file__ is /usr/bin/yade; the script path is sys.argv[0].
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(sys.argv[0])))
sys.path.insert(0, ROOT)

import numpy as np  # noqa: E402
from yade import O, PyRunner, utils  # noqa: E402
from yade.config import version as yade_version  # noqa: E402

from lib import batch, contact, h5schema, monitor, params, rheology, scene, summary  # noqa: E402
from lib.runcontrol import hold_lock, stop_on_signal  # noqa: E402
from lib import steady as steady_state  # noqa: E402
from lib.profiles import ProfileAccumulator, widen_errors  # noqa: E402
from yade_scripts import build, state  # noqa: E402

EXIT_REFUSED, EXIT_BROKEN, EXIT_INTERRUPTED = 2, 3, 4


def read_params(argv):
    """CLI NAME=VALUE pairs, then a yade-batch table line if any, validated against lib.params."""
    over = params.parse_cli(argv)
    utils.readParamsFromTable(noTableOk=True, unknownOk=True, **params.defaults(over))
    from yade.params import table
    return params.validate({k: getattr(table, k) for k in table.__all__})


def git_commit():
    try:
        rev = subprocess.run(["git", "-C", ROOT, "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "-C", ROOT, "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return (rev or "unknown") + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


class Chute:
    """The run's state: parameters, calibration, accumulators and bookkeeping.

    ``tick()`` is the PyRunner callback; ``run()`` advances to tEnd (or, with detectSteady=1, until
    the steady average is precise enough) with progress lines and checkpoints; ``result()``
    assembles the h5schema.Run.

    Averaging: with detectSteady=0, over [tEnd - tAvg, tEnd]. With detectSteady=1, frames are kept from
    the start of the steady-state test span; once lib.steady finds no trend over the last
    3 steadyWindow, averaging starts at t_steady = t - 3 steadyWindow and the run stops when
    the relative error of <I_D> is at most ``precision`` after at least tAvg of averaging. A
    run that never becomes steady is averaged over its last tAvg and marked 'not steady'.
    """

    STATE = ("overlap_warned", "t_steady", "precision_reached")   # saved in checkpoints

    def __init__(self, p, cal, cell, meta):
        self.p, self.cal, self.cell, self.meta = p, cal, cell, meta
        self.ids, self.large = state.grain_ids()
        self.acc = ProfileAccumulator(scene.profile_edges(p))
        self.series = {name: [] for name in h5schema.TIMESERIES}
        self.failure = None
        self.overlap_warned = False
        self.t_steady = None
        self.precision_reached = False
        self.wall_before = 0.0          # wall time of earlier sessions (resumed runs)
        self.interrupted = None         # name of the signal that asked the run to stop
        self.finished = False           # tEnd or the precision reached (a signal then changes nothing)

    def t_avg_from(self):
        """Start of the averaging window (t0)."""
        if self.p["detectSteady"]:
            return self.t_steady if self.t_steady is not None else O.time - self.p["tAvg"]
        return self.p["tEnd"] - self.p["tAvg"]

    # --- sampling (PyRunner)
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
        if self.p["detectSteady"] or snap.t >= self.t_avg_from() - 1e-9:
            self.acc.add(snap)

    # --- between chunks
    def check(self):
        """Steady-state test, precision test and rigid-limit warning (after each chunk)."""
        p, t_now = self.p, O.time
        ts = {k: np.asarray(v, float) for k, v in self.series.items()}
        h = float(np.mean(ts["h_flow"][-10:])) if len(ts["h_flow"]) else 1.0
        watched = {"vx_mean": (ts["vx_mean"], None), "ekin": (ts["ekin"], None),
                   "h_flow": (ts["h_flow"], h), "y_large": (ts["y_large"], h)}
        w = p["steadyWindow"]
        if (p["detectSteady"] and self.t_steady is not None and t_now - self.t_steady >= 6 * w
                and not steady_state.still_steady(ts["t"], watched, self.t_steady, t_now,
                                                  p["steadyTol"])):
            print(f"steady state since t={self.t_steady:.5g} lost at t={t_now:.5g} (a trend "
                  f"over the whole averaging window): averaging starts again", flush=True)
            self.t_steady, self.precision_reached = None, False
        if (p["detectSteady"] and t_now >= w
                and steady_state.is_stopped(ts["vx_mean"][ts["t"] >= t_now - w - 1e-9])):
            # a static pile: its creep decays smoothly towards 0, which a trend test relative to
            # a vanishing mean never accepts (or accepted with the deceleration inside the
            # span), and <I_D> = 0 has no relative precision: one still window decides, and
            # the pile is what is averaged
            self.t_steady = max(self.t_steady or 0.0, t_now - w)
            self.precision_reached = True
            print(f"the layer has stopped (mean v_x < {steady_state.STOPPED_VX:g} over the last "
                  f"{w:g} t0): done", flush=True)
            return
        if p["detectSteady"] and self.t_steady is None:
            if steady_state.is_steady(ts["t"], watched, t_now, w, p["steadyTol"]):
                self.t_steady = t_now - 3 * w
                print(f"steady since t={self.t_steady:.5g} (no trend over {3 * w:g} t0)", flush=True)
            else:                       # frames older than any possible window are not needed
                self.acc.drop_before(t_now - max(3 * w, p["tAvg"]) - p["sampleEvery"])
        if p["detectSteady"] and self.t_steady is not None and t_now - self.t_steady >= p["tAvg"] - 1e-9:
            # errors widened for the flow's slow drifts, as every reader of the result sees them
            pr = widen_errors(self.acc.result(p["nBlocks"], t_from=self.t_steady),
                              ts["t"], ts["vx_mean"])
            fp = rheology.flow_point(pr, p["Dr"])
            rel = fp.I_D_err / abs(fp.I_D) if fp.I_D else math.inf
            if rel <= p["precision"]:
                self.precision_reached = True
                print(f"<I_D> = {fp.I_D:.4g} +- {fp.I_D_err:.2g} (relative {rel:.3g} <= "
                      f"precision={p['precision']:g}): done", flush=True)
        averaging = self.t_steady is not None if p["detectSteady"] else t_now >= self.t_avg_from()
        if len(ts["t"]) and not self.overlap_warned and averaging:
            # the paper's rigid limit bounds the typical deformation; the largest overlap (a
            # collision in a fast flow) is ~30 times the mean and is recorded, not judged
            ov = ts["mean_overlap"][ts["t"] >= self.t_avg_from() - 1e-9]
            if len(ov) and ov.mean() > p["overlapWarn"]:
                self.overlap_warned = True
                print(f"WARNING: mean overlap {ov.mean():.3g} d_s > overlapWarn={p['overlapWarn']:g} "
                      f"while averaging: outside the paper's rigid limit (raise kn)", flush=True)

    # --- driving
    def run(self, ckpt):
        p = self.p
        t_end = p["tEnd"]
        n_total = int(round(t_end / O.dt))
        chunk = max(int(round(p["progressEvery"] * n_total)), 1)
        wall0 = time.time()
        t0 = O.time
        last_ckpt = wall0
        while (O.iter < n_total and self.failure is None and not self.precision_reached
               and self.interrupted is None):
            O.run(min(chunk, n_total - O.iter), True)
            if self.failure is None:
                self.check()
            s = self.series
            print(monitor.progress_line(O.time, t_end, time.time() - wall0, t0,
                                        s["vx_mean"][-1] if s["vx_mean"] else 0.0,
                                        max(s["max_overlap"]) if s["max_overlap"] else 0.0),
                  flush=True)
            if self.failure is None and (self.interrupted is not None
                                         or time.time() - last_ckpt > p["ckptEvery"]):
                ckpt.save(self, self.wall_before + time.time() - wall0)
                last_ckpt = time.time()
        self.wall_session = time.time() - wall0
        self.steps_session = O.iter - self.iter_start
        self.finished = O.iter >= n_total or self.precision_reached

    def result(self, status):
        p = self.p
        ts = {k: np.asarray(v, float) for k, v in self.series.items()}
        t_from = self.t_avg_from()
        profiles = None
        if np.sum(np.asarray(self.acc.times) >= t_from - 1e-9) >= p["nBlocks"]:
            profiles = self.acc.result(p["nBlocks"], t_from=t_from)
        h_meas, nu_bulk = (rheology.flow_height(profiles.edges, profiles.nu) if profiles
                           else (math.nan, math.nan))
        steady, drift = steady_state.steadiness(ts["t"], ts["vx_mean"], t_from, p["nBlocks"])
        if p["detectSteady"]:           # the detector's verdict replaces the halves comparison
            steady = "steady" if self.t_steady is not None else "not steady"
        in_avg = ts["t"] >= t_from - 1e-9
        if (steady == "steady" and in_avg.any()
                and steady_state.is_stopped(ts["vx_mean"][in_avg])):
            steady = "stopped"              # stationary, but a static pile, not a flow
        wall = self.wall_before + self.wall_session
        attrs = dict(p)
        attrs.update(self.meta)
        attrs.update(
            status=status, steady=steady, vx_drift=drift,
            t_steady=self.t_steady if self.t_steady is not None else math.nan,
            t_avg_from=t_from, precision_reached=int(self.precision_reached),
            dt=self.cal.dt, t_c=self.cal.t_c, kn_contact=self.cal.kn, ks_contact=self.cal.ks,
            cn=self.cal.cn, cn_paper=self.cal.cn_paper,
            e_measured=json.dumps({k: [self.cal.e_mean[k], self.cal.e_std[k], self.cal.e_min[k],
                                       self.cal.e_max[k]] for k in contact.PAIR_KINDS}),
            N_s=int(np.sum(~self.large)), N_l=int(np.sum(self.large)),
            H_measured=h_meas, nu_bulk=nu_bulk,
            overlap_max=float(np.max(ts["max_overlap"])) if len(ts["t"]) else math.nan,
            overlap_mean=float(np.mean(ts["mean_overlap"])) if len(ts["t"]) else math.nan,
            overlap_max_avg=float(np.max(ts["max_overlap"][in_avg])) if in_avg.any() else math.nan,
            t_reached=O.time, steps=int(O.iter), wall_time=wall,
            particle_steps_per_s=(len(self.ids) * self.steps_session / self.wall_session
                                  if self.wall_session > 0 else math.nan),
            rigid_limit=("ok" if not self.overlap_warned else
                         f"exceeded: mean overlap > overlapWarn={p['overlapWarn']:g} while averaging"),
            yade_version=str(yade_version), git_commit=git_commit())
        run = h5schema.Run(attrs=attrs, profiles=profiles, timeseries=ts,
                           final=state.read_start() if status == "complete" else None)
        run.summary = dict(summary.flow_summary(run), error_model=summary.ERROR_MODEL)
        return run


class Checkpoint:
    """A scene (O.save) plus a sidecar .npz with the Chute's accumulators, next to ``out``.

    Two files cannot be replaced at once, so the sidecar is the commit point: each save writes
    the scene under a new name (<stem>.ckpt-<iter>.yade.gz), then atomically replaces the
    sidecar (<stem>.ckpt.npz), which names its scene, and only then deletes older scenes. A
    kill at any moment leaves a sidecar whose scene exists; the sidecar also records O.iter,
    checked on load.
    """

    def __init__(self, out):
        self.stem = h5schema.result_stem(out)
        self.side = h5schema.checkpoint_sidecar(out)
        self.final = h5schema.final_scene(out)

    def _scene_name(self, it):
        return f"{self.stem}.ckpt-{it}.yade.gz"

    def _scenes(self):
        d = os.path.dirname(os.path.abspath(self.stem))
        base = os.path.basename(self.stem) + ".ckpt-"
        return [os.path.join(d, f) for f in os.listdir(d)
                if f.startswith(base) and f.endswith(".yade.gz")] if os.path.isdir(d) else []

    @property
    def scene(self):
        """The scene the sidecar names (for messages)."""
        try:
            with np.load(self.side) as z:
                return json.loads(str(z["info"]))["scene"]
        except (OSError, KeyError, ValueError):
            return self.stem + ".ckpt-*.yade.gz"

    def exists(self):
        return os.path.exists(self.side) or bool(self._scenes())

    def save(self, chute, wall):
        scene = self._scene_name(O.iter)
        O.save(scene)
        acc = {f"acc_{k}": v for k, v in chute.acc.state().items()}
        ser = {f"ts_{k}": np.asarray(v, float) for k, v in chute.series.items()}
        info = json.dumps(dict(p=chute.p, meta=chute.meta, cell=chute.cell.__dict__, wall=wall,
                               iter=O.iter, t=O.time, scene=scene,
                               **{k: getattr(chute, k) for k in chute.STATE}))
        tmp_side = self.side[:-4] + "-tmp.npz"
        np.savez(tmp_side, info=np.array(info), **acc, **ser)
        os.replace(tmp_side, self.side)                  # the commit point
        for old in self._scenes():
            if os.path.abspath(old) != os.path.abspath(scene):
                os.remove(old)
        print(f"checkpoint at t={O.time:.5g} -> {scene}", flush=True)

    def load(self, p):
        """Restore the scene; return (sidecar info, sidecar arrays).

        The physics must match the checkpoint's. The run length may change when that cannot
        mix windows: with detectSteady=0, tEnd and tAvg if averaging has not begun under the
        old or the new values; with detectSteady=1, tEnd (a cap) if it is still ahead.
        """
        with np.load(self.side) as z:
            arrays = {k: z[k] for k in z.files}
        info = json.loads(str(arrays.pop("info")))
        saved = params.defaults(info["p"])        # parameters added since keep their defaults
        O.load(info.get("scene", self.stem + ".ckpt.yade.gz"))   # older sidecars: fixed name
        if O.iter != info["iter"]:
            raise RuntimeError(f"checkpoint pair mismatch: scene at iter {O.iter}, sidecar "
                               f"{info['iter']}")
        changed = {k: (saved[k], p[k]) for k in p
                   if k not in params.BOOKKEEPING and saved[k] != p[k]}
        length = {k: changed.pop(k) for k in ("tEnd", "tAvg") if k in changed}
        if length:
            if p["detectSteady"]:
                ok = "tAvg" not in length and p["tEnd"] > O.time
            else:
                ok = O.time < min(saved["tEnd"] - saved["tAvg"], p["tEnd"] - p["tAvg"])
            if not ok:
                changed.update(length)
            else:
                print(f"resume: run length changed {length} (averaging not yet begun)", flush=True)
        if changed:
            raise params.ParamError(f"resume=1 with parameters that differ from the checkpoint "
                                    f"(saved, given): {changed}")
        return info, arrays

    def remove(self):
        for f in [self.side, self.stem + ".ckpt.yade.gz"] + self._scenes():
            if os.path.exists(f):
                os.remove(f)


def main(argv):
    import __main__
    try:
        p = read_params(argv)
        out = p["out"] or params.default_out(p)
        ckpt = Checkpoint(out)
        hold_lock(out)
        if os.path.exists(out) and not p["overwrite"]:
            differs = {}
            try:
                attrs = h5schema.read_run(out).attrs
                status = str(attrs.get("status", "unknown"))
                differs = batch.differing_params(attrs, p)
            except (OSError, ValueError, KeyError):
                status = "not a readable result"
            if p["resume"] and status == "complete" and differs:
                # same name, other physics: a default changed since it was made
                raise params.ParamError(f"out={out} is complete but was made with other "
                                        f"parameters (in it, now): {differs}; pass overwrite=1 "
                                        f"or another out")
            if p["resume"] and status == "complete":
                print(f"{out} is already complete: nothing to resume", flush=True)
                return 0
            raise params.ParamError(f"out={out} exists ({status}); pass overwrite=1 to replace it")
        if ckpt.exists() and not (p["resume"] or p["overwrite"]):
            raise params.ParamError(f"a checkpoint of this run exists ({ckpt.scene}); pass resume=1 "
                                    f"to continue it or overwrite=1 to start again")
        start = None
        if p["init"] and not p["resume"]:
            params.check_init(p, h5schema.read_run(p["init"]).attrs)
            start = h5schema.read_final(p["init"])      # schema 2: the arrays in the result
            if start is None and not os.path.exists(h5schema.final_scene(p["init"])):
                raise params.ParamError(f"init={p['init']}: it holds no final configuration "
                                        f"(schema 1) and its final scene "
                                        f"{h5schema.final_scene(p['init'])} is missing")
        cal = contact.calibrate(p["e"], p["kn"], p["ktkn"], p["dtFrac"], p["Dr"])
    except (params.ParamError, ValueError, OSError) as err:
        print(f"chute.py: refused: {err}", file=sys.stderr, flush=True)
        return EXIT_REFUSED

    print(f"chute: kn={cal.kn:g} cn={cal.cn:.5g} (paper zeta {cal.cn_paper:.5g}) t_c={cal.t_c:.5g} "
          f"dt={cal.dt:.5g}; e small-small {cal.e_mean['small-small']:.4f} "
          f"+- {cal.e_std['small-small']:.4f} over entry phases", flush=True)
    if p["resume"] and os.path.exists(ckpt.side):
        try:
            info, arrays = ckpt.load(p)
        except params.ParamError as err:
            print(f"chute.py: refused: {err}", file=sys.stderr, flush=True)
            return EXIT_REFUSED
        cell = scene.Cell(**info["cell"])
        chute = Chute(p, cal, cell, info["meta"])
        chute.acc = ProfileAccumulator.from_state(
            {k[4:]: v for k, v in arrays.items() if k.startswith("acc_")})
        chute.series = {k: list(arrays[f"ts_{k}"]) for k in h5schema.TIMESERIES}
        chute.wall_before = info["wall"]
        for k in Chute.STATE:
            setattr(chute, k, info.get(k, getattr(chute, k)))
        print(f"resumed from {ckpt.scene} at t={O.time:.5g}", flush=True)
    else:
        if p["init"]:
            if start is None:                       # a schema-1 result: its YADE scene file
                O.load(h5schema.final_scene(p["init"]))
                start = state.read_start()
            print(f"chute: starting from the final state of {p['init']} (t restarts at 0)", flush=True)
        cell, meta = build.chute_scene(p, cal, p["verletDist"], [
            PyRunner(command="chute_run.tick()", virtPeriod=p["sampleEvery"], label="sampler")],
            start=start)
        chute = Chute(p, cal, cell, meta)
        print(f"chute: {int(np.sum(~chute.large))} small + {int(np.sum(chute.large))} large grains, "
              f"{meta['N_bed']} bed disks, deposit nu={meta['nu_deposit']:.3f}, cell "
              f"{cell.lx:g} x {cell.ly:.4g} x {cell.lz:.3g}", flush=True)
    __main__.chute_run = chute                     # the PyRunner's command refers to it
    chute.iter_start = O.iter
    stop_on_signal(chute, "chute.py")     # checkpoint and exit 4 instead of losing work
    O.timingEnabled = bool(p["timing"])
    try:
        chute.run(ckpt)
    except Exception as err:                       # keep what was measured
        chute.failure = f"{type(err).__name__}: {err}"
        chute.wall_session = 0.0
        chute.steps_session = 0
    if p["timing"]:
        from yade import timing
        timing.stats()
    if chute.interrupted is not None and chute.failure is None and not chute.finished:
        print(f"chute.py: {chute.interrupted}: stopped at t={O.time:.5g} with a checkpoint; "
              f"resume=1 continues the run", file=sys.stderr, flush=True)
        return EXIT_INTERRUPTED
    status = "complete" if chute.failure is None else f"failed: {chute.failure}"
    h5schema.write_run(out, chute.result(status), overwrite=bool(p["overwrite"]))
    if chute.failure is None:
        O.save(ckpt.final)
        ckpt.remove()
        print(f"complete: {out}", flush=True)
        return 0
    print(f"chute.py: run stopped: {chute.failure}; what was measured is in {out}",
          file=sys.stderr, flush=True)
    return EXIT_BROKEN


if __name__ == "__main__":
    code = main(sys.argv[1:])
    utils.waitIfBatch()
    sys.exit(code)
