"""Parameter sweeps: a grid of runs of one case on a Dask cluster (``rbcsph sweep``; docs/sweeps.md).

One module a job: ``spec`` (the grid from ``--vary`` / a ``[sweep]`` table, checked before
anything starts), ``member`` (one member run, executed on a Dask worker as its own
``python -m rbcsph`` process), ``launch`` (that process's entry point), ``results`` (a
member's table row), ``state`` (the sweep's state file), ``cluster`` (a LocalCluster or a
scheduler address), ``engine`` (submission, signals, progress), ``table`` and ``plots`` (the
results), ``command`` (the subcommand's arguments).

Importing this package imports neither Dask nor Taichi: the CLI builds its parser from
``command`` and the engine imports ``distributed`` only when a sweep starts.
"""
