"""``[[obstacles.wall]]``: a finite segment ``{start = [x, y], end = [x, y]}``, itself a primitive."""

from __future__ import annotations

import math

from pinswarm.geometry import Wall as WallPrimitive
from pinswarm.scenario.model import Point, Table
from pinswarm.shapes.base import MIN_WALL_LENGTH, OBSTACLE_SHAPES, Lowered, ObstacleShape, ShapeError


class Wall(Table):
    start: Point
    end: Point


def lower(entry: Wall) -> Lowered:
    if math.dist(entry.start, entry.end) <= MIN_WALL_LENGTH:
        raise ShapeError("end", "equals start (degenerate wall)")
    return Lowered(walls=(WallPrimitive(start=tuple(entry.start), end=tuple(entry.end)),))


OBSTACLE_SHAPES.register(ObstacleShape("wall", Wall, lower, "a segment: start, end (a primitive)"))
