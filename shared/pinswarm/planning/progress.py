"""Group progress along a planned path, and the waypoint a group-aware operator serves (safe model).

The paper's operator advances the pin's waypoint when the pin reaches it; a wide group held back by an
obstacle can then hold its pin short of the waypoint for good. A group-aware operator measures the
*group's* progress instead: the arc length ``s`` of the point of the path nearest to the group's
centre, never decreasing, searched only a little ahead of the last progress so a path that doubles back
is not skipped. The waypoint served is the first one at least ``lookahead`` beyond that progress (the
last one, the goal, is held), so the pin is led ahead of the group as the group moves on.

All functions are pure and deterministic (elementwise float arithmetic).
"""

from __future__ import annotations

import numpy as np

__all__ = ["arc_lengths", "lookahead_index", "project_progress"]

SEARCH_AHEAD = 3.0  # m beyond the current progress in which the nearest path point is searched


def arc_lengths(waypoints: np.ndarray) -> np.ndarray:
    """Cumulative arc length (K,) of a polyline (K, 2), starting at 0."""
    w = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    if len(w) < 2:
        return np.zeros(len(w))
    seg = np.diff(w, axis=0)
    return np.concatenate([[0.0], np.cumsum(np.sqrt(seg[:, 0] ** 2 + seg[:, 1] ** 2))])


def project_progress(waypoints: np.ndarray, s: np.ndarray, point, progress: float, lookahead: float) -> float:
    """The new progress: the arc length of the path point nearest to ``point`` among the segments
    between ``progress`` - ``lookahead`` and ``progress`` + ``lookahead`` + ``SEARCH_AHEAD``, or the old
    progress if that is further."""
    w = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    if len(w) < 2:
        return float(progress)
    p = np.asarray(point, dtype=float)
    lo = max(int(np.searchsorted(s, progress - lookahead, side="right")) - 1, 0)
    hi = min(int(np.searchsorted(s, progress + lookahead + SEARCH_AHEAD, side="right")), len(w) - 1)
    a, b = w[lo:hi], w[lo + 1 : hi + 1]
    if len(a) == 0:
        return float(progress)
    d = b - a
    length2 = d[:, 0] ** 2 + d[:, 1] ** 2
    t = np.clip(
        ((p[0] - a[:, 0]) * d[:, 0] + (p[1] - a[:, 1]) * d[:, 1]) / np.where(length2 > 0, length2, 1.0), 0, 1
    )
    cx, cy = a[:, 0] + t * d[:, 0], a[:, 1] + t * d[:, 1]
    dist2 = (p[0] - cx) ** 2 + (p[1] - cy) ** 2
    j = int(np.argmin(dist2))
    at = float(s[lo + j] + t[j] * (s[lo + j + 1] - s[lo + j]))
    return max(float(progress), at)


def lookahead_index(s: np.ndarray, progress: float, lookahead: float) -> int:
    """The first waypoint index whose arc length is at least ``progress + lookahead`` (the last if
    none)."""
    i = int(np.searchsorted(s, progress + lookahead, side="left"))
    return min(i, len(s) - 1)
