"""A theta ramp (the paper's Fig. 3b method): from a steady chute state, change the slope slowly
and measure one (<I_D>, <mu*>) point per short window.

    tools/yade -n -j 1 -x yade_scripts/ramp.py source=runs/a.h5 rate=0.01 thetaEnd=24 window=20

The source must be a complete chute result with a final configuration: its ``/final`` arrays
(schema 2), else its final scene <source>.final.yade.gz (schema 1). The scene is built from it
as chute.py's ``init=`` builds it (yade_scripts/build.chute_scene: the source's grains,
velocities and bed, new contacts), with the source run's mixture, contact law and time step;
times continue from the source's ``t_reached``. theta(t) = theta_0 + rate (t - t_0)
is applied to gravity every ``updateEvery`` steps. Each window of ``window`` t0 is sampled
every ``sampleEvery`` and summarised by lib.physics.rheology.flow_point (errors from ``nBlocks``
blocks inside the window). Parameters: lib/physics/params.py RAMP_SPEC. Result: lib/run/h5schema.py
write_ramp. Exit codes as chute.py: 0 complete, 2 refused, 3 numerically broken, 4 interrupted
by SIGTERM/SIGINT at the end of a window (in both of the last cases the windows so far are
written; a ramp has no checkpoint: it is run again), 5 the result could not be written (a
full disk, say; the message says why).
"""
import math
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(sys.argv[0])))
sys.path.insert(0, ROOT)

import numpy as np  # noqa: E402
from yade import O, NewtonIntegrator, PyRunner, Vector3  # noqa: E402

from lib.physics import contact, params, rheology, scene  # noqa: E402
from lib.run import h5schema, monitor, runfiles  # noqa: E402
from lib.physics.profiles import ProfileAccumulator  # noqa: E402
from lib.run.runcontrol import hold_lock, release_all, stop_on_signal  # noqa: E402
from yade_scripts import build, state  # noqa: E402

EXIT_REFUSED, EXIT_BROKEN, EXIT_INTERRUPTED, EXIT_UNWRITTEN = 2, 3, 4, 5


class Ramp:
    """Slope control and per-window sampling (``tick`` and ``turn`` are PyRunner callbacks)."""

    def __init__(self, p, src, edges, y_top_max, t_offset):
        self.p, self.src = p, src
        self.ids, self.large = state.grain_ids()
        self.edges = edges
        self.acc = ProfileAccumulator(edges)
        self.theta0, self.t0 = float(src["theta"]), O.time
        self.t_offset = t_offset        # t0: the source's time at its end (O.time restarts at 0)
        self.y_top_max = y_top_max
        self.points = {k.split("/")[1]: [] for k in h5schema.RAMP_DATASETS}
        self.vx, self.failure = [], None
        self.interrupted = None          # set by lib.run.runcontrol.stop_on_signal

    def theta(self, t):
        th = self.theta0 + self.p["rate"] * (t - self.t0)
        end = self.p["thetaEnd"]
        return min(th, end) if self.p["rate"] > 0 else max(th, end)

    def turn(self):
        th = math.radians(self.theta(O.time))
        self.newton.gravity = Vector3(math.sin(th), -math.cos(th), 0.0)

    def tick(self):
        snap = state.read_state(self.ids, self.large)
        problem = monitor.health_problem(snap, scene.BED_Y, self.y_top_max, self.src["overlapMax"])
        if problem:
            self.failure = problem
            O.pause()
            return
        self.acc.add(snap)
        self.vx.append(monitor.frame_scalars(snap)["vx_mean"])

    def close_window(self, t_start):
        """Summarise the window that began at ``t_start`` into one point; start a new one."""
        if self.acc.n_samples >= 2 * self.p["nBlocks"]:
            pr = self.acc.result(self.p["nBlocks"])
            fp = rheology.flow_point(pr, self.src["Dr"])
            t_mid = 0.5 * (t_start + O.time) + self.t_offset
            for k, v in dict(t=t_mid, theta=0.5 * (self.theta(t_start) + self.theta(O.time)),
                             I_D=fp.I_D, I_D_err=fp.I_D_err, mu_star=fp.mu, mu_star_err=fp.mu_err,
                             I=fp.I, D_central=fp.D, H_measured=fp.H, nu_bulk=fp.nu_bulk,
                             vx_mean=float(np.mean(self.vx))).items():
                self.points[k].append(v)
        self.acc = ProfileAccumulator(self.edges)
        self.vx = []


def source_start(source, src):
    """lib.physics.scene.Start of the end of a ramp's ``source=`` (attributes ``src``): its /final
    arrays, else (schema 1) its final YADE scene loaded and read; ParamError naming source=."""
    if src["status"] != "complete":
        raise params.ParamError(f"source={source} is not complete ({src['status']})")
    start = h5schema.read_final(source)
    if start is None:
        final = h5schema.final_scene(source)
        if not os.path.exists(final):
            raise params.ParamError(f"source={source} holds no final configuration (schema 1) "
                                    f"and its final scene {final} is missing")
        start = state.start_from_scene(final)
    return start


def main(argv):
    import __main__
    try:
        p = params.validate_ramp(params.parse_cli(argv, params.RAMP_SPEC))
        src = runfiles.read_result(p["source"], "source").attrs
        start = source_start(p["source"], src)
        if (p["thetaEnd"] - src["theta"]) * p["rate"] <= 0:
            raise params.ParamError(f"thetaEnd={p['thetaEnd']} is not in the direction of rate="
                                    f"{p['rate']} from the source's theta={src['theta']}")
        out = p["out"] or f"{p['source'][:-3]}-ramp{p['rate']:+g}-to{p['thetaEnd']:g}.h5"
        runfiles.check_out(out)
        hold_lock(out)
        if os.path.exists(out) and not p["overwrite"]:
            raise params.ParamError(f"out={out} exists; pass overwrite=1 to replace it")
        sp = params.defaults({s.name: src[s.name] for s in params.SPEC if s.name in src})
        cal = contact.calibrate(sp["e"], sp["kn"], sp["ktkn"], sp["dtFrac"], sp["Dr"])
    except (params.ParamError, ValueError, OSError, KeyError) as err:
        print(f"ramp.py: refused: {err}", file=sys.stderr, flush=True)
        return EXIT_REFUSED

    cell, _ = build.chute_scene(sp, cal, sp["verletDist"], [], start=start)
    ramp = Ramp(p, src, scene.profile_edges(src), cell.y_top_max, float(src["t_reached"]))
    ramp.newton = next(e for e in O.engines if isinstance(e, NewtonIntegrator))
    __main__.ramp_run = ramp
    O.engines = O.engines + [
        PyRunner(command="ramp_run.turn()", iterPeriod=p["updateEvery"], label="turn"),
        PyRunner(command="ramp_run.tick()", virtPeriod=p["sampleEvery"], label="rampSampler")]
    t_total = abs((p["thetaEnd"] - src["theta"]) / p["rate"])
    n_windows = max(int(round(t_total / p["window"])), 1)
    steps = int(round(p["window"] / O.dt))
    print(f"ramp: theta {src['theta']:g} -> {p['thetaEnd']:g} deg at {p['rate']:g} deg/t0: "
          f"{n_windows} windows of {p['window']:g} t0 from t={O.time + ramp.t_offset:.5g}",
          flush=True)
    wall0 = time.time()
    stop_on_signal(ramp, "ramp.py")          # keep the windows so far instead of losing them
    for k in range(n_windows):
        if ramp.interrupted:
            break
        t_start = O.time
        O.run(steps, True)
        if ramp.failure:
            break
        ramp.close_window(t_start)
        pts = ramp.points
        print(f"window {k + 1}/{n_windows}: theta={pts['theta'][-1]:.3f} I_D={pts['I_D'][-1]:.4g} "
              f"+- {pts['I_D_err'][-1]:.2g} mu*={pts['mu_star'][-1]:.4g} vx_mean={pts['vx_mean'][-1]:.4g} "
              f"wall {time.time() - wall0:.0f}s", flush=True)
    status = "complete" if ramp.failure is None else f"failed: {ramp.failure}"
    n_done = len(ramp.points["t"])
    if ramp.failure is None and ramp.interrupted and n_done < n_windows:
        status = f"interrupted by {ramp.interrupted} after {n_done} of {n_windows} windows"
    attrs = {s.name: src.get(s.name, s.default) for s in params.SPEC}
    attrs.update({f"ramp_{k}": v for k, v in p.items()}, status=status,
                 theta_start=float(src["theta"]), t_start=ramp.t0 + ramp.t_offset,
                 wall_time=time.time() - wall0,
                 dt=O.dt)
    try:
        runfiles.guarded_write(out, lambda: h5schema.write_ramp(
            out, attrs, ramp.points, overwrite=bool(p["overwrite"])), 1 << 20)
    except runfiles.WriteFailure as err:
        print(f"ramp.py: {err}; the ramp is lost (a ramp has no checkpoint): run it again",
              file=sys.stderr, flush=True)
        return EXIT_UNWRITTEN
    if ramp.failure:
        print(f"ramp.py: stopped: {ramp.failure}; points so far in {out}", file=sys.stderr)
        return EXIT_BROKEN
    if status != "complete":
        print(f"ramp.py: {status}; points so far in {out}", file=sys.stderr, flush=True)
        return EXIT_INTERRUPTED
    print(f"complete: {out}", flush=True)
    return 0


if __name__ == "__main__":
    try:
        code = main(sys.argv[1:])
    finally:
        release_all()               # no <out>.lock is left behind, whatever the exit
    sys.exit(code)
