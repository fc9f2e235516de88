"""Batch work over many trials: the study catalogue, the runner (inline, process pool, Dask) and
the benchmark behind ``harps bench``."""
