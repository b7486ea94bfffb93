"""Lowering a whole ``[obstacles]`` table, and the table's model, from the shape registry.

:func:`lower_obstacles` lowers a validated table into one :class:`pinswarm.geometry.ObstacleSet`, shape
after shape in registration order (so ``circle`` and ``wall``, registered first, keep the indices they
had before shapes existed), checks each lowering (a plug-in's bug is an error naming its entry), and
remembers which entry each primitive came from, for the placement errors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from pinswarm.geometry import Circle, ObstacleSet, Wall
from pinswarm.shapes.base import MIN_WALL_LENGTH, OBSTACLE_SHAPES, Lowered, ShapeError

#: Primitives of each kind (circles, walls) a whole map may lower to.
MAX_PRIMITIVES = 20_000


@dataclass(frozen=True)
class ObstacleLayout:
    """A validated ``[obstacles]`` table lowered: the primitives, the entry each came from
    (``"obstacles.polygon[0]"``), and the table as plain JSON types (what ``Scenario.to_dict`` writes)."""

    obstacles: ObstacleSet
    circle_labels: tuple[str, ...] = ()
    wall_labels: tuple[str, ...] = ()
    area_labels: tuple[str, ...] = ()
    table: dict = field(default_factory=dict)


def _finite(*values) -> bool:
    return all(math.isfinite(v) for v in values)


def _check_lowered(low: Any) -> str | None:
    """Why a lowering's result is unusable (a plug-in's bug), or None. Plain floats (fast: every entry
    of a 20 000-primitive map passes here)."""
    if not isinstance(low, Lowered):
        return f"lower() returned {type(low).__name__}, not Lowered"
    for c in low.circles:
        (x, y), r = c.center, c.radius
        if not (_finite(x, y, r) and r > 0):
            return f"lowers to a bad circle {c} (finite centre, radius > 0)"
    for w in low.walls:
        (x0, y0), (x1, y1) = w.start, w.end
        if not _finite(x0, y0, x1, y1):
            return f"lowers to a wall with a non-finite end {w}"
        if math.hypot(x1 - x0, y1 - y0) <= MIN_WALL_LENGTH:
            return f"lowers to a zero-length wall at {w.start}"
    if low.areas:
        walls = {(tuple(map(float, w.start)), tuple(map(float, w.end))) for w in low.walls}
        for a in low.areas:
            if len(a) < 3 or not _finite(*(float(v) for p in a for v in p)):
                return "lowers to an area of fewer than 3 finite vertices"
            pts = [tuple(map(float, v)) for v in a]
            for u, v in zip(pts, pts[1:] + pts[:1], strict=True):
                if (u, v) not in walls and (v, u) not in walls:
                    return f"lowers to an area whose edge {u}-{v} is not one of its walls (use solid())"
    return None


def lower_obstacles(table: Any) -> tuple[ObstacleLayout, list[tuple[str, str]]]:
    """Lower a validated ``[obstacles]`` table; return the layout and the errors ``(field, message)``.

    Entries that fail are left out of the layout (the caller raises on any error)."""
    circles: list[Circle] = []
    walls: list[Wall] = []
    areas: list = []
    labels: tuple[list[str], list[str], list[str]] = ([], [], [])
    out_table: dict[str, list] = {}
    errors: list[tuple[str, str]] = []
    for kind in OBSTACLE_SHAPES.names():
        shape = OBSTACLE_SHAPES.get(kind)
        entries = getattr(table, kind, None) or []
        if entries or kind in ("circle", "wall"):
            out_table[kind] = [e.model_dump(mode="json") for e in entries]
        for i, entry in enumerate(entries):
            where = f"obstacles.{kind}[{i}]"
            try:
                low = shape.lower(entry)
                problem = _check_lowered(low)
            except ShapeError as exc:
                errors.append((f"{where}.{exc.key}" if exc.key else where, exc.message))
                continue
            except Exception as exc:  # a plug-in's bug: name the entry, not a traceback
                errors.append((where, f"lowering failed: {type(exc).__name__}: {exc}"))
                continue
            if problem:
                errors.append((where, problem))
                continue
            for items, new, names in zip(
                (circles, walls, areas), (low.circles, low.walls, low.areas), labels, strict=True
            ):
                items.extend(new)
                names.extend([where] * len(new))
    for noun, items in (("circles", circles), ("walls", walls)):
        if len(items) > MAX_PRIMITIVES:
            errors.append(("obstacles", f"lowers to {len(items)} {noun}, above {MAX_PRIMITIVES}"))
    layout = ObstacleLayout(
        ObstacleSet(circles=tuple(circles), walls=tuple(walls), areas=tuple(areas)),
        *(tuple(n) for n in labels),
        table=out_table,
    )
    return layout, errors


def obstacles_table():
    """The pydantic model of the ``[obstacles]`` table: one array of tables per registered shape."""
    from pydantic import Field, create_model

    from pinswarm.scenario import model as M

    key = tuple((name, id(OBSTACLE_SHAPES.get(name).model)) for name in OBSTACLE_SHAPES.names())
    cached = _TABLES.get(key)
    if cached is None:
        fields = {
            name: (
                list[OBSTACLE_SHAPES.get(name).model],
                Field(
                    default=[], max_length=M.MAX_OBSTACLES, description=OBSTACLE_SHAPES.get(name).description
                ),
            )
            for name in OBSTACLE_SHAPES.names()
        }
        cached = _TABLES[key] = create_model(
            "Obstacles",
            __base__=M.Table,
            __doc__="Obstacles, one array of tables per shape (pinswarm.shapes registry).",
            **fields,
        )
    return cached


_TABLES: dict[tuple, type] = {}


def primitives_mapping(obstacles: dict) -> dict[str, list[dict]]:
    """An ``[obstacles]`` mapping (as in ``Scenario.to_dict``) lowered to ``{"circle": [...], "wall": [...],
    "area": [...]}`` in plain JSON types: what a drawing needs, whatever the shapes."""
    layout, errors = lower_obstacles(obstacles_table().model_validate(obstacles))
    if errors:
        raise ValueError("; ".join(f"{f}: {m}" for f, m in errors))
    return set_mapping(layout.obstacles)


def set_mapping(obstacles: ObstacleSet) -> dict[str, list]:
    """An obstacle set's primitives as plain JSON types (``area``: each outline's vertices)."""
    return {
        "circle": [
            {"center": [float(c.center[0]), float(c.center[1])], "radius": float(c.radius)}
            for c in obstacles.circles
        ],
        "wall": [
            {"start": [float(w.start[0]), float(w.start[1])], "end": [float(w.end[0]), float(w.end[1])]}
            for w in obstacles.walls
        ],
        "area": [[[float(x), float(y)] for x, y in a] for a in obstacles.areas],
    }
