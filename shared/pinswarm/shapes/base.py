"""The obstacle-shape registry and what a shape is: a typed scenario entry plus its lowering.

A shape registers an :class:`ObstacleShape`: its ``name`` (the TOML array ``[[obstacles.<name>]]``), the
pydantic ``model`` of one entry (a :class:`pinswarm.scenario.model.Table`), and ``lower(entry)``, which
returns the exact primitives the kernels handle (:class:`Lowered`: circles, walls, and the areas whose
inside is solid). :func:`lower_obstacles` lowers a validated ``[obstacles]`` table into one
:class:`pinswarm.geometry.ObstacleSet`, shape after shape in registration order (so ``circle`` and
``wall``, registered first, keep their indices), and remembers which entry each primitive came from.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pinswarm.geometry import Circle, ObstacleSet, Wall
from pinswarm.registry import Registry

#: Primitives of each kind (circles, walls) a whole map may lower to.
MAX_PRIMITIVES = 20_000
#: A lowered wall shorter than this is degenerate (m).
MIN_WALL_LENGTH = 1e-9


class ShapeError(ValueError):
    """A rule across an entry's keys that its model cannot state. ``key`` is the key to blame, relative to
    the entry (``"vertices"``, ``"vertices[3]"``, ``"end"``; ``""`` for the entry as a whole)."""

    def __init__(self, key: str, message: str):
        super().__init__(f"{key}: {message}" if key else message)
        self.key = key
        self.message = message


@dataclass(frozen=True)
class Lowered:
    """The primitives one entry stands for. An area's edges must be among ``walls`` (use :func:`solid`)."""

    circles: tuple[Circle, ...] = ()
    walls: tuple[Wall, ...] = ()
    areas: tuple[tuple[tuple[float, float], ...], ...] = ()


@dataclass(frozen=True)
class ObstacleShape:
    """One obstacle shape: ``[[obstacles.<name>]]`` entries validated by ``model``, lowered by ``lower``
    (which may raise :class:`ShapeError` naming a key of the entry)."""

    name: str
    model: type
    lower: Callable[[Any], Lowered]
    description: str = ""


OBSTACLE_SHAPES: Registry[ObstacleShape] = Registry("obstacle_shape", "obstacle shape")


# ------------------------------------------------------------------------------------------- helpers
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


# -------------------------------------------------------------------------------------------- layout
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
