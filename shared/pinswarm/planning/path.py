"""Path post-processing: deterministic shortcut simplification, resampling into waypoints, length.

* :func:`shortcut` — greedy visibility shortcut: from the current vertex jump to the *farthest* later
  vertex whose straight segment is exactly collision-free (all later vertices are tested in one
  vectorised call); if none is visible keep the next vertex. No randomness, so the result is a pure
  function of the input path.
* :func:`resample` — waypoints every at most ``spacing`` metres *along* the polyline. Each polyline
  segment of length ``l`` is cut into ``ceil(l / spacing)`` equal pieces, so every polyline vertex is a
  waypoint (the chords never cut a corner: each waypoint segment lies on a checked segment), the first
  waypoint is the first vertex and the last waypoint is exactly the last vertex (the goal).
* :func:`path_length` — polyline length (``math.fsum`` of exactly rounded segment lengths).
"""

from __future__ import annotations

import math

import numpy as np

from .collision import CollisionChecker

__all__ = ["path_length", "resample", "shortcut"]


def path_length(points) -> float:
    """Length of the polyline through ``points`` (L, 2); 0.0 for fewer than two points."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if pts.shape[0] < 2:
        return 0.0
    d = pts[1:] - pts[:-1]
    return math.fsum(np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]).tolist())


def shortcut(path, checker: CollisionChecker) -> np.ndarray:
    """Greedy farthest-visible shortcut of ``path`` (L, 2); keeps the first and last vertex.

    The input's consecutive segments are assumed valid; every segment of the output is either one of
    them or was checked exactly by ``checker``.
    """
    pts = np.asarray(path, dtype=float).reshape(-1, 2)
    n = pts.shape[0]
    if n <= 2:
        return pts.copy()
    keep = [0]
    i = 0
    while i < n - 1:
        later = pts[i + 1 :]
        ok = checker.segments_valid(np.broadcast_to(pts[i], later.shape), later)
        visible = np.flatnonzero(ok)
        j = i + 1 + int(visible[-1]) if visible.size else i + 1
        keep.append(j)
        i = j
    return pts[keep].copy()


def resample(path, spacing: float = 1.0) -> np.ndarray:
    """Waypoints (K, 2) along ``path`` with consecutive spacing ``<= spacing`` (see module docstring).

    Zero-length segments (identical consecutive vertices) are skipped; a path that is a single point
    gives that one waypoint.
    """
    if not (spacing > 0.0 and math.isfinite(spacing)):
        raise ValueError(f"spacing must be a positive finite number, got {spacing!r}")
    pts = np.asarray(path, dtype=float).reshape(-1, 2)
    if pts.shape[0] == 0:
        return np.zeros((0, 2))
    out = [pts[:1]]
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        dx = b[0] - a[0]
        dy = b[1] - a[1]
        if dx == 0.0 and dy == 0.0:
            continue
        length = math.sqrt(dx * dx + dy * dy)  # may underflow to 0 for tiny segments: one piece
        pieces = max(1, math.ceil(length / spacing))
        if pieces > 1:
            frac = np.arange(1, pieces, dtype=float) / pieces
            out.append(np.column_stack([a[0] + dx * frac, a[1] + dy * frac]))
        out.append(b[None, :])
    wps = np.vstack(out)
    wps[-1] = pts[-1]
    return wps
