"""Obstacle geometry shared by the model (β-agents), the planner and the scenarios.

Obstacles are circles (centre, radius) and walls. A wall is a finite segment from ``start`` to ``end``
(Olfati-Saber's hyperplane is the limit of a long segment). ``ObstacleSet`` packs them as arrays for
vectorised code. Every scenario shape (:mod:`pinswarm.shapes`: rectangles, polygons, plug-ins) is lowered
to these two primitives, so the kernels (β-agents, safety rows, planning, sight) know only them.

An obstacle set may also hold *areas*: closed outlines (simple polygons) whose inside is part of an
obstacle (a filled polygon or rectangle). An area's edges are walls of the same set, so the kernels see
its outline; the area itself only answers "is this point inside?" (:meth:`ObstacleSet.inside_area`), for
:meth:`ObstacleSet.clearance` (negative inside), the placement checks and the planner's point test.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Circle:
    center: tuple[float, float]
    radius: float


@dataclass(frozen=True)
class Wall:
    start: tuple[float, float]
    end: tuple[float, float]


@dataclass(frozen=True)
class Bounds:
    """Axis-aligned rectangle [xmin, xmax] x [ymin, ymax] in metres."""

    xmin: float
    xmax: float
    ymin: float
    ymax: float

    def contains(self, x: float, y: float) -> bool:
        return self.xmin <= x <= self.xmax and self.ymin <= y <= self.ymax


Outline = tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class ObstacleSet:
    circles: tuple[Circle, ...] = ()
    walls: tuple[Wall, ...] = ()
    areas: tuple[Outline, ...] = ()  # closed outlines (vertices, not repeated) whose inside is obstacle
    # Packed arrays, built once.
    circle_centers: np.ndarray = field(init=False, repr=False, compare=False)
    circle_radii: np.ndarray = field(init=False, repr=False, compare=False)
    wall_starts: np.ndarray = field(init=False, repr=False, compare=False)
    wall_ends: np.ndarray = field(init=False, repr=False, compare=False)
    # The areas' edges, area after area; area k's edges start at area_offsets[k].
    area_starts: np.ndarray = field(init=False, repr=False, compare=False)
    area_ends: np.ndarray = field(init=False, repr=False, compare=False)
    area_offsets: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        centers = np.array([c.center for c in self.circles], dtype=float).reshape(-1, 2)
        radii = np.array([c.radius for c in self.circles], dtype=float).reshape(-1)
        starts = np.array([w.start for w in self.walls], dtype=float).reshape(-1, 2)
        ends = np.array([w.end for w in self.walls], dtype=float).reshape(-1, 2)
        outlines = [np.array(a, dtype=float).reshape(-1, 2) for a in self.areas]
        a_starts = np.concatenate(outlines) if outlines else np.zeros((0, 2))
        a_ends = np.concatenate([np.roll(o, -1, axis=0) for o in outlines]) if outlines else np.zeros((0, 2))
        offsets = np.cumsum([0] + [len(o) for o in outlines[:-1]]).astype(np.int64)
        for name, arr in (
            ("circle_centers", centers),
            ("circle_radii", radii),
            ("wall_starts", starts),
            ("wall_ends", ends),
            ("area_starts", a_starts),
            ("area_ends", a_ends),
            ("area_offsets", offsets if outlines else np.zeros(0, dtype=np.int64)),
        ):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def n_circles(self) -> int:
        return len(self.circles)

    @property
    def n_walls(self) -> int:
        return len(self.walls)

    @property
    def n_areas(self) -> int:
        return len(self.areas)

    def inside_area(self, points: np.ndarray) -> np.ndarray:
        """(n, n_areas) bool: the point lies strictly inside area k (even-odd rule; a point on an outline
        may fall either way, and has zero clearance anyway)."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        if not self.n_areas or not len(pts):
            return np.zeros((len(pts), self.n_areas), dtype=bool)
        x, y = pts[:, 0:1], pts[:, 1:2]
        sx, sy = self.area_starts[None, :, 0], self.area_starts[None, :, 1]
        ex, ey = self.area_ends[None, :, 0], self.area_ends[None, :, 1]
        straddle = (sy > y) != (ey > y)  # the edge crosses the horizontal line through the point
        with np.errstate(divide="ignore", invalid="ignore"):
            crossing = straddle & (x < sx + (y - sy) * (ex - sx) / (ey - sy))
        return np.add.reduceat(crossing.astype(np.int64), self.area_offsets, axis=1) % 2 == 1

    def clearance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance from each point (n, 2) to the nearest obstacle surface; negative inside (a
        circle, or an area: there it is minus the distance to the nearest surface)."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        best = np.full(len(pts), np.inf)
        if self.n_circles:
            dist = np.linalg.norm(pts[:, None, :] - self.circle_centers[None, :, :], axis=2)
            best = np.minimum(best, (dist - self.circle_radii[None, :]).min(axis=1))
        if self.n_walls:
            best = np.minimum(best, segment_distance(pts, self.wall_starts, self.wall_ends).min(axis=1))
        if self.n_areas:
            best = np.where(self.inside_area(pts).any(axis=1), -np.abs(best), best)
        return best


def closest_point_on_segments(points: np.ndarray, starts: np.ndarray, ends: np.ndarray):
    """Closest point on each segment to each point.

    Returns ``(closest (n, m, 2), t (n, m))`` where ``t`` in [0, 1] is the segment parameter.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    seg = ends - starts  # (m, 2)
    length2 = np.einsum("md,md->m", seg, seg)
    length2 = np.where(length2 > 0.0, length2, 1.0)
    rel = pts[:, None, :] - starts[None, :, :]  # (n, m, 2)
    t = np.clip(np.einsum("nmd,md->nm", rel, seg) / length2[None, :], 0.0, 1.0)
    closest = starts[None, :, :] + t[..., None] * seg[None, :, :]
    return closest, t


def segment_distance(points: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Euclidean distance (n, m) from each point to each segment."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    closest, _ = closest_point_on_segments(pts, starts, ends)
    return np.linalg.norm(pts[:, None, :] - closest, axis=2)


def sight_blocked(a: np.ndarray, b: np.ndarray, obstacles: ObstacleSet) -> np.ndarray:
    """(E,) bool: the segment a[e]-b[e] crosses a wall or passes through a circle.

    A wall s-e is crossed when the orientations of (a, b, s) and (a, b, e) differ or vanish, and those of
    (s, e, a) and (s, e, b) too (products <= 0); a circle is passed through when the segment's closest
    point to its centre lies strictly inside it. Compiled (``pk_sight_blocked``, :mod:`pinswarm.kernels`).
    """
    from pinswarm.kernels import f64, lib

    a = f64(a).reshape(-1, 2)
    b = f64(b).reshape(-1, 2)
    out = np.zeros(len(a), dtype=bool)
    if len(a) == 0 or obstacles.n_walls + obstacles.n_circles == 0:
        return out
    lib().sight_blocked(
        len(a), a, b, obstacles.n_walls, obstacles.wall_starts, obstacles.wall_ends,
        obstacles.n_circles, obstacles.circle_centers, obstacles.circle_radii, out,
    )  # fmt: skip
    return out
