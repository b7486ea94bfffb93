"""Shared helpers for the planning tests (an independent, sampling-based collision oracle)."""

from __future__ import annotations

import hashlib

import numpy as np

from pinswarm.geometry import Bounds, Circle, ObstacleSet, Wall

BOUNDS = Bounds(0.0, 20.0, 0.0, 20.0)
INFLATE = 0.78


def eight_circles() -> ObstacleSet:
    return ObstacleSet(
        circles=(
            Circle((5.0, 5.0), 1.5),
            Circle((9.0, 9.0), 1.8),
            Circle((14.0, 6.0), 1.2),
            Circle((6.0, 14.0), 1.4),
            Circle((13.0, 13.5), 1.6),
            Circle((17.0, 10.0), 1.0),
            Circle((10.0, 17.0), 1.1),
            Circle((3.0, 10.0), 0.9),
        )
    )


def mixed_map() -> ObstacleSet:
    """Circles plus walls, with a wall that forces a detour."""
    return ObstacleSet(
        circles=(Circle((5.0, 5.0), 1.5), Circle((13.0, 13.0), 1.5), Circle((15.0, 5.0), 1.0)),
        walls=(Wall((0.0, 10.0), (14.0, 10.0)), Wall((8.0, 14.0), (8.0, 20.0))),
    )


def walled_off_goal() -> tuple[ObstacleSet, tuple[float, float]]:
    box = (
        Wall((15.0, 15.0), (19.5, 15.0)),
        Wall((19.5, 15.0), (19.5, 19.5)),
        Wall((19.5, 19.5), (15.0, 19.5)),
        Wall((15.0, 19.5), (15.0, 15.0)),
    )
    return ObstacleSet(circles=(Circle((8.0, 8.0), 2.0),), walls=box), (17.25, 17.25)


def dense_min_clearance(a, b, obstacles: ObstacleSet, bounds: Bounds, h: float = 0.005) -> tuple[float, bool]:
    """Sampled minimum clearance along segment a-b (endpoints included) and whether all samples are
    inside the bounds. Uses ``ObstacleSet.clearance`` (geometry.py), independent of planning.collision."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    n = max(2, int(np.ceil(np.linalg.norm(b - a) / h)) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    pts = a[None, :] * (1.0 - t) + b[None, :] * t
    tol = 1e-9  # interpolation rounding (e.g. a segment lying on the boundary)
    inside = bool(
        np.all((pts[:, 0] >= bounds.xmin - tol) & (pts[:, 0] <= bounds.xmax + tol))
        and np.all((pts[:, 1] >= bounds.ymin - tol) & (pts[:, 1] <= bounds.ymax + tol))
    )
    if obstacles.n_circles == 0 and obstacles.n_walls == 0:
        return float("inf"), inside
    return float(obstacles.clearance(pts).min()), inside


def assert_polyline_clear(points, obstacles: ObstacleSet, bounds: Bounds, inflate: float, checker) -> None:
    """Every segment is exactly valid (checker) and densely-sampled valid (independent oracle)."""
    pts = np.asarray(points, dtype=float)
    assert pts.ndim == 2 and pts.shape[1] == 2
    if pts.shape[0] >= 2:
        assert checker.segments_valid(pts[:-1], pts[1:]).all()
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        clearance, inside = dense_min_clearance(a, b, obstacles, bounds)
        assert inside
        assert clearance >= inflate - 1e-9, (a, b, clearance)


def digest(*arrays) -> str:
    h = hashlib.sha256()
    for arr in arrays:
        h.update(np.ascontiguousarray(arr, dtype=np.float64).tobytes())
    return h.hexdigest()
