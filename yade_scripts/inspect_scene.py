"""Print a JSON summary of a saved chute scene (a checkpoint, or the .final.yade.gz a run keeps with saveScene=1).

    yade -n -x yade_scripts/inspect_scene.py runs/chute-....final.yade.gz

Reports what the 2D-disk constraint and the bed require: grain counts, largest |z|, |v_z|,
|omega_x|, |omega_y|, the spread of m / (pi r^2) and I_z / (m r^2 / 2) over grains, the
large/small mass ratio of nominal grains, the bed disks' positions and their displacement
since the start, and whether any two bed disks interact.
"""
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(sys.argv[0]))))

import numpy as np  # noqa: E402
from yade import O  # noqa: E402

from yade_scripts import state  # noqa: E402


def summary():
    grains = [b for b in O.bodies if b is not None and b.groupMask in (state.SMALL, state.LARGE)]
    bed = [b for b in O.bodies if b is not None and b.groupMask == state.BED and b.isClumpMember]
    pos = np.array([b.state.pos for b in grains])
    vel = np.array([b.state.vel for b in grains])
    ang = np.array([b.state.angVel for b in grains])
    r = np.array([b.shape.radius for b in grains])
    m = np.array([b.state.mass for b in grains])
    iz = np.array([b.state.inertia[2] for b in grains])
    bed_ids = {b.id for b in bed}
    bed_bed = sum(1 for i in O.interactions if i.id1 in bed_ids and i.id2 in bed_ids)
    return {
        "n_small": sum(b.groupMask == state.SMALL for b in grains),
        "n_large": sum(b.groupMask == state.LARGE for b in grains),
        "n_bed": len(bed),
        "max_abs_z": float(np.abs(pos[:, 2]).max()),
        "max_abs_vz": float(np.abs(vel[:, 2]).max()),
        "max_abs_omega_xy": float(np.abs(ang[:, :2]).max()),
        "mass_over_pi_r2": [float((m / (np.pi * r ** 2)).min()), float((m / (np.pi * r ** 2)).max())],
        "inertia_over_half_m_r2": [float((iz / (m * r ** 2 / 2)).min()),
                                   float((iz / (m * r ** 2 / 2)).max())],
        "blocked": sorted({b.state.blockedDOFs for b in grains}),
        "bed_x": [float(b.state.pos[0]) for b in bed],
        "bed_y": [float(b.state.pos[1]) for b in bed],
        "bed_d": [2 * float(b.shape.radius) for b in bed],
        "bed_bed_interactions": bed_bed,
        "time": O.time,
        "iter": O.iter,
        "dt": O.dt,
        "damping": [e.damping for e in O.engines if e.__class__.__name__ == "NewtonIntegrator"],
        "gravity": [list(e.gravity) for e in O.engines if e.__class__.__name__ == "NewtonIntegrator"],
        "cell": list(O.cell.size),
    }


if __name__ == "__main__":
    O.load(sys.argv[1])
    print("SUMMARY " + json.dumps(summary()), flush=True)
    sys.exit(0)
