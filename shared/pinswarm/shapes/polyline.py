"""``[[obstacles.polyline]]``: a chain of walls ``{vertices = [[x, y], ...]}`` (vertex i to vertex i+1).

Nothing is filled: a chain whose last vertex repeats the first is a closed *room*, and agents may be
inside it. Refused: fewer than 2 vertices, more than ``MAX_VERTICES``, a zero-length link.
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import Field

from pinswarm.scenario.model import Point, Table
from pinswarm.shapes.base import OBSTACLE_SHAPES, Lowered, ObstacleShape
from pinswarm.shapes.outline import chain, check_distinct
from pinswarm.shapes.polygon import MAX_VERTICES


class Polyline(Table):
    vertices: Annotated[list[Point], Field(min_length=2, max_length=MAX_VERTICES)] = Field(
        description="the chain's corners in order (walls between consecutive ones)"
    )


def lower(entry: Polyline) -> Lowered:
    pts = np.array(entry.vertices, dtype=float).reshape(-1, 2)
    check_distinct(pts, closed=False)
    return Lowered(walls=chain(pts, closed=False))


OBSTACLE_SHAPES.register(
    ObstacleShape("polyline", Polyline, lower, "a chain of walls: vertices (open, or closed as a room)")
)
