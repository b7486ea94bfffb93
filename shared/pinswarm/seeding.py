"""Seed derivation: every random draw in a run comes from the scenario seed through named child streams.

``child_seed(seed, "operator", 2, 5)`` is a stable 63-bit integer (independent of PYTHONHASHSEED and of the
process computing it), so two wirings that derive the same name draw the same numbers.
"""

from __future__ import annotations

import zlib

import numpy as np


def _key(part: object) -> int:
    if isinstance(part, bool):
        return int(part)
    if isinstance(part, int | np.integer):
        return int(part) & 0xFFFFFFFF
    return zlib.crc32(str(part).encode("utf-8"))


def child_seed(seed: int, *names: object) -> int:
    """A deterministic integer seed for the stream named ``names`` under ``seed``."""
    ss = np.random.SeedSequence(entropy=int(seed), spawn_key=tuple(_key(n) for n in names))
    lo, hi = (int(w) for w in ss.generate_state(2, dtype=np.uint32))
    return (lo | (hi << 32)) & ((1 << 63) - 1)


def child_rng(seed: int, *names: object) -> np.random.Generator:
    """A numpy Generator for the stream named ``names`` under ``seed``."""
    return np.random.default_rng(child_seed(seed, *names))
