"""What one profile sample costs, part by part, against the simulation it samples.

    tools/yade -n -j 1 -x benchmarks/sampling.py [Dr=8 Sr=0.75 theta=17 H=30 init=RESULT.h5]

Builds the chute scene (from ``init`` if given, else the random deposit), runs 2 t0, then times,
over 40 samples 0.2 t0 apart: reading YADE's state (yade_scripts/state.py), the slab sums
(lib.physics.profiles.frame_sums), the consistent coarse-graining's fine-slab sums (lib.physics.cg.frame_sums),
and the 0.2 t0 of simulation between samples. Prints milliseconds per sample and the share of
the run each part takes at sampleEvery = 0.2 and 0.5 t0.
"""
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(sys.argv[0])))
sys.path.insert(0, ROOT)

import numpy as np  # noqa: E402
from yade import O  # noqa: E402

from lib.physics import cg, contact, params, profiles, scene  # noqa: E402
from lib.run import runfiles  # noqa: E402
from yade_scripts import build, state  # noqa: E402

N_SAMPLES, GAP = 40, 0.2


def main(argv):
    p = params.validate(params.defaults(params.parse_cli(argv)))
    cal = contact.calibrate(p["e"], p["kn"], p["ktkn"], p["dtFrac"], p["Dr"])
    init = runfiles.start_of_init(p)
    build.chute_scene(p, cal, p["verletDist"], [], start=init.value if init else None)
    ids, large = state.grain_ids()
    O.run(int(round(2.0 / O.dt)), True)
    edges = scene.profile_edges(p)
    fine = cg.fine_edges(edges)
    spent = {"read YADE state": 0.0, "slab sums": 0.0, "fine-slab sums (consistent)": 0.0,
             f"simulate {GAP:g} t0": 0.0}
    for _ in range(N_SAMPLES):
        t = time.perf_counter()
        O.run(int(round(GAP / O.dt)), True)
        spent[f"simulate {GAP:g} t0"] += time.perf_counter() - t
        t = time.perf_counter()
        snap = state.read_state(ids, large)
        spent["read YADE state"] += time.perf_counter() - t
        t = time.perf_counter()
        profiles.frame_sums(snap, edges)
        spent["slab sums"] += time.perf_counter() - t
        t = time.perf_counter()
        cg.frame_sums(snap, fine)
        spent["fine-slab sums (consistent)"] += time.perf_counter() - t
    sim = spent[f"simulate {GAP:g} t0"] / N_SAMPLES / GAP         # s per t0
    print(f"{len(ids)} grains, {len(snap.c_force)} contacts, {len(edges) - 1} bins, "
          f"{len(fine) - 1} fine slabs; simulation {sim:.3f} s per t0")
    for name, s in spent.items():
        ms = 1e3 * s / N_SAMPLES
        share = {every: (ms / 1e3 / every) / (sim + ms / 1e3 / every) for every in (0.2, 0.5)}
        print(f"{name:32s} {ms:8.2f} ms per sample" + ("" if name.startswith("simulate") else
              f"   share of a run sampled every 0.2 t0: {share[0.2]:.1%}, every 0.5 t0: "
              f"{share[0.5]:.1%}"))


if __name__ == "__main__":
    main(sys.argv[1:])
    sys.exit(0)
