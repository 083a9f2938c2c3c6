"""Sweeps and studies: many independent campaigns planned, run (dask) and resumed."""
