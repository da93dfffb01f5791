"""The straightforward YADE script of the chute scene, as a user with common settings writes it.

    tools/yade -n -j 1 -x benchmarks/straightforward.py [theta=20 Sr=0 Dr=1 H=30 tEnd=1500
        tAvg=500 seed=1 out=runs/bench/straight.h5]

The baseline of the speed benchmark: the same physics as yade_scripts/chute.py
(disks, clumped rough bed, the calibrated viscoelastic law, kn = 1e5) but the common settings:
dt = t_c/50 (t_c the small-small contact time), the collider's default verletDist (half the
smallest radius), a PyRunner every 100 steps that copies the whole scene with Python loops,
no steady-state detection: a fixed, generous run length with averaging over its last tAvg.
The scene is built by the same lib functions, so both scripts simulate the same grains; the
samples are reduced with lib.physics.profiles at the end and written with lib.run.h5schema, so that
benchmarks compare like with like.
"""
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(sys.argv[0])))
sys.path.insert(0, ROOT)

import numpy as np  # noqa: E402
from yade import O, PyRunner  # noqa: E402

from lib.physics import contact, params, scene  # noqa: E402
from lib.run import h5schema, monitor  # noqa: E402
from lib.physics.steady import steadiness  # noqa: E402
from lib.physics.profiles import ProfileAccumulator  # noqa: E402
from yade_scripts import build, state  # noqa: E402

DEFAULTS = dict(theta=20.0, Sr=0.0, Dr=1.0, H=30.0, tEnd=1500.0, tAvg=500.0, seed=1,
                out="runs/bench/straightforward.h5")
DT_FRAC, KN, SAMPLE_ITER = 0.02, 1e5, 100


def main(argv):
    over = params.parse_cli(argv)
    p = params.validate(params.defaults(dict(
        {k: v for k, v in DEFAULTS.items()}, **over, kn=KN, dtFrac=DT_FRAC, detectSteady=0, verletDist=0.2,
        sampleEvery=0.01)))   # unused here: this script samples every SAMPLE_ITER steps
    cal = contact.calibrate(p["e"], p["kn"], p["ktkn"], p["dtFrac"], p["Dr"])
    frames = []

    def sample():
        frames.append(state.read_state(*state.grain_ids()))   # ids looked up every time

    import __main__
    __main__.sample = sample
    # the collider's default sweep distance: half the smallest radius (verletDist=-0.5)
    build.chute_scene(p, cal, -0.5, [PyRunner(command="sample()", iterPeriod=SAMPLE_ITER)])
    n_grains = len(state.grain_ids()[0])
    n = int(round(p["tEnd"] / O.dt))
    wall0 = time.time()
    O.run(n, True)
    wall = time.time() - wall0
    acc = ProfileAccumulator(scene.profile_edges(p))
    series = {k: [] for k in h5schema.TIMESERIES}
    for f in frames:
        for k, v in monitor.frame_scalars(f).items():
            series[k].append(v)
        if f.t >= p["tEnd"] - p["tAvg"]:
            acc.add(f)
    steady, drift = steadiness(series["t"], series["vx_mean"], p["tEnd"] - p["tAvg"],
                                       p["nBlocks"])
    attrs = dict(p, status="complete", steady=steady, vx_drift=drift, dt=cal.dt, t_c=cal.t_c,
                 wall_time=wall, steps=n, t_reached=O.time, particle_steps_per_s=n_grains * n / wall,
                 t_avg_from=p["tEnd"] - p["tAvg"], script="benchmarks/straightforward.py")
    h5schema.write_run(p["out"], h5schema.Run(attrs=attrs, profiles=acc.result(p["nBlocks"]),
                                              timeseries={k: np.asarray(v) for k, v in series.items()}),
                       overwrite=True)
    print(f"straightforward: {n} steps, {n_grains} grains, wall {wall:.1f} s, "
          f"{n_grains * n / wall:.3g} particle-steps/s -> {p['out']}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
