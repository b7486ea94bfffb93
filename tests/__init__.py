"""The test suite (a package, so that tests/distributed never shadows the dask `distributed` package)."""
