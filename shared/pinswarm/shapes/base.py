"""The obstacle-shape registry and what a shape is: a typed scenario entry plus its lowering.

A shape registers an :class:`ObstacleShape`: its ``name`` (the TOML array ``[[obstacles.<name>]]``), the
pydantic ``model`` of one entry (a :class:`pinswarm.scenario.model.Table`), and ``lower(entry)``, which
returns the exact primitives the kernels handle (:class:`Lowered`: circles, walls, and the areas whose
inside is solid). :mod:`pinswarm.shapes.layout` lowers a whole ``[obstacles]`` table.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pinswarm.geometry import Circle, Wall
from pinswarm.registry import Registry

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
