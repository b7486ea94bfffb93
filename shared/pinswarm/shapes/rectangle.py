"""``[[obstacles.rectangle]]``: a filled box ``{center = [x, y], size = [w, h], angle = 0}``.

``angle`` (degrees, counter-clockwise) turns the box about its centre; multiples of 90 are exact (no
rounding from sin / cos). Lowered like a polygon: four walls and a solid inside.
"""

from __future__ import annotations

import math
from typing import Annotated

from pydantic import Field

from pinswarm.scenario.model import COORD_MAX, Num, Point, Table
from pinswarm.shapes.base import OBSTACLE_SHAPES, Lowered, ObstacleShape, ShapeError
from pinswarm.shapes.outline import solid

Size = Annotated[list[Num(gt=0.0, le=2 * COORD_MAX)], Field(min_length=2, max_length=2)]


class Rectangle(Table):
    center: Point
    size: Size = Field(description="[width, height] before turning (m), each > 0")
    angle: Num(ge=-360.0, le=360.0, description="degrees, counter-clockwise about the centre") = 0.0


def _cos_sin(degrees: float) -> tuple[float, float]:
    quarter = degrees / 90.0
    if quarter == int(quarter):  # exact for the right angles
        return {0: (1.0, 0.0), 1: (0.0, 1.0), 2: (-1.0, 0.0), 3: (0.0, -1.0)}[int(quarter) % 4]
    rad = math.radians(degrees)
    return math.cos(rad), math.sin(rad)


def corners(entry: Rectangle) -> list[tuple[float, float]]:
    """The four corners, counter-clockwise from (-w/2, -h/2) turned."""
    (cx, cy), (w, h) = entry.center, entry.size
    c, s = _cos_sin(entry.angle)
    return [
        (cx + u * c - v * s, cy + u * s + v * c)
        for u, v in ((-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2))
    ]


def lower(entry: Rectangle) -> Lowered:
    pts = corners(entry)
    if any(abs(x) > COORD_MAX or abs(y) > COORD_MAX for x, y in pts):
        raise ShapeError("size", f"a corner lies beyond the coordinate range ±{COORD_MAX:g}")
    return solid(pts)


OBSTACLE_SHAPES.register(
    ObstacleShape("rectangle", Rectangle, lower, "a filled box: center, size [w, h], angle (degrees)")
)
