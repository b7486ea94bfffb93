"""Obstacle shapes: the registry of what ``[obstacles]`` may hold, each shape lowered to the primitives.

The kernels (β-agents, safety rows, planning collision, sight checks, drawing) know two primitives, circles
and wall segments, vectorised over :class:`pinswarm.geometry.ObstacleSet`'s arrays. A *shape* is one module
that registers an :class:`ObstacleShape`: its typed scenario entry (a pydantic table, so errors name the
field) and its lowering to those primitives, plus the *areas* (closed outlines) whose inside is solid::

    from pinswarm.shapes import OBSTACLE_SHAPES, ObstacleShape, solid

    OBSTACLE_SHAPES.register(ObstacleShape("triangle", TriangleTable, lambda e: solid(e.vertices)))

and ``[[obstacles.triangle]]`` is valid in a scenario that names the module in ``plugins``. The scenario
schema, the JSON Schema, the docs' ranges table, the CLI and ``Scenario.to_dict`` read the registry; no
other file knows a shape. Built-ins, in this order: ``circle`` and ``wall`` (the primitives themselves),
``polygon``, ``polyline``, ``rectangle``. See ``docs/plugins.md`` and ``docs/scenario-format.md``.
"""

import importlib

from pinswarm.shapes.base import OBSTACLE_SHAPES, Lowered, ObstacleShape, ShapeError
from pinswarm.shapes.layout import (
    MAX_PRIMITIVES,
    ObstacleLayout,
    lower_obstacles,
    obstacles_table,
    primitives_mapping,
    set_mapping,
)
from pinswarm.shapes.outline import chain, check_distinct, check_simple_polygon, solid

#: The built-in shapes, in registration order (circle and wall first: their primitives keep the indices
#: they had before shapes existed).
BUILT_IN = ("circle", "wall", "polygon", "polyline", "rectangle")
for _name in BUILT_IN:
    importlib.import_module(f"pinswarm.shapes.{_name}")

__all__ = [
    "BUILT_IN",
    "MAX_PRIMITIVES",
    "OBSTACLE_SHAPES",
    "Lowered",
    "ObstacleLayout",
    "ObstacleShape",
    "ShapeError",
    "chain",
    "check_distinct",
    "check_simple_polygon",
    "lower_obstacles",
    "obstacles_table",
    "primitives_mapping",
    "set_mapping",
    "solid",
]
