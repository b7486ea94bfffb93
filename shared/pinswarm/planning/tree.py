"""A growable 2-D tree of vertices with parent links and a vectorised nearest-vertex query."""

from __future__ import annotations

import numpy as np

__all__ = ["Tree"]


class Tree:
    """Vertices stored in preallocated coordinate arrays; vertex 0 is the root (``parent == -1``)."""

    def __init__(self, root, capacity: int):
        cap = max(int(capacity), 1)
        self.x = np.empty(cap)
        self.y = np.empty(cap)
        self.parent = np.full(cap, -1, dtype=np.int64)
        self.x[0] = float(root[0])
        self.y[0] = float(root[1])
        self.size = 1

    def _grow(self) -> None:
        cap = 2 * self.x.shape[0]
        for name in ("x", "y"):
            old = getattr(self, name)
            new = np.empty(cap)
            new[: self.size] = old[: self.size]
            setattr(self, name, new)
        par = np.full(cap, -1, dtype=np.int64)
        par[: self.size] = self.parent[: self.size]
        self.parent = par

    def add(self, x: float, y: float, parent: int) -> int:
        """Append a vertex and return its index."""
        if self.size == self.x.shape[0]:
            self._grow()
        i = self.size
        self.x[i] = x
        self.y[i] = y
        self.parent[i] = parent
        self.size += 1
        return i

    def distances2(self, x: float, y: float) -> np.ndarray:
        """Squared distances (size,) from (x, y) to every vertex."""
        dx = self.x[: self.size] - x
        dy = self.y[: self.size] - y
        return dx * dx + dy * dy

    def nearest(self, x: float, y: float) -> tuple[int, float]:
        """Index of the nearest vertex (lowest index on ties) and its squared distance."""
        d2 = self.distances2(x, y)
        i = int(np.argmin(d2))
        return i, float(d2[i])

    def point(self, i: int) -> tuple[float, float]:
        return float(self.x[i]), float(self.y[i])

    def branch_indices(self, i: int) -> list[int]:
        """Vertex indices from the root to vertex ``i``."""
        idx = []
        while i >= 0:
            idx.append(i)
            i = int(self.parent[i])
        idx.reverse()
        return idx

    def branch(self, i: int) -> np.ndarray:
        """Vertices (L, 2) from the root to vertex ``i``."""
        idx = self.branch_indices(i)
        return np.column_stack([self.x[idx], self.y[idx]])

    def points(self) -> np.ndarray:
        """All vertices (size, 2), in index order (a copy)."""
        return np.column_stack([self.x[: self.size], self.y[: self.size]])
