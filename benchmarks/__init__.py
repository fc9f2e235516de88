"""Benchmark scripts (run each as ``python benchmarks/NAME.py``); a package so tests can import their pure parts."""
