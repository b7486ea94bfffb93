"""A toy pin-selection method, registered from this one file: the member of highest id is the pin.

Loaded by a scenario with ``plugins = ["<this file>"]``; nothing else in the repository knows it.
"""

import numpy as np

from pinswarm.network.pins import PIN_SELECTIONS, PinMethod


def highest_id(a, ids, rng, horizon) -> int:
    return int(np.max(ids))


PIN_SELECTIONS.register(PinMethod("toy_highest", dense=highest_id, description="the highest member id"))
