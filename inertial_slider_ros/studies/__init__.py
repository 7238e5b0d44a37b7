"""Studies of a device file: grid sweeps, fits to measured steps, and where they run.

- :mod:`.params`: the one table of changeable parameters (name -> device-file key,
  bounds, scale) and how a modified config is built from the raw YAML mapping.
- :mod:`.executor`: the executor interface (serial, local processes, Dask cluster).
- :mod:`.sweep`: grids of many parameters, cached results, CSV/parquet tables, plots.
- :mod:`.fit`: least-squares identification of device parameters from measured steps.
- :mod:`.cli`: the ``inertial-slider fit`` and ``sweep`` commands.
"""
