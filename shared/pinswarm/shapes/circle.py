"""``[[obstacles.circle]]``: a disc ``{center = [x, y], radius = R}``, itself a primitive."""

from __future__ import annotations

from pinswarm.geometry import Circle as CirclePrimitive
from pinswarm.scenario.model import COORD_MAX, Num, Point, Table
from pinswarm.shapes.base import OBSTACLE_SHAPES, Lowered, ObstacleShape


class Circle(Table):
    center: Point
    radius: Num(gt=0.0, le=COORD_MAX, description="m")


def lower(entry: Circle) -> Lowered:
    return Lowered(circles=(CirclePrimitive(center=tuple(entry.center), radius=entry.radius),))


OBSTACLE_SHAPES.register(ObstacleShape("circle", Circle, lower, "a disc: center, radius (a primitive)"))
