"""The generated docs' tables as data, the top layer of lib: a table as typed columns and cells
(datatable), docs/study.md's sections (sections), the consistent fields and the law across
heights (consistent), the friction-law methods and laws (lawreports), docs/benchmark.md's
replicas (replicareports). analysis/ renders them as markdown. Imports every layer below:
lib.physics, lib.run, lib.study, lib.campaigns."""
