"""ParaView files of a run's frames: a .pvd time series of .vtp files, one point per disk.

    python3 analysis/export_vtk.py RUN.h5 --out DIR [--every K] [--overwrite]

RUN.h5 is a chute result with frames (``framesEvery`` > 0). Writes DIR/<run>.pvd and, per kept
frame, DIR/<run>_<k>.vtp (VTK XML PolyData, ASCII; lib.run.vtkxml): points (x, y, 0) in d_s with
the point data radius (d_s), species (0 small, 1 large), velocity (3-vector, sqrt(g d_s)) and
spin (omega_z, 1/t0); the bed as DIR/<run>_bed.vtp (species 2, at rest). Open the .pvd in
ParaView and draw the disks with a Glyph filter (docs/method.md).

Refused in one line, exit 2, before anything is written: a file that is no readable chute
result, a result without frames, a DIR that holds this run's files already (without
``--overwrite``).
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

from lib.run import h5schema, inputs, vtkxml  # noqa: E402

EXIT_REFUSED = 2


def refuse(message):
    print(f"export_vtk.py: {message}", file=sys.stderr, flush=True)
    sys.exit(EXIT_REFUSED)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", help="chute result with frames (.h5)")
    ap.add_argument("--out", required=True, help="folder of the .pvd and .vtp files")
    ap.add_argument("--every", type=int, default=1, help="keep one frame in EVERY")
    ap.add_argument("--overwrite", action="store_true", help="replace this run's files in --out")
    a = ap.parse_args(argv)
    if a.every < 1:
        refuse(f"--every {a.every} must be at least 1")
    try:
        inputs.read_run(a.run)
    except inputs.BadInput as err:
        refuse(str(err))
    if not h5schema.has_frames(a.run):
        refuse(f"{a.run}: this result holds no frames (run it with framesEvery > 0, in t0)")
    stem = os.path.basename(h5schema.result_stem(a.run))
    pvd = os.path.join(a.out, stem + ".pvd")
    if os.path.isfile(a.out):
        refuse(f"--out {a.out} is a file, not a folder")
    if os.path.exists(pvd) and not a.overwrite:
        refuse(f"--out {a.out} holds {stem}.pvd already; pass --overwrite to replace it")
    fr = h5schema.read_frames(a.run, every=a.every)
    os.makedirs(a.out, exist_ok=True)
    entries = []
    for k in range(fr.n_frames):
        name = f"{stem}_{k:05d}.vtp"
        with open(os.path.join(a.out, name), "w") as f:
            f.write(vtkxml.vtp_text(fr.pos[k], fr.radius, fr.large, fr.vel[k], fr.omega[k]))
        entries.append((float(fr.t[k]), name))
    n_bed = len(fr.bed_x)
    with open(os.path.join(a.out, f"{stem}_bed.vtp"), "w") as f:
        f.write(vtkxml.vtp_text(np.column_stack([fr.bed_x, np.full(n_bed, -0.5)]), fr.bed_d / 2,
                                np.full(n_bed, 2), np.zeros((n_bed, 2)), np.zeros(n_bed)))
    with open(pvd, "w") as f:
        f.write(vtkxml.pvd_text(entries))
    print(f"wrote {pvd} ({fr.n_frames} frames of {len(fr.radius)} disks, t = {fr.t[0]:.4g} to "
          f"{fr.t[-1]:.4g} t0) and {stem}_bed.vtp")
    return 0


if __name__ == "__main__":
    sys.exit(main())
