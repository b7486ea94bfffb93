"""``python -m pinswarm.kernels [--rebuild]``: compile the tick kernels into their cache now (``make
setup`` does), and print the module's path; ``--rebuild`` recompiles (after a compiler upgrade)."""

import sys

from pinswarm.kernels.build import library_path

print(library_path(rebuild="--rebuild" in sys.argv[1:]))
