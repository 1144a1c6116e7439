"""Sweeps and Monte-Carlo studies (``ur5-hd sweep SPEC.yaml``): many runs of the simulate
pipeline over a grid and seeded random draws of config keys, on a local process pool or a
Dask cluster, into one table.

One concept per module: :mod:`~ur5_hd.sweep.spec` (the validated spec and its JSON Schema),
:mod:`~ur5_hd.sweep.expand` (runs from the spec), :mod:`~ur5_hd.sweep.run` (one run as a
row), :mod:`~ur5_hd.sweep.backends` (process pool, Dask), :mod:`~ur5_hd.sweep.table`
(results.parquet / results.csv, written atomically as rows finish; resume),
:mod:`~ur5_hd.sweep.figures` and :mod:`~ur5_hd.sweep.summary` (figures, summary.md),
:mod:`~ur5_hd.sweep.cli` (the command).
"""
