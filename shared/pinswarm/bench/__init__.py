"""Benchmarks: synthetic scenarios and in-process measurements (see `pinswarm bench`)."""
