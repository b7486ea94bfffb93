"""``[[obstacles.polygon]]``: a filled simple polygon ``{vertices = [[x, y], ...]}``, convex or not.

Lowered to its closed outline of walls (vertex i to vertex i+1, the last back to the first) and to an
*area* (its inside is obstacle: no start, waypoint or goal may lie there, clearance is negative there).
The vertices go in either winding; repeating the first vertex at the end is allowed and dropped.
Refused: fewer than 3 distinct vertices, more than ``MAX_VERTICES`` (a repeated first one counts), a
zero-length edge, no enclosed area (collinear vertices), an outline that crosses or touches itself.
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import Field

from pinswarm.scenario.model import Point, Table
from pinswarm.shapes.base import OBSTACLE_SHAPES, Lowered, ObstacleShape, ShapeError
from pinswarm.shapes.outline import check_simple_polygon, solid

MAX_VERTICES = 1_000


class Polygon(Table):
    vertices: Annotated[list[Point], Field(min_length=3, max_length=MAX_VERTICES)] = Field(
        description="the outline's corners in order (either winding; not crossing itself)"
    )


def outline(vertices: list) -> np.ndarray:
    """The vertices (k, 2) without a repeated closing vertex."""
    pts = np.array(vertices, dtype=float).reshape(-1, 2)
    if len(pts) > 1 and np.array_equal(pts[0], pts[-1]):
        pts = pts[:-1]
    return pts


def lower(entry: Polygon) -> Lowered:
    pts = outline(entry.vertices)
    if len(pts) < 3:
        raise ShapeError("vertices", f"needs at least 3 distinct corners, got {len(pts)}")
    check_simple_polygon(pts)
    return solid(pts)


OBSTACLE_SHAPES.register(
    ObstacleShape("polygon", Polygon, lower, "a filled simple polygon: vertices (walls + solid inside)")
)
