"""The study over many runs: what each result is and how it is used (aggregation, the
friction-law methods and the laws they measure (catalogue, frictionmethods, laws), replicas,
benchmarks) and the tables it writes, as data the docs render (datatable, reports, consistent,
lawreports, replicareports). Imports lib.physics and
lib.run."""
