"""The final configuration of a schema-1 chute result, read from its YADE scene into an .npz.

    yade -n -x yade_scripts/final_arrays.py RESULT.h5 OUT.npz

Loads RESULT's <stem>.final.yade.gz and writes the grains, velocities, spins, bed and cell
height (lib.physics.scene.Start, via yade_scripts/state.read_start, the one reader of YADE state) with
lib.study.results.start_to_npz. Used by campaigns/keep to bring older results into schema 2.
Exit 0 on success, 2 if the scene is missing.
"""
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(sys.argv[0])))
sys.path.insert(0, ROOT)

from yade import O  # noqa: E402

from lib.run import h5schema  # noqa: E402
from lib.study import results  # noqa: E402
from yade_scripts import state  # noqa: E402


def main(argv):
    if len(argv) != 2:
        print("usage: final_arrays.py RESULT.h5 OUT.npz", file=sys.stderr)
        return 2
    scene_file = h5schema.final_scene(argv[0])
    if not os.path.exists(scene_file):
        print(f"final_arrays.py: {scene_file} is missing", file=sys.stderr)
        return 2
    O.load(scene_file)
    results.start_to_npz(argv[1], state.read_start())
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
