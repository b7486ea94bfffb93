"""Outlines: walls along a chain of vertices, filled polygons, and the checks that make an outline simple.

Helpers for shapes (:mod:`pinswarm.shapes.polygon`, :mod:`pinswarm.shapes.rectangle`, plug-ins); each check
raises :class:`pinswarm.shapes.base.ShapeError` naming the key of the entry to blame.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pinswarm.geometry import Wall
from pinswarm.shapes.base import MIN_WALL_LENGTH, Lowered, ShapeError


def _pt(p) -> tuple[float, float]:
    return (float(p[0]), float(p[1]))


def chain(vertices: Sequence, closed: bool) -> tuple[Wall, ...]:
    """The walls from each vertex to the next (and from the last back to the first if ``closed``)."""
    pts = [_pt(v) for v in vertices]
    pairs = zip(pts, pts[1:] + pts[:1] if closed else pts[1:], strict=False)
    return tuple(Wall(start=a, end=b) for a, b in pairs)


def solid(vertices: Sequence) -> Lowered:
    """A filled simple polygon: its closed outline as walls, and the outline as an area."""
    pts = tuple(_pt(v) for v in vertices)
    return Lowered(walls=chain(pts, closed=True), areas=(pts,))


def check_distinct(vertices: np.ndarray, closed: bool, key: str = "vertices") -> None:
    """Consecutive vertices (and the last and first, if ``closed``) must differ: no zero-length edge."""
    nxt = np.roll(vertices, -1, axis=0)
    length = np.hypot(*(nxt - vertices).T)
    last = len(vertices) if closed else len(vertices) - 1
    for i in np.flatnonzero(length[:last] <= MIN_WALL_LENGTH):
        j = (int(i) + 1) % len(vertices)
        raise ShapeError(f"{key}[{j}]", f"equals {key}[{int(i)}] (a zero-length edge)")


def check_simple_polygon(vertices: np.ndarray, key: str = "vertices") -> None:
    """A closed outline must enclose an area and not cross or touch itself (a *simple* polygon, convex or
    not), so that its inside is well defined."""
    k = len(vertices)
    check_distinct(vertices, closed=True, key=key)
    x, y = vertices[:, 0], vertices[:, 1]
    span = float(np.ptp(vertices, axis=0).max())
    a, b = vertices, np.roll(vertices, -1, axis=0)
    i, j = np.triu_indices(k, 1)
    adjacent = (j == i + 1) | ((i == 0) & (j == k - 1))
    d1 = b[i] - a[i]
    d2 = b[j] - a[j]
    # non-adjacent edges must not meet; adjacent ones only at their shared vertex (no fold back)
    meet = _segments_meet(a[i], b[i], a[j], b[j]) & ~adjacent
    fold = adjacent & (np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) <= 1e-12 * span * span)
    fold &= np.einsum("ij,ij->i", d1, d2) < 0
    area2 = float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
    if not meet.any() and not abs(area2) > 1e-12 * span * span:
        raise ShapeError(key, "encloses no area (the vertices are collinear)")
    bad = np.flatnonzero(meet | fold)
    if len(bad):
        e1, e2 = int(i[bad[0]]), int(j[bad[0]])
        raise ShapeError(
            key,
            f"the outline crosses itself (edge {key}[{e1}]-{key}[{(e1 + 1) % k}] meets edge "
            f"{key}[{e2}]-{key}[{(e2 + 1) % k}]); a polygon must be simple",
        )


def _segments_meet(a, b, c, d) -> np.ndarray:
    """(m,) bool: closed segments a-b and c-d share a point (orientation tests, touching counts)."""

    def orient(p, q, r):
        return (q[:, 0] - p[:, 0]) * (r[:, 1] - p[:, 1]) - (q[:, 1] - p[:, 1]) * (r[:, 0] - p[:, 0])

    def within(p, q, r):  # r on the line p-q lies within their box
        return (
            (np.minimum(p[:, 0], q[:, 0]) <= r[:, 0])
            & (r[:, 0] <= np.maximum(p[:, 0], q[:, 0]))
            & (np.minimum(p[:, 1], q[:, 1]) <= r[:, 1])
            & (r[:, 1] <= np.maximum(p[:, 1], q[:, 1]))
        )

    o1, o2, o3, o4 = orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b)
    proper = (np.sign(o1) * np.sign(o2) < 0) & (np.sign(o3) * np.sign(o4) < 0)
    touch = (
        ((o1 == 0) & within(a, b, c))
        | ((o2 == 0) & within(a, b, d))
        | ((o3 == 0) & within(c, d, a))
        | ((o4 == 0) & within(c, d, b))
    )
    return proper | touch
