"""Exact collision checking for the planner: points and straight segments against inflated obstacles.

A configuration (a point) is *valid* when it is

* inside the closed ``Bounds`` rectangle,
* outside every circle inflated by ``inflate`` (distance to the centre ``>= radius + inflate``),
* at distance ``>= inflate`` from every wall segment,
* outside every area of the set (the solid inside of a polygon or rectangle, :mod:`pinswarm.shapes`; its
  outline is among the walls, so a motion never enters one without crossing a wall).

A motion (a straight segment) is valid when every point of it is valid. This is decided exactly, not by
sampling points along the segment: the segment–circle test uses the distance from the centre to the
segment, the segment–wall test uses the segment–segment distance (zero when they cross), and the bounds
test only needs the two endpoints because the rectangle is convex. All tests are vectorised over
obstacles and over segments.

Determinism: only ``+ - * /``, ``min``/``max``/``clip`` and comparisons of squared distances are used (no
``sqrt``, no transcendental functions, no ``einsum``/BLAS reductions whose summation order or use of FMA
could vary between CPUs), each as a separate elementwise numpy operation, so results are bit-identical
on every IEEE-754 machine.

Single point / single segment fast paths (what the tree searches call once per iteration). With at most
``SCALAR_MAX_CIRCLES`` circles they loop over the circles in plain Python floats, performing the same
IEEE operations in the same order as the vectorised formulas (so the same bits), and stop at the first
circle that invalidates the motion. A circle whose box, padded by ``1e-9`` times the problem's coordinate
scale, does not overlap the segment's box is skipped: every point of the segment is then farther than
the padded radius from the centre along x or y, so the exact formula would pass it too (its rounding
error is ~1e-16 of that scale). Walls (up to ``SCALAR_MAX_WALLS``) get the same treatment: a Python
loop over :func:`segment_segment_distance2`'s operations, skipping walls whose box padded by the
inflation (and the same 1e-9 margin) misses the point or the segment's box. The answers equal
:meth:`CollisionChecker.segments_valid` / :meth:`CollisionChecker.points_valid` exactly (tested), only
5-7x faster for the benchmark's 8 circles.
"""

from __future__ import annotations

import numpy as np

from pinswarm.geometry import Bounds, ObstacleSet

__all__ = [
    "SCALAR_MAX_CIRCLES",
    "SCALAR_MAX_WALLS",
    "SPARSE_MIN_SEGMENTS",
    "CollisionChecker",
    "point_segment_distance2",
    "points_valid",
    "segment_segment_distance2",
    "segments_valid",
]


SCALAR_MAX_CIRCLES = 64
"""Up to this many circles the single point / segment tests loop in Python (see the module docstring)."""

SCALAR_MAX_WALLS = 64
"""Up to this many walls the single point / segment tests loop in Python (as for the circles)."""

SPARSE_MIN_SEGMENTS = 256
"""From this many segments (and up to ``SCALAR_MAX_CIRCLES`` circles) :meth:`CollisionChecker.segments_valid`
tests one circle at a time, only on the segments whose box meets the circle's padded box."""


def point_segment_distance2(px, py, ax, ay, bx, by) -> np.ndarray:
    """Squared distance from points ``(px, py)`` to segments ``(ax, ay)-(bx, by)``.

    All arguments broadcast against each other (numpy broadcasting). A zero-length segment is its
    start point.
    """
    dx = bx - ax
    dy = by - ay
    length2 = dx * dx + dy * dy
    rx = px - ax
    ry = py - ay
    dot = rx * dx + ry * dy
    safe = np.where(length2 > 0.0, length2, 1.0)
    t = np.where(length2 > 0.0, np.minimum(np.maximum(dot / safe, 0.0), 1.0), 0.0)
    ex = rx - t * dx
    ey = ry - t * dy
    return ex * ex + ey * ey


def _point_segment_d2(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    """:func:`point_segment_distance2` of one point and one segment in Python floats (same operations)."""
    dx = bx - ax
    dy = by - ay
    length2 = dx * dx + dy * dy
    rx = px - ax
    ry = py - ay
    if length2 > 0.0:
        t = (rx * dx + ry * dy) / length2
        t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
    else:
        t = 0.0
    ex = rx - t * dx
    ey = ry - t * dy
    return ex * ex + ey * ey


def _orient(ax, ay, bx, by, cx, cy):
    """Twice the signed area of triangle abc (> 0 when c is left of a->b)."""
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


def segment_segment_distance2(ax, ay, bx, by, cx, cy, dx, dy) -> np.ndarray:
    """Squared distance between segments ``a-b`` and ``c-d`` (0 when they cross). Broadcasts."""
    o1 = _orient(ax, ay, bx, by, cx, cy)
    o2 = _orient(ax, ay, bx, by, dx, dy)
    o3 = _orient(cx, cy, dx, dy, ax, ay)
    o4 = _orient(cx, cy, dx, dy, bx, by)
    # Proper crossing: each segment's endpoints lie strictly on opposite sides of the other's line.
    # Touching / collinear-overlap cases give a zero endpoint distance below, so they are covered too.
    crossing = (((o1 > 0.0) & (o2 < 0.0)) | ((o1 < 0.0) & (o2 > 0.0))) & (
        ((o3 > 0.0) & (o4 < 0.0)) | ((o3 < 0.0) & (o4 > 0.0))
    )
    d2 = np.minimum(
        np.minimum(
            point_segment_distance2(ax, ay, cx, cy, dx, dy), point_segment_distance2(bx, by, cx, cy, dx, dy)
        ),
        np.minimum(
            point_segment_distance2(cx, cy, ax, ay, bx, by), point_segment_distance2(dx, dy, ax, ay, bx, by)
        ),
    )
    return np.where(crossing, 0.0, d2)


class CollisionChecker:
    """Exact validity tests for one obstacle set, bounds and inflation radius.

    Build once per planning problem (it pre-packs the obstacle arrays); all methods are pure.
    ``inflate`` is the safe distance r' (>= 0).
    """

    def __init__(self, obstacles: ObstacleSet, bounds: Bounds, inflate: float):
        if not inflate >= 0.0:
            raise ValueError(f"inflate must be >= 0, got {inflate!r}")
        self.obstacles = obstacles
        self.bounds = bounds
        self.inflate = float(inflate)
        cc = np.asarray(obstacles.circle_centers, dtype=float).reshape(-1, 2)
        self._cx = cc[:, 0].copy()[None, :]
        self._cy = cc[:, 1].copy()[None, :]
        rr = np.asarray(obstacles.circle_radii, dtype=float).reshape(-1) + self.inflate
        self._r2 = (rr * rr)[None, :]
        ws = np.asarray(obstacles.wall_starts, dtype=float).reshape(-1, 2)
        we = np.asarray(obstacles.wall_ends, dtype=float).reshape(-1, 2)
        self._wsx = ws[:, 0].copy()[None, :]
        self._wsy = ws[:, 1].copy()[None, :]
        self._wex = we[:, 0].copy()[None, :]
        self._wey = we[:, 1].copy()[None, :]
        self._w2 = self.inflate * self.inflate
        self._has_circles = cc.shape[0] > 0
        self._has_walls = ws.shape[0] > 0
        self._has_areas = obstacles.n_areas > 0
        # 1-D copies for the single-point / single-segment fast paths (same formulas, same bits).
        self._cx1, self._cy1, self._r21 = self._cx[0], self._cy[0], self._r2[0]
        self._wall1 = (self._wsx[0], self._wsy[0], self._wex[0], self._wey[0])
        # Plain-float wall records (start, end, padded box) for the scalar loops, or None.
        self._walls_py = None
        if 0 < ws.shape[0] <= SCALAR_MAX_WALLS:
            b = bounds
            scale = 1.0 + max(abs(b.xmin), abs(b.xmax), abs(b.ymin), abs(b.ymax))
            scale += float(max(np.abs(ws).max(), np.abs(we).max())) + self.inflate
            rp = self.inflate + 1e-9 * scale
            self._walls_py = tuple(
                (sx, sy, ex, ey, min(sx, ex) - rp, max(sx, ex) + rp, min(sy, ey) - rp, max(sy, ey) + rp)
                for sx, sy, ex, ey in zip(
                    ws[:, 0].tolist(), ws[:, 1].tolist(), we[:, 0].tolist(), we[:, 1].tolist(), strict=True
                )
            )
        # Plain-float circle records (cx, cy, r2, padded box) for the scalar loops, or None.
        self._circles_py = None
        if 0 < cc.shape[0] <= SCALAR_MAX_CIRCLES:
            b = bounds
            scale = 1.0 + max(abs(b.xmin), abs(b.xmax), abs(b.ymin), abs(b.ymax))
            scale += float(np.abs(cc).max()) + float(np.abs(rr).max())
            pad = 1e-9 * scale
            self._circles_py = tuple(
                (cx, cy, r2, cx - rp, cx + rp, cy - rp, cy + rp)
                for cx, cy, r2, rp in zip(
                    self._cx1.tolist(),
                    self._cy1.tolist(),
                    self._r21.tolist(),
                    (np.abs(rr) + pad).tolist(),
                    strict=True,
                )
            )

    def _scalar_in_bounds(self, x: float, y: float) -> bool:
        b = self.bounds
        return b.xmin <= x <= b.xmax and b.ymin <= y <= b.ymax

    # ------------------------------------------------------------------ points
    def _in_bounds(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        b = self.bounds
        return (x >= b.xmin) & (x <= b.xmax) & (y >= b.ymin) & (y <= b.ymax)

    def points_valid(self, points) -> np.ndarray:
        """Validity (n,) of points (n, 2)."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        x = pts[:, 0:1]
        y = pts[:, 1:2]
        ok = self._in_bounds(x[:, 0], y[:, 0])
        if self._has_circles:
            ex = x - self._cx
            ey = y - self._cy
            ok &= np.all(ex * ex + ey * ey >= self._r2, axis=1)
        if self._has_walls:
            d2 = point_segment_distance2(x, y, self._wsx, self._wsy, self._wex, self._wey)
            ok &= np.all(d2 >= self._w2, axis=1)
        if self._has_areas:
            ok &= ~self.obstacles.inside_area(pts).any(axis=1)
        return ok

    def point_valid(self, point) -> bool:
        """Validity of a single point (x, y) (fast path of :meth:`points_valid`)."""
        x, y = float(point[0]), float(point[1])
        if not self._scalar_in_bounds(x, y):
            return False
        if self._circles_py is not None:
            for cx, cy, r2, *_box in self._circles_py:
                ex = x - cx
                ey = y - cy
                if not ex * ex + ey * ey >= r2:
                    return False
        elif self._has_circles:
            ex = x - self._cx1
            ey = y - self._cy1
            if not (ex * ex + ey * ey >= self._r21).all():
                return False
        if self._walls_py is not None:
            w2 = self._w2
            for sx, sy, ex, ey, x0, x1, y0, y1 in self._walls_py:
                if x < x0 or x > x1 or y < y0 or y > y1:
                    continue  # outside the padded box: certainly clear (module docstring)
                if not _point_segment_d2(x, y, sx, sy, ex, ey) >= w2:
                    return False
        elif self._has_walls:
            d2 = point_segment_distance2(x, y, *self._wall1)
            if not (d2 >= self._w2).all():
                return False
        if self._has_areas and self.obstacles.inside_area(np.array([[x, y]])).any():
            return False
        return True

    # ---------------------------------------------------------------- segments
    def segment_distance2(self, a, b) -> tuple[np.ndarray, np.ndarray]:
        """Squared distances of segments a (n, 2) -> b (n, 2) to raw (non-inflated) obstacles.

        Returns ``(circle_centre_d2 (n, n_circles), wall_d2 (n, n_walls))``: squared distance from each
        circle *centre* to each segment, and squared segment–wall distance.
        """
        a = np.asarray(a, dtype=float).reshape(-1, 2)
        b = np.asarray(b, dtype=float).reshape(-1, 2)
        ax, ay = a[:, 0:1], a[:, 1:2]
        bx, by = b[:, 0:1], b[:, 1:2]
        n = a.shape[0]
        if self._has_circles:
            cd2 = point_segment_distance2(self._cx, self._cy, ax, ay, bx, by)
        else:
            cd2 = np.zeros((n, 0))
        if self._has_walls:
            wd2 = segment_segment_distance2(ax, ay, bx, by, self._wsx, self._wsy, self._wex, self._wey)
        else:
            wd2 = np.zeros((n, 0))
        return cd2, wd2

    def segments_valid(self, a, b) -> np.ndarray:
        """Exact validity (n,) of the straight motions a[i] -> b[i] (arrays (n, 2))."""
        a = np.asarray(a, dtype=float).reshape(-1, 2)
        b = np.asarray(b, dtype=float).reshape(-1, 2)
        ok = self._in_bounds(a[:, 0], a[:, 1]) & self._in_bounds(b[:, 0], b[:, 1])
        if self._circles_py is not None and a.shape[0] >= SPARSE_MIN_SEGMENTS:
            self._clear_of_circles_sparse(a, b, ok)
            if self._has_walls:
                wd2 = segment_segment_distance2(
                    a[:, 0:1], a[:, 1:2], b[:, 0:1], b[:, 1:2], self._wsx, self._wsy, self._wex, self._wey
                )
                ok &= np.all(wd2 >= self._w2, axis=1)
            return ok
        cd2, wd2 = self.segment_distance2(a, b)
        if self._has_circles:
            ok &= np.all(cd2 >= self._r2, axis=1)
        if self._has_walls:
            ok &= np.all(wd2 >= self._w2, axis=1)
        return ok

    def _clear_of_circles_sparse(self, a: np.ndarray, b: np.ndarray, ok: np.ndarray) -> None:
        """Clear ``ok`` for segments hitting a circle, one circle at a time over the segments still
        valid whose box meets the circle's padded box (same formula, same bits; module docstring)."""
        ax, ay, bx, by = a[:, 0], a[:, 1], b[:, 0], b[:, 1]
        lox, hix = np.minimum(ax, bx), np.maximum(ax, bx)
        loy, hiy = np.minimum(ay, by), np.maximum(ay, by)
        for cx, cy, r2, x0, x1, y0, y1 in self._circles_py:
            idx = np.flatnonzero(ok & (x1 >= lox) & (x0 <= hix) & (y1 >= loy) & (y0 <= hiy))
            if idx.size == 0:
                continue
            d2 = point_segment_distance2(cx, cy, ax[idx], ay[idx], bx[idx], by[idx])
            ok[idx[~(d2 >= r2)]] = False

    def segment_valid(self, a, b) -> bool:
        """Exact validity of one straight motion a -> b (fast path of :meth:`segments_valid`)."""
        ax, ay = float(a[0]), float(a[1])
        bx, by = float(b[0]), float(b[1])
        if not (self._scalar_in_bounds(ax, ay) and self._scalar_in_bounds(bx, by)):
            return False
        if self._circles_py is not None:
            if not self._segment_clear_of_circles(ax, ay, bx, by):
                return False
        elif self._has_circles:
            # point_segment_distance2 specialised to one segment (identical operations).
            dx = bx - ax
            dy = by - ay
            length2 = dx * dx + dy * dy
            rx = self._cx1 - ax
            ry = self._cy1 - ay
            if length2 > 0.0:
                t = np.minimum(np.maximum((rx * dx + ry * dy) / length2, 0.0), 1.0)
                ex = rx - t * dx
                ey = ry - t * dy
            else:
                ex, ey = rx, ry
            if not (ex * ex + ey * ey >= self._r21).all():
                return False
        if self._walls_py is not None:
            if not self._segment_clear_of_walls(ax, ay, bx, by):
                return False
        elif self._has_walls:
            d2 = segment_segment_distance2(ax, ay, bx, by, *self._wall1)
            if not (d2 >= self._w2).all():
                return False
        return True

    def _segment_clear_of_walls(self, ax: float, ay: float, bx: float, by: float) -> bool:
        """The wall part of :meth:`segment_valid` as a Python loop: :func:`segment_segment_distance2`
        with the same operations in the same order (same bits), walls whose padded box misses the
        segment's box skipped."""
        w2 = self._w2
        lox, hix = (ax, bx) if ax <= bx else (bx, ax)
        loy, hiy = (ay, by) if ay <= by else (by, ay)
        for cx, cy, dx, dy, x0, x1, y0, y1 in self._walls_py:
            if x1 < lox or x0 > hix or y1 < loy or y0 > hiy:
                continue
            o1 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
            o2 = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax)
            o3 = (dx - cx) * (ay - cy) - (dy - cy) * (ax - cx)
            o4 = (dx - cx) * (by - cy) - (dy - cy) * (bx - cx)
            if ((o1 > 0.0 and o2 < 0.0) or (o1 < 0.0 and o2 > 0.0)) and (
                (o3 > 0.0 and o4 < 0.0) or (o3 < 0.0 and o4 > 0.0)
            ):
                if not 0.0 >= w2:  # a proper crossing is at distance 0
                    return False
                continue
            d2 = min(
                min(_point_segment_d2(ax, ay, cx, cy, dx, dy), _point_segment_d2(bx, by, cx, cy, dx, dy)),
                min(_point_segment_d2(cx, cy, ax, ay, bx, by), _point_segment_d2(dx, dy, ax, ay, bx, by)),
            )
            if not d2 >= w2:
                return False
        return True

    def _segment_clear_of_circles(self, ax: float, ay: float, bx: float, by: float) -> bool:
        """The circle part of :meth:`segment_valid` as a Python loop (same operations, same bits)."""
        dx = bx - ax
        dy = by - ay
        length2 = dx * dx + dy * dy
        lox, hix = (ax, bx) if ax <= bx else (bx, ax)
        loy, hiy = (ay, by) if ay <= by else (by, ay)
        for cx, cy, r2, x0, x1, y0, y1 in self._circles_py:
            if x1 < lox or x0 > hix or y1 < loy or y0 > hiy:
                continue  # padded boxes disjoint: certainly clear (module docstring)
            rx = cx - ax
            ry = cy - ay
            if length2 > 0.0:
                t = (rx * dx + ry * dy) / length2
                t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
                ex = rx - t * dx
                ey = ry - t * dy
            else:
                ex, ey = rx, ry
            if not ex * ex + ey * ey >= r2:
                return False
        return True


def points_valid(points, obstacles: ObstacleSet, bounds: Bounds, inflate: float) -> np.ndarray:
    """Convenience wrapper: ``CollisionChecker(obstacles, bounds, inflate).points_valid(points)``."""
    return CollisionChecker(obstacles, bounds, inflate).points_valid(points)


def segments_valid(a, b, obstacles: ObstacleSet, bounds: Bounds, inflate: float) -> np.ndarray:
    """Convenience wrapper: ``CollisionChecker(obstacles, bounds, inflate).segments_valid(a, b)``."""
    return CollisionChecker(obstacles, bounds, inflate).segments_valid(a, b)
