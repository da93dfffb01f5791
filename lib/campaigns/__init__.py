"""Running many jobs: campaign tables and their cost, sittings, the local queue and SLURM.
Imports every layer below it (physics, run, study), none above."""
