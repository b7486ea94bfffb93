"""Waypoint following for the pin (or, in a minimal group, the virtual node).

The paper's trajectory is a sequence of waypoints about 1 m apart (§4) that the tracked point must
follow. :class:`WaypointFollower` decides *which* waypoint is the current reference: the index advances
while the tracked position is within ``acceptance_radius`` of the current waypoint, or is already closer
to the next waypoint than to the current one (a group pushed past a waypoint, e.g. by an obstacle or a
neighbouring group, is never steered back along its own path), and the last waypoint (the goal) is held.

``acceptance_radius`` (default 0.5 m, half the default 1 m waypoint spacing) is the distance at which
the current waypoint counts as reached (``<=``). Large enough that a tracked point that lags, or is
pushed aside by the obstacle term, still advances; at most half the spacing, so one position is within
the radius of two consecutive waypoints only where they are closer than 1 m (the short pieces next to
path corners), and then skipping ahead is harmless. One call may advance several indices.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["DEFAULT_ACCEPTANCE_RADIUS", "WaypointFollower", "path_velocity"]

DEFAULT_ACCEPTANCE_RADIUS = 0.5


@dataclass(frozen=True, eq=False)
class WaypointFollower:
    """Pure index-advancing rule over fixed waypoints (K, 2), K >= 1."""

    waypoints: np.ndarray
    acceptance_radius: float = DEFAULT_ACCEPTANCE_RADIUS
    _r2: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        wps = np.array(self.waypoints, dtype=float).reshape(-1, 2)
        if wps.shape[0] == 0:
            raise ValueError("WaypointFollower needs at least one waypoint")
        if not self.acceptance_radius >= 0.0:
            raise ValueError(f"acceptance_radius must be >= 0, got {self.acceptance_radius!r}")
        wps.setflags(write=False)
        object.__setattr__(self, "waypoints", wps)
        object.__setattr__(self, "_r2", float(self.acceptance_radius) ** 2)

    @property
    def last_index(self) -> int:
        return self.waypoints.shape[0] - 1

    def advance(self, index: int, tracked_position) -> int:
        """New current index: step forward while ``tracked_position`` is within the acceptance radius
        of the current waypoint; never beyond the last one, never backwards."""
        i = min(max(int(index), 0), self.last_index)
        px, py = float(tracked_position[0]), float(tracked_position[1])
        while i < self.last_index:
            d_here = (px - float(self.waypoints[i, 0])) ** 2 + (py - float(self.waypoints[i, 1])) ** 2
            d_next = (px - float(self.waypoints[i + 1, 0])) ** 2 + (py - float(self.waypoints[i + 1, 1])) ** 2
            # Advance when the current waypoint is reached, or when the next one is already closer
            # (the group was pushed past it): never steer a group backwards along its own path.
            if d_here > self._r2 and d_next >= d_here:
                break
            i += 1
        return i

    def target(self, index: int) -> np.ndarray:
        """The waypoint (2,) at ``index`` (clamped to the valid range)."""
        return self.waypoints[min(max(int(index), 0), self.last_index)].copy()

    def is_final(self, index: int) -> bool:
        """True when ``index`` is the held last waypoint."""
        return int(index) >= self.last_index


def path_velocity(waypoints: np.ndarray, index: int, speed: float) -> tuple[float, float]:
    """The reference velocity p_goal (eq 16) at waypoint ``index`` of a path travelled at ``speed``.

    The unit direction of the leg that ends at the current waypoint (the first leg's for index 0) times
    ``speed``; ``(0, 0)`` at the held last waypoint, for a one-point path and for ``speed = 0`` (the
    paper's p_goal = 0).
    """
    w = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    i = int(index)
    if speed == 0.0 or len(w) < 2 or i >= len(w) - 1:
        return (0.0, 0.0)
    a, b = (w[i - 1], w[i]) if i >= 1 else (w[0], w[1])
    dx, dy = float(b[0] - a[0]), float(b[1] - a[1])
    norm = (dx * dx + dy * dy) ** 0.5
    if norm == 0.0:
        return (0.0, 0.0)
    return (float(speed) * dx / norm, float(speed) * dy / norm)
