"""A toy obstacle shape, registered from this one file: a filled regular n-gon.

``[[obstacles.toy_ngon]]`` with ``center``, ``radius`` (centre to corner) and ``sides``; lowered to its
closed outline of walls and a solid inside. Loaded by a scenario with ``plugins = ["<this file>"]``;
nothing else in the repository knows it.
"""

import math

from pinswarm.scenario.model import Int, Num, Point, Table
from pinswarm.shapes import OBSTACLE_SHAPES, ObstacleShape, solid


class ToyNgon(Table):
    center: Point
    radius: Num(gt=0.0, le=100.0, description="centre to corner (m)")
    sides: Int(ge=3, le=64, description="number of corners")


def lower(entry: ToyNgon):
    (cx, cy), r, k = entry.center, entry.radius, entry.sides
    return solid(
        [(cx + r * math.cos(2 * math.pi * i / k), cy + r * math.sin(2 * math.pi * i / k)) for i in range(k)]
    )


OBSTACLE_SHAPES.register(ObstacleShape("toy_ngon", ToyNgon, lower, "a filled regular n-gon"))
