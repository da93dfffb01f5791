#!/usr/bin/python3
"""Speed-up of a default run over the straightforward script of the same scene.

    benchmarks/speedup.py STRAIGHT.h5 SHORT.h5 FULL.h5 [--t-fixed 2000]

STRAIGHT.h5 and SHORT.h5 are the same scene over the same short stretch from the same deposit,
by benchmarks/straightforward.py and by chute.py at the defaults (detectSteady=0, same tEnd),
run one after the other on one core: their wall-time ratio per simulated t0 is the per-step
saving (step, stiffness, collider, sampling). FULL.h5 is a whole default run (steady
detection, stop at the precision). The straightforward script has no detection, so it must be
given a fixed length: the speed-up is quoted for a length equal to the default run's (the
most favourable case for the straightforward script: it would have to know when to stop) and
for --t-fixed (a generous fixed length, what such a script is usually given). With --shared,
FULL.h5 ran next to other jobs and its own wall time is not comparable: it is estimated as its
simulated time times SHORT's wall time per t0 (the flowing state's cost, measured on the same
core as STRAIGHT).
"""
import argparse
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from lib.run import h5schema  # noqa: E402


def wall_per_t0(path):
    a = h5schema.read_run(path).attrs
    return float(a["wall_time"]) / float(a["tEnd"] if "t_reached" not in a else a["t_reached"]), a


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("straight")
    ap.add_argument("short")
    ap.add_argument("full")
    ap.add_argument("--t-fixed", type=float, default=2000.0)
    ap.add_argument("--shared", action="store_true",
                    help="FULL.h5 shared its core: estimate its wall time from SHORT's cost per t0")
    a = ap.parse_args(argv)
    w_sf, a_sf = wall_per_t0(a.straight)
    w_short, a_short = wall_per_t0(a.short)
    full = h5schema.read_run(a.full).attrs
    t_full, wall_full = float(full["t_reached"]), float(full["wall_time"])
    if a.shared:
        wall_full = w_short * t_full
    per_t0 = w_sf / w_short
    print(f"straightforward: {w_sf:.3g} s/t0 ({a_sf['particle_steps_per_s']:.3g} particle-steps/s, "
          f"dt = {a_sf['dt']:.3g}); default: {w_short:.3g} s/t0 "
          f"({a_short['particle_steps_per_s']:.3g} particle-steps/s, dt = {a_short['dt']:.3g})")
    print(f"per simulated t0: {per_t0:.1f}x")
    how = " (estimated: --shared)" if a.shared else ""
    print(f"default run: {t_full:.0f} t0 in {wall_full:.0f} s{how} ({full['steady']}); the straightforward "
          f"script over the same {t_full:.0f} t0: {w_sf * t_full:.0f} s -> {w_sf * t_full / wall_full:.1f}x; "
          f"over a fixed {a.t_fixed:g} t0: {w_sf * a.t_fixed:.0f} s -> {w_sf * a.t_fixed / wall_full:.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
