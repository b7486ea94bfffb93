"""The studies' defaults that the CLI's parser shows (``pinswarm experiment ... --help``), in a module
that imports nothing heavy: building the parser of every ``pinswarm`` command reads them, and must not
load the study modules (numpy, the engine, scipy.stats) to do so. The study modules re-export them.
"""

from __future__ import annotations

import os

#: pin-selection: the first this many iterations rerun under each variant (``--sensitivity-runs``).
DEFAULT_SENSITIVITY_RUNS = 15  # keeps the default run near 2 minutes on 2 cores (docs/experiments.md)
#: navigation: seeds of the study (``--runs``).
NAVIGATION_RUNS = 20
#: missions: the map families, the models compared, and the default / smoke-set sizes.
FAMILIES = ("circles", "corridor", "gap", "trap", "slalom", "mixed")
MISSION_MODELS = ("safe", "paper", "informed")
DEFAULT_MISSIONS = 200
DEFAULT_INFORMED = 48  # informed flocking runs the first this many missions (the time budget; docs)
QUICK_MISSIONS = 6


def default_jobs() -> int:
    """Every core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)
