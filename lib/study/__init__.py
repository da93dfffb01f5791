"""The study over many runs: what each result is and how it is used (aggregation, the
friction-law methods and the laws they measure (catalogue, frictionmethods, laws), the two
plans of a law's first round (startplans), replicas, benchmarks). Imports lib.physics and
lib.run."""
