"""Running many jobs: campaign tables and their cost, sittings, the local queue and SLURM, and
the logic of each campaign command (campaigns/<name> is its options and one call here: run
tablerun, friction lawrounds, reproduce studysteps, ramps rampjobs, keep keeping, status and
aggregate folders, estimate estimate; what the drivers share, driver).
Imports every layer below it (physics, run, study), none above."""
