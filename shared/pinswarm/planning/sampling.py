"""Reproducible uniform draws for the planners.

``UniformStream`` wraps a ``numpy.random.Generator`` over an explicit ``PCG64(seed)`` bit generator and
turns its raw 64-bit outputs into doubles in [0, 1) as ``(raw >> 11) * 2**-53`` (the same mapping
``Generator.random`` uses). Going through ``random_raw`` relies only on the PCG64 bit stream, which numpy
guarantees to be stable across versions and platforms, not on ``Generator`` method internals. Draws
are taken in fixed-size rows (one row per planner iteration), fetched in blocks for speed; the block
size does not change the values, so the sequence is a pure function of the seed.
"""

from __future__ import annotations

import numpy as np

__all__ = ["UniformStream", "make_generator"]

_SCALE = 1.0 / 9007199254740992.0  # 2**-53


def make_generator(seed: int) -> np.random.Generator:
    """The planners' generator: ``Generator(PCG64(seed))`` (explicit, not ``default_rng``)."""
    return np.random.Generator(np.random.PCG64(int(seed)))


class UniformStream:
    """Rows of ``width`` uniform doubles in [0, 1), one row per call to :meth:`next_row`."""

    def __init__(self, rng: np.random.Generator, width: int, block: int = 256):
        self._bitgen = rng.bit_generator
        self._width = int(width)
        self._block = int(block)
        self._rows = np.empty((0, self._width))
        self._pos = 0

    def next_row(self) -> np.ndarray:
        """The next row (a view; do not keep it across calls)."""
        if self._pos >= self._rows.shape[0]:
            raw = self._bitgen.random_raw(self._block * self._width)
            vals = (raw >> np.uint64(11)).astype(np.float64) * _SCALE
            self._rows = vals.reshape(self._block, self._width)
            self._pos = 0
        row = self._rows[self._pos]
        self._pos += 1
        return row

    def next_rows(self, n: int) -> np.ndarray:
        """The next ``n`` rows (n, width), exactly the rows ``n`` calls of :meth:`next_row` would give."""
        n = int(n)
        if n <= 0:
            return np.empty((0, self._width))
        parts = []
        have = self._rows.shape[0] - self._pos
        if have > 0:
            take = min(have, n)
            parts.append(self._rows[self._pos : self._pos + take])
            self._pos += take
            n -= take
        if n > 0:
            raw = self._bitgen.random_raw(n * self._width)
            parts.append((raw >> np.uint64(11)).astype(np.float64).reshape(n, self._width) * _SCALE)
        return np.vstack(parts) if len(parts) > 1 else parts[0].copy()
