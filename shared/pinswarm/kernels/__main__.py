"""``python -m pinswarm.kernels``: compile the tick kernels into the cache now (``make setup`` does)."""

from pinswarm.kernels.build import library_path

print(library_path())
