"""The ``pinswarm`` command line.

BLAS threads are pinned to one before numpy loads: the small dense eigenproblems of pin selection and
splitting run 20-60x slower with a multithreaded BLAS on a busy 2-core machine (measured).
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
