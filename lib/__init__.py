"""Shared library of the bidisperse-chute study (numpy, scipy, h5py only; never imports YADE).

Reduced units throughout: lengths in d_s, times in t0 = sqrt(d_s/g), velocities in sqrt(g d_s),
masses in rho d_s^2 (rho = areal density of the disks), stresses in rho g d_s (2D, per unit
length), forces in rho g d_s^2.

Layers, each importing only those before it (tests/test_layers.py): physics (the paper's
formulas on arrays), run (one run: its policy, files and record), study (many runs: the
catalogue of results, the friction-law methods and plans), campaigns (tables, cost, sittings,
SLURM), reports (the generated docs' tables as data).
"""
