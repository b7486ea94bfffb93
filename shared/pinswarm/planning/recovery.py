"""Start recovery: the nearest valid point to an invalid start, found by a deterministic grid search.

During obstacle avoidance a group's pin is routinely *inside* the inflated obstacle (closer than r' to
an obstacle), so its position is an invalid start for the planner. :func:`recover_start` searches the
square grid ``start + (i, j) * resolution`` within ``radius`` and returns the valid candidate nearest to
the start (ties broken by ``(i, j)`` order, using exact integer distances), among candidates the start
can reach by a straight line that does not cross a wall and does not enter any circle that does not
already contain the start (so the recovery never "teleports" through a physical obstacle). The planner
then plans from that point and prepends the real start.
"""

from __future__ import annotations

import math

import numpy as np

from .collision import CollisionChecker

__all__ = ["RECOVERY_RADIUS", "RECOVERY_RESOLUTION", "recover_start"]

RECOVERY_RADIUS = 2.0
"""Default search radius (m): r' = 0.78 plus margin for a pin pushed slightly into an obstacle."""

RECOVERY_RESOLUTION = 0.05
"""Default grid resolution (m)."""


def _offsets(n: int) -> np.ndarray:
    """Integer offsets (i, j) with i^2 + j^2 <= n^2, sorted by (i^2 + j^2, i, j)."""
    r = np.arange(-n, n + 1)
    i, j = np.meshgrid(r, r, indexing="ij")
    i = i.ravel()
    j = j.ravel()
    d2 = i * i + j * j
    inside = d2 <= n * n
    i, j, d2 = i[inside], j[inside], d2[inside]
    order = np.lexsort((j, i, d2))
    return np.column_stack([i[order], j[order]])


def recover_start(
    start,
    checker: CollisionChecker,
    *,
    radius: float = RECOVERY_RADIUS,
    resolution: float = RECOVERY_RESOLUTION,
) -> tuple[float, float] | None:
    """Nearest valid, straight-line-reachable grid point around ``start``, or ``None`` within ``radius``."""
    sx, sy = float(start[0]), float(start[1])
    if checker.point_valid((sx, sy)):
        return sx, sy
    n = max(1, math.ceil(radius / resolution))
    off = _offsets(n).astype(float)
    cand = np.column_stack([sx + off[:, 0] * resolution, sy + off[:, 1] * resolution])
    ok = checker.points_valid(cand)
    if not ok.any():
        return None
    idx = np.flatnonzero(ok)
    cand = cand[idx]
    s = np.broadcast_to(np.array([sx, sy]), cand.shape)
    cd2, wd2 = checker.segment_distance2(s, cand)
    reach = np.ones(cand.shape[0], dtype=bool)
    if wd2.shape[1]:
        reach &= np.all(wd2 > 0.0, axis=1)
    if cd2.shape[1]:
        radii = np.asarray(checker.obstacles.circle_radii, dtype=float).reshape(1, -1)
        cc = np.asarray(checker.obstacles.circle_centers, dtype=float).reshape(-1, 2)
        ex = cc[:, 0] - sx
        ey = cc[:, 1] - sy
        contains_start = (ex * ex + ey * ey < radii[0] * radii[0])[None, :]
        reach &= np.all(contains_start | (cd2 >= radii * radii), axis=1)
    if not reach.any():
        return None
    k = int(np.argmax(reach))
    return float(cand[k, 0]), float(cand[k, 1])
