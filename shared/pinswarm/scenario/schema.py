"""Scenario format: a TOML (or JSON / dict) description of one run, validated into a frozen :class:`Scenario`.

Format (version 1)
==================

Units: metres, seconds, radians never appear. A *point* is ``[x, y]``; a *rectangle* is an inline table
``{xmin = .., xmax = .., ymin = .., ymax = ..}`` with ``xmin < xmax`` and ``ymin < ymax``. Integers are
accepted wherever a number is; booleans are never numbers. Every key not listed here is an error.

Top level
    ``format``      int, default 1 -- the schema version (only 1 exists).
    ``seed``        int >= 0, default 0 -- the run's seed; every random draw derives from it.

``[scenario]``
    ``name``        string, default: the file name without ``.toml``.
    ``description`` string, default ``""``.

``[agents]``
    ``count``       int >= 1, required.
    Exactly one of:

    ``positions``   array of ``count`` points -- explicit start. Each must lie within ``world.bounds`` and
                    outside every obstacle.
    ``region``      rectangle inside ``world.bounds`` -- generated start, with

        ``start``         ``"random-connected"`` (default): uniform points in the region (points falling
                          inside an obstacle are redrawn), the whole draw repeated until the proximity
                          graph (edges between agents closer than ``params.r``) is connected.
                          ``"lattice"``: a triangular lattice of spacing ``params.d`` (rows along x), the
                          ``count`` nodes nearest the region centre (an ellipse with the region's aspect
                          ratio), centred on the region, plus uniform jitter in ``[-jitter, jitter]²``;
                          the unjittered lattice must fit in the region shrunk by ``jitter`` and clear the
                          obstacles; the jitter is redrawn until the graph is connected and no agent is
                          inside an obstacle.
        ``jitter``        number >= 0 (m), default 0.1; lattice only.
        ``max_attempts``  int >= 1, default 1000; draws before giving up with an error.

    ``velocity``    a point ``[vx, vy]`` given to every agent, or an array of ``count`` points (one per
                    agent); default ``[0, 0]``.

    Random starts use only ``numpy.random.default_rng(numpy.random.SeedSequence(seed).spawn(1)[0])`` (a
    child stream of the seed of its own), so the same seed always gives the same positions and other
    random consumers do not shift them.

``[[obstacles.circle]]`` (any number)
    ``center`` point; ``radius`` number > 0.
``[[obstacles.wall]]`` (any number)
    ``start`` point; ``end`` point, different from ``start`` (a finite segment).

``[goal]``
    ``position``    point, the swarm goal; inside ``world.bounds`` and outside every obstacle. Required
                    unless ``[waypoints]`` is given (then it defaults to the last waypoint).

``[world]``
    ``bounds``       rectangle, required -- the map.
    ``dt``           number > 0 (s), default 0.02. <= 0.05 recommended; above 0.06 is an error (explicit
                     Euler on the alignment term is unstable there).
    ``duration``     number > 0 (s), required; ``n_ticks = round(duration / dt)`` >= 1.
    ``comm_delay``   number >= 0 (s), default ``dt`` -- the per-link delay Δt of eq 14. Must be an integer
                     multiple of ``dt`` (``|comm_delay/dt - round(comm_delay/dt)| <= 1e-9``);
                     ``delay_ticks = round(comm_delay / dt)``.
    ``record_every`` int >= 1 (ticks), default 1.

``[control]``
    ``operators``              int, 1 <= operators <= count, default 1. ``N_min = count // operators``
                               (§4.1: 10 agents, 3 operators -> N_min = 3).
    ``pin_selection``          ``"gramian"`` (default), ``"random"`` or ``"degree"``.
    ``gramian_horizon``        int >= 1; absent (or null in JSON) = the group size.
    ``split``                  bool, default true -- active splitting (§3.2).
    ``split_debounce``         number >= 0 (s), default 0.2; ``split_debounce_ticks = round(. / dt)``.
    ``acceptance_radius``      number > 0 (m), default 0.5 -- a waypoint counts as reached within it.
    ``waypoint_spacing``       number > 0 (m), default 1.0 -- planned paths are resampled at it.
    ``planner``                ``"rrt"`` (default, the paper's), ``"rrtconnect"`` or ``"rrtstar"``.
    ``planner_max_iterations`` int >= 1, default 20000.
    ``planner_refine``         bool, default false -- plan with the refined setting
                               (:func:`pinswarm.planning.refined`: shortest, taut routes). Off by
                               default: taut routes run along the r' band of an obstacle, and the
                               flank agents of a wide group dip into it (docs/choices.md).
    ``plan_clearance``         ``"footprint"`` (default) or ``"r_prime"`` -- under the safe model the
                               operators plan for the group's footprint (r' plus the group's radius
                               where the map allows it); ``"r_prime"`` keeps the paper's r' (Table 1)
                               while the rest of the safe model stays on. The paper model always
                               plans at r'.
    ``informed``               bool, default false -- true gives every agent the navigation term
                               (plain-flocking baseline).
    ``waypoint_advance``       which point must reach a waypoint before the next is served:
                               ``"auto"`` (default: ``"progress"`` under the safe model with a planned
                               path, else ``"pin"``), ``"pin"`` (the paper's operator: the pin, or the
                               centre of a minimal group, whose virtual node the pin steers), ``"centroid"``
                               (the paper's operator, testing the group's centre: §4.2's waypoints "define
                               the desired position of the geometric center") or ``"progress"`` (the
                               group-aware operator of the safe model: the group's progress along its
                               path; needs a planned path, not ``[waypoints]``).
    ``reference_speed``        number >= 0 (m/s), default 0 -- the reference velocity p_goal of eq 16:
                               0 as in the paper, or the path's direction at this speed (the paper's
                               operator only: not with ``waypoint_advance`` resolving to ``"progress"``).

``[params]``
    Any field of :class:`pinswarm.params.Params` (Table 1 and errata); an unknown name or a bad value is
    an error naming ``params.<name>``.

``[[faults.agent]]`` (any number)
    ``id`` agent id in ``0..count-1`` (each at most once); ``at`` number >= 0 (s) -- the agent fails at
    tick ``round(at / dt)`` (a fault after the end never fires).

``[waypoints]`` (optional)
    ``path``    array of >= 1 points -- the operator follows these waypoints instead of planning (the
                paper's §4.2 protocol). Each must lie in the bounds and outside every obstacle.
    ``origin``  ``"absolute"`` (default) or ``"centroid"``: the path is offsets from the centroid of the
                initial positions (so a random start still gets "waypoints from the start centroid").

``[resolved]`` (optional; written by :meth:`Scenario.to_dict`)
    Derived values (``n_agents``, ``n_ticks``, ``delay_ticks``, ``split_debounce_ticks``, ``n_min``,
    ``faults`` as ``[id, tick]`` pairs, informational ``start`` and ``source``). When present they are
    checked against the values the scenario resolves to, so a recorded scenario cannot silently change
    meaning.

Errors
======

Every problem raises :class:`ScenarioError` whose ``field`` is the dotted path of the culprit and whose
``str`` is ``"<field>: <message>"``, e.g. ``agents.count: must be >= 1``,
``obstacles.circle[2].radius: must be > 0, got -1.0``, ``control.operators: 5 operators for 3 agents``,
``goal.position: inside obstacle obstacles.circle[0]``, ``world.bounds: goal outside bounds``,
``agents.colour: unknown key``.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import PurePath
from typing import Any

import numpy as np

from pinswarm.geometry import Bounds, Circle, ObstacleSet, Wall, segment_distance
from pinswarm.params import ParameterError, Params
from pinswarm.scenario.start import StartError, lattice_start, random_connected_start, start_rng

FORMAT_VERSION = 1
DEFAULT_DT = 0.02
DT_RECOMMENDED = 0.05
DT_MAX = 0.06
MULTIPLE_TOL = 1e-9
PIN_SELECTIONS = ("gramian", "random", "degree")
PLANNERS = ("rrt", "rrtconnect", "rrtstar")
START_MODES = ("random-connected", "lattice")
PLAN_CLEARANCES = ("footprint", "r_prime")
WAYPOINT_ORIGINS = ("absolute", "centroid")
WAYPOINT_ADVANCES = ("auto", "pin", "centroid", "progress")

_TOP_KEYS = (
    "format seed scenario agents obstacles goal world control params faults waypoints resolved"
).split()
_AGENT_KEYS = ("count", "positions", "region", "start", "jitter", "max_attempts", "velocity")
_WORLD_KEYS = ("bounds", "dt", "duration", "comm_delay", "record_every")
_CONTROL_KEYS = (
    "operators pin_selection gramian_horizon split split_debounce acceptance_radius waypoint_spacing "
    "planner planner_max_iterations planner_refine plan_clearance informed waypoint_advance reference_speed"
).split()
_RESOLVED_KEYS = ("n_agents", "n_ticks", "delay_ticks", "split_debounce_ticks", "n_min", "faults")
_RESOLVED_INFO = ("start", "source")


class ScenarioError(ValueError):
    """A scenario is invalid; ``field`` is the culprit's dotted path (``"obstacles.circle[2].radius"``)."""

    def __init__(self, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message

    def __reduce__(self):
        return (type(self), (self.field, self.message))


# ---------------------------------------------------------------------------------------------- helpers


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _tname(value: Any) -> str:
    if isinstance(value, bool | np.bool_):
        return "boolean"
    if isinstance(value, numbers.Integral):
        return "integer"
    if isinstance(value, numbers.Real):
        return "float"
    if isinstance(value, str):
        return "string"
    if isinstance(value, list | tuple | np.ndarray):
        return "array"
    if isinstance(value, Mapping):
        return "table"
    return type(value).__name__


def _table(value: Any, path: str, allowed: tuple[str, ...] | list[str]) -> Mapping:
    if not isinstance(value, Mapping):
        raise ScenarioError(path or "<root>", f"must be a table, got {_tname(value)}")
    for key in value:
        if key not in allowed:
            raise ScenarioError(_join(path, str(key)), f"unknown key (allowed: {', '.join(allowed)})")
    return value


def _required(table: Mapping, key: str, path: str) -> Any:
    if key not in table:
        raise ScenarioError(_join(path, key), "required")
    return table[key]


def _float(value: Any, path: str, *, gt: float | None = None, ge: float | None = None) -> float:
    if not isinstance(value, numbers.Real) or isinstance(value, bool | np.bool_):
        raise ScenarioError(path, f"must be a number, got {_tname(value)} {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise ScenarioError(path, f"must be finite, got {x!r}")
    if gt is not None and not x > gt:
        raise ScenarioError(path, f"must be > {gt:g}, got {x!r}")
    if ge is not None and not x >= ge:
        raise ScenarioError(path, f"must be >= {ge:g}, got {x!r}")
    return x


def _int(value: Any, path: str, *, ge: int | None = None) -> int:
    if not isinstance(value, numbers.Integral) or isinstance(value, bool | np.bool_):
        raise ScenarioError(path, f"must be an integer, got {_tname(value)} {value!r}")
    x = int(value)
    if ge is not None and x < ge:
        raise ScenarioError(path, f"must be >= {ge}, got {x}")
    return x


def _bool(value: Any, path: str) -> bool:
    if not isinstance(value, bool | np.bool_):
        raise ScenarioError(path, f"must be true or false, got {_tname(value)} {value!r}")
    return bool(value)


def _str(value: Any, path: str, choices: tuple[str, ...] | None = None) -> str:
    if not isinstance(value, str):
        raise ScenarioError(path, f"must be a string, got {_tname(value)} {value!r}")
    if choices is not None and value not in choices:
        raise ScenarioError(path, f"must be one of {', '.join(map(repr, choices))}; got {value!r}")
    return value


def _is_seq(value: Any) -> bool:
    return isinstance(value, list | tuple | np.ndarray)


def _point(value: Any, path: str) -> tuple[float, float]:
    if not _is_seq(value) or len(value) != 2:
        raise ScenarioError(path, f"must be a point [x, y], got {value!r}")
    return (_float(value[0], f"{path}[0]"), _float(value[1], f"{path}[1]"))


def _points(value: Any, path: str) -> np.ndarray:
    if not _is_seq(value) or len(value) == 0:
        raise ScenarioError(path, f"must be a non-empty array of points [[x, y], ...], got {value!r}")
    return np.array([_point(v, f"{path}[{i}]") for i, v in enumerate(value)], dtype=float).reshape(-1, 2)


def _rect(value: Any, path: str) -> Bounds:
    keys = ("xmin", "xmax", "ymin", "ymax")
    table = _table(value, path, keys)
    v = {k: _float(_required(table, k, path), _join(path, k)) for k in keys}
    if not v["xmin"] < v["xmax"]:
        raise ScenarioError(path, f"xmin must be < xmax, got {v['xmin']} >= {v['xmax']}")
    if not v["ymin"] < v["ymax"]:
        raise ScenarioError(path, f"ymin must be < ymax, got {v['ymin']} >= {v['ymax']}")
    return Bounds(**v)


def _ticks_exact(seconds: float, dt: float, path: str) -> int:
    k = round(seconds / dt)
    if abs(seconds / dt - k) > MULTIPLE_TOL:
        raise ScenarioError(path, f"{seconds} s is not an integer multiple of world.dt = {dt} s")
    return k


def obstacle_containing(points: np.ndarray, obstacles: ObstacleSet) -> list[str | None]:
    """For each point, the field name of the first obstacle containing it (``"obstacles.circle[0]"``)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    out: list[str | None] = [None] * len(pts)
    if obstacles.n_circles:
        dist = np.linalg.norm(pts[:, None, :] - obstacles.circle_centers[None], axis=2)
        inside = dist <= obstacles.circle_radii[None]
        for i in np.flatnonzero(inside.any(axis=1)):
            out[i] = f"obstacles.circle[{int(np.argmax(inside[i]))}]"
    if obstacles.n_walls:
        on = segment_distance(pts, obstacles.wall_starts, obstacles.wall_ends) <= 0.0
        for i in np.flatnonzero(on.any(axis=1)):
            out[i] = out[i] or f"obstacles.wall[{int(np.argmax(on[i]))}]"
    return out


def _check_placed(points: np.ndarray, path: str, bounds: Bounds, obstacles: ObstacleSet) -> None:
    """Each point must lie within ``bounds`` and outside every obstacle; ``path[i]`` names point i."""
    for i, name in enumerate(obstacle_containing(points, obstacles)):
        x, y = points[i]
        if not bounds.contains(x, y):
            raise ScenarioError(f"{path}[{i}]", f"({x:g}, {y:g}) is outside world.bounds")
        if name is not None:
            raise ScenarioError(f"{path}[{i}]", f"inside obstacle {name}")


def apply_overrides(mapping: Mapping, overrides: Mapping[str, Any] | None) -> dict:
    """A deep copy of ``mapping`` with ``overrides`` applied.

    Keys are dotted table paths (``"world.duration"``, ``"params.c1_alpha"``, ``"seed"``); a table value is
    merged into the existing table, any other value replaces it, and ``None`` deletes the key (e.g.
    ``{"agents.positions": None, "agents.region": {...}}``).
    """
    out = copy.deepcopy(dict(mapping))

    def merge(node: dict, key: str, value: Any) -> None:
        if value is None:
            node.pop(key, None)
        elif isinstance(value, Mapping) and isinstance(node.get(key), dict):
            for k, v in value.items():
                merge(node[key], k, v)
        else:
            node[key] = copy.deepcopy(dict(value) if isinstance(value, Mapping) else value)

    for key, value in (overrides or {}).items():
        parts = str(key).split(".")
        node = out
        for depth, part in enumerate(parts[:-1]):
            nxt = node.get(part)
            if nxt is None:
                nxt = node[part] = {}
            elif not isinstance(nxt, dict):
                raise ScenarioError(".".join(parts[: depth + 1]), f"is not a table; cannot override {key}")
            node = nxt
        merge(node, parts[-1], value)
    return out


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _pts_list(a: np.ndarray) -> list[list[float]]:
    return [[float(x), float(y)] for x, y in np.asarray(a, dtype=float).reshape(-1, 2)]


# --------------------------------------------------------------------------------------------- Scenario


@dataclass(frozen=True, eq=False)
class Scenario:
    """One fully resolved run description. Build it with :func:`parse_scenario` / ``load_scenario``.

    Times are stored both in seconds (``dt``, ``duration``) and ticks (``n_ticks``, ``delay_ticks``,
    ``split_debounce_ticks``, the fault ticks). Arrays are read-only float64. ``spec`` is the input mapping
    it was parsed from (used by :meth:`replace`). Equality compares :meth:`to_dict` without the
    informational ``source`` and ``start``.
    """

    name: str
    description: str
    seed: int
    n_agents: int
    initial_q: np.ndarray  # (N, 2)
    initial_p: np.ndarray  # (N, 2)
    obstacles: ObstacleSet
    bounds: Bounds
    goal: tuple[float, float]
    dt: float
    duration: float
    delay_ticks: int
    n_ticks: int
    record_every: int
    operators: int
    pin_selection: str
    gramian_horizon: int | None
    split: bool
    split_debounce_ticks: int
    acceptance_radius: float
    waypoint_spacing: float
    planner: str
    planner_max_iterations: int
    planner_refine: bool
    informed: bool
    params: Params
    faults: tuple[tuple[int, int], ...]  # (agent_id, tick), sorted by (tick, id)
    explicit_waypoints: np.ndarray | None  # (M, 2) absolute
    source: str
    start: str = "explicit"  # how initial_q was made: explicit | random-connected | lattice
    plan_clearance: str = "footprint"
    waypoint_advance: str = "auto"
    reference_speed: float = 0.0
    spec: dict = field(default_factory=dict, repr=False)

    # Derived values.
    @property
    def comm_delay(self) -> float:
        """Δt in seconds (``delay_ticks * dt``)."""
        return self.delay_ticks * self.dt

    @property
    def split_debounce(self) -> float:
        return self.split_debounce_ticks * self.dt

    @property
    def waypoint_rule(self) -> str:
        """``control.waypoint_advance`` resolved: ``"pin"``, ``"centroid"`` or ``"progress"``."""
        if self.waypoint_advance != "auto":
            return self.waypoint_advance
        return "progress" if self.params.safe and self.explicit_waypoints is None else "pin"

    @property
    def n_min(self) -> int:
        """N_min = n_agents // operators: at most ``operators`` groups of >= N_min agents can exist."""
        return self.n_agents // self.operators

    def to_dict(self) -> dict[str, Any]:
        """The resolved scenario as plain JSON types; itself a valid scenario mapping (explicit start)."""
        d: dict[str, Any] = {
            "format": FORMAT_VERSION,
            "seed": int(self.seed),
            "scenario": {"name": self.name, "description": self.description},
            "agents": {
                "count": int(self.n_agents),
                "positions": _pts_list(self.initial_q),
                "velocity": _pts_list(self.initial_p),
            },
            "obstacles": {
                "circle": [
                    {"center": [float(c.center[0]), float(c.center[1])], "radius": float(c.radius)}
                    for c in self.obstacles.circles
                ],
                "wall": [
                    {
                        "start": [float(w.start[0]), float(w.start[1])],
                        "end": [float(w.end[0]), float(w.end[1])],
                    }
                    for w in self.obstacles.walls
                ],
            },
            "goal": {"position": [float(self.goal[0]), float(self.goal[1])]},
            "world": {
                "bounds": {k: float(getattr(self.bounds, k)) for k in ("xmin", "xmax", "ymin", "ymax")},
                "dt": float(self.dt),
                "duration": float(self.duration),
                "comm_delay": float(self.comm_delay),
                "record_every": int(self.record_every),
            },
            "control": {
                "operators": int(self.operators),
                "pin_selection": self.pin_selection,
                "gramian_horizon": None if self.gramian_horizon is None else int(self.gramian_horizon),
                "split": bool(self.split),
                "split_debounce": float(self.split_debounce),
                "acceptance_radius": float(self.acceptance_radius),
                "waypoint_spacing": float(self.waypoint_spacing),
                "planner": self.planner,
                "planner_max_iterations": int(self.planner_max_iterations),
                "planner_refine": bool(self.planner_refine),
                "plan_clearance": self.plan_clearance,
                "informed": bool(self.informed),
                "waypoint_advance": self.waypoint_advance,
                "reference_speed": float(self.reference_speed),
            },
            "params": self.params.to_dict(),
            "faults": {"agent": [{"id": int(a), "at": float(t * self.dt)} for a, t in self.faults]},
        }
        if self.explicit_waypoints is not None:
            d["waypoints"] = {"path": _pts_list(self.explicit_waypoints), "origin": "absolute"}
        d["resolved"] = {
            "n_agents": int(self.n_agents),
            "n_ticks": int(self.n_ticks),
            "delay_ticks": int(self.delay_ticks),
            "split_debounce_ticks": int(self.split_debounce_ticks),
            "n_min": int(self.n_min),
            "faults": [[int(a), int(t)] for a, t in self.faults],
            "start": self.start,
            "source": self.source,
        }
        return d

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Scenario):
            return NotImplemented
        mine, theirs = self.to_dict(), other.to_dict()
        for d in (mine, theirs):
            for key in _RESOLVED_INFO:
                d["resolved"].pop(key)
        return mine == theirs

    __hash__ = None  # type: ignore[assignment]

    def replace(self, **changes: Any) -> Scenario:
        """A new scenario with fields changed, re-derived and re-validated from :attr:`spec`.

        The change is written into the input mapping and the mapping is parsed again, so ``seed=`` redraws
        a random start, ``dt=`` re-derives every tick count from its seconds, and ``initial_q=`` makes the
        start explicit. Tick fields (``n_ticks``, ``delay_ticks``, ``split_debounce_ticks``, ``faults``)
        are converted to seconds with the new ``dt``. ``params`` takes a Params or a dict of overrides.
        ``start`` and ``spec`` cannot be replaced.
        """
        unknown = set(changes) - {f.name for f in dataclasses.fields(self)} | (
            set(changes) & {"start", "spec"}
        )
        if unknown:
            raise TypeError(f"Scenario.replace: cannot replace {', '.join(sorted(unknown))}")
        spec = copy.deepcopy(self.spec)
        spec.pop("resolved", None)
        dt = float(changes.get("dt", self.dt))
        source = changes.pop("source", self.source)

        def put(path: str, value: Any) -> None:
            node = spec
            parts = path.split(".")
            for part in parts[:-1]:
                if not isinstance(node.get(part), dict):
                    node[part] = {}
                node = node[part]
            if value is None:
                node.pop(parts[-1], None)
            else:
                node[parts[-1]] = value

        for key, value in changes.items():
            if key in _SIMPLE_PATHS:
                put(_SIMPLE_PATHS[key], value)
            elif key == "initial_q":
                for k in ("region", "start", "jitter", "max_attempts"):
                    put(f"agents.{k}", None)
                positions = np.asarray(value, dtype=float).tolist()
                put("agents.positions", positions)
                if "n_agents" not in changes:
                    put("agents.count", len(positions))
            elif key == "initial_p":
                put("agents.velocity", np.asarray(value, dtype=float).tolist())
            elif key == "obstacles":
                put("obstacles", _obstacles_mapping(value))
            elif key == "bounds":
                put("world.bounds", dataclasses.asdict(value))
            elif key == "goal":
                put("goal.position", [float(value[0]), float(value[1])])
            elif key == "params":
                if isinstance(value, Params):
                    put("params", value.to_dict())
                else:
                    spec.setdefault("params", {}).update(dict(value))
            elif key == "faults":
                put("faults", {"agent": [{"id": int(a), "at": int(t) * dt} for a, t in value]})
            elif key == "explicit_waypoints":
                put("waypoints", None if value is None else {"path": np.asarray(value, float).tolist()})
            elif key == "delay_ticks":
                put("world.comm_delay", int(value) * dt)
            elif key == "n_ticks":
                put("world.duration", int(value) * dt)
            elif key == "split_debounce_ticks":
                put("control.split_debounce", int(value) * dt)
        return parse_scenario(spec, source)


_SIMPLE_PATHS = {
    "name": "scenario.name",
    "description": "scenario.description",
    "seed": "seed",
    "n_agents": "agents.count",
    "dt": "world.dt",
    "duration": "world.duration",
    "record_every": "world.record_every",
    **{k: f"control.{k}" for k in _CONTROL_KEYS if k != "split_debounce"},
}


def _obstacles_mapping(obstacles: ObstacleSet) -> dict:
    return {
        "circle": [
            {"center": list(map(float, c.center)), "radius": float(c.radius)} for c in obstacles.circles
        ],
        "wall": [
            {"start": list(map(float, w.start)), "end": list(map(float, w.end))} for w in obstacles.walls
        ],
    }


# ---------------------------------------------------------------------------------------------- parsing


def _default_name(source: str) -> str:
    stem = PurePath(source.removeprefix("bundled:")).stem.strip("<>")
    return stem or "inline"


def _params(value: Any) -> Params:
    table = _table(value, "params", [f.name for f in dataclasses.fields(Params)])
    defaults = Params()
    coerced = {}
    for key, v in table.items():
        default = getattr(defaults, key)
        if (
            isinstance(default, float)
            and isinstance(v, numbers.Integral)
            and not isinstance(v, bool | np.bool_)
        ):
            v = float(v)
        coerced[key] = v
    try:
        return Params.from_overrides(coerced)
    except ParameterError as exc:
        message = str(exc).removeprefix(f"{exc.field}: ")
        raise ScenarioError(f"params.{exc.field}", message) from None


def _obstacles(value: Any) -> ObstacleSet:
    table = _table(value, "obstacles", ("circle", "wall"))
    circles, walls = [], []
    for kind, keys in (("circle", ("center", "radius")), ("wall", ("start", "end"))):
        entries = table.get(kind, [])
        if not _is_seq(entries):
            raise ScenarioError(f"obstacles.{kind}", f"must be an array of tables ([[obstacles.{kind}]])")
        for i, entry in enumerate(entries):
            path = f"obstacles.{kind}[{i}]"
            t = _table(entry, path, keys)
            if kind == "circle":
                center = _point(_required(t, "center", path), f"{path}.center")
                radius = _float(_required(t, "radius", path), f"{path}.radius", gt=0.0)
                circles.append(Circle(center=center, radius=radius))
            else:
                start = _point(_required(t, "start", path), f"{path}.start")
                end = _point(_required(t, "end", path), f"{path}.end")
                if math.dist(start, end) <= 1e-9:
                    raise ScenarioError(f"{path}.end", "equals start (degenerate wall)")
                walls.append(Wall(start=start, end=end))
    return ObstacleSet(circles=tuple(circles), walls=tuple(walls))


def _agents(value: Any, seed: int, bounds: Bounds, obstacles: ObstacleSet, params: Params):
    agents = _table(value, "agents", _AGENT_KEYS)
    n = _int(_required(agents, "count", "agents"), "agents.count", ge=1)
    has_positions, has_region = "positions" in agents, "region" in agents
    if has_positions == has_region:
        raise ScenarioError("agents", "give exactly one of positions = [[x, y], ...] or region = {...}")
    if has_positions:
        for key in ("start", "jitter", "max_attempts"):
            if key in agents:
                raise ScenarioError(f"agents.{key}", "only used with region (a generated start)")
        q = _points(agents["positions"], "agents.positions")
        if len(q) != n:
            raise ScenarioError("agents.positions", f"{len(q)} positions for count = {n}")
        _check_placed(q, "agents.positions", bounds, obstacles)
        start = "explicit"
    else:
        region = _rect(agents["region"], "agents.region")
        if not (bounds.contains(region.xmin, region.ymin) and bounds.contains(region.xmax, region.ymax)):
            raise ScenarioError("agents.region", "extends outside world.bounds")
        start = _str(agents.get("start", "random-connected"), "agents.start", START_MODES)
        if "jitter" in agents and start != "lattice":
            raise ScenarioError("agents.jitter", "only used with start = 'lattice'")
        jitter = _float(agents.get("jitter", 0.1), "agents.jitter", ge=0.0)
        attempts = _int(agents.get("max_attempts", 1000), "agents.max_attempts", ge=1)
        rng = start_rng(seed)
        try:
            if start == "lattice":
                q = lattice_start(rng, n, region, params.d, jitter, params.r, obstacles, attempts)
            else:
                q = random_connected_start(rng, n, region, params.r, obstacles, attempts)
        except StartError as exc:
            raise ScenarioError(f"agents.{exc.key}", str(exc)) from None
    velocity = agents.get("velocity", [0.0, 0.0])
    if _is_seq(velocity) and len(velocity) > 0 and all(_is_seq(v) for v in velocity):
        p = _points(velocity, "agents.velocity")
        if len(p) != n:
            raise ScenarioError("agents.velocity", f"{len(p)} velocities for count = {n}")
    else:
        p = np.tile(np.array(_point(velocity, "agents.velocity")), (n, 1))
    return n, q, p, start


def parse_scenario(
    mapping: Mapping[str, Any], source: str = "<inline>", *, overrides: Mapping[str, Any] | None = None
) -> Scenario:
    """Validate a scenario mapping (parsed TOML, JSON or a dict) into a :class:`Scenario`.

    ``source`` names where it came from (a path, ``"bundled:NAME"``, ``"<inline>"``); ``overrides`` are
    applied first (see :func:`apply_overrides`; they also drop a recorded ``[resolved]`` table).
    Raises :class:`ScenarioError`.
    """
    if not isinstance(mapping, Mapping):
        raise ScenarioError("<root>", f"must be a table, got {_tname(mapping)}")
    spec = apply_overrides(mapping, overrides)
    if overrides:
        spec.pop("resolved", None)  # overrides change the meaning on purpose
    root = _table(spec, "", _TOP_KEYS)
    fmt = _int(root.get("format", FORMAT_VERSION), "format")
    if fmt != FORMAT_VERSION:
        raise ScenarioError("format", f"unsupported version {fmt} (this build reads {FORMAT_VERSION})")
    seed = _int(root.get("seed", 0), "seed", ge=0)

    meta = _table(root.get("scenario", {}), "scenario", ("name", "description"))
    name = _str(meta.get("name", _default_name(source)), "scenario.name")
    description = _str(meta.get("description", ""), "scenario.description")

    world = _table(_required(root, "world", ""), "world", _WORLD_KEYS)
    bounds = _rect(_required(world, "bounds", "world"), "world.bounds")
    dt = _float(world.get("dt", DEFAULT_DT), "world.dt", gt=0.0)
    if dt > DT_MAX:
        raise ScenarioError(
            "world.dt",
            f"{dt} s is above {DT_MAX} s, where explicit Euler is unstable "
            f"({DT_RECOMMENDED} s or less advised)",
        )
    duration = _float(_required(world, "duration", "world"), "world.duration", gt=0.0)
    n_ticks = round(duration / dt)
    if n_ticks < 1:
        raise ScenarioError("world.duration", f"{duration} s is shorter than one step of {dt} s")
    comm_delay = _float(world.get("comm_delay", dt), "world.comm_delay", ge=0.0)
    delay_ticks = _ticks_exact(comm_delay, dt, "world.comm_delay")
    record_every = _int(world.get("record_every", 1), "world.record_every", ge=1)

    params = _params(root.get("params", {}))
    obstacles = _obstacles(root.get("obstacles", {}))
    n, q, p, start = _agents(_required(root, "agents", ""), seed, bounds, obstacles, params)

    waypoints = None
    if "waypoints" in root:
        wp = _table(root["waypoints"], "waypoints", ("path", "origin"))
        path = _points(_required(wp, "path", "waypoints"), "waypoints.path")
        if _str(wp.get("origin", "absolute"), "waypoints.origin", WAYPOINT_ORIGINS) == "centroid":
            path = path + q.mean(axis=0)
        _check_placed(path, "waypoints.path", bounds, obstacles)
        waypoints = path

    goal_table = _table(root.get("goal", {}), "goal", ("position",))
    if "position" in goal_table:
        goal = _point(goal_table["position"], "goal.position")
    elif waypoints is not None:
        goal = (float(waypoints[-1, 0]), float(waypoints[-1, 1]))
    else:
        raise ScenarioError("goal.position", "required (or give [waypoints].path)")
    if not bounds.contains(*goal):
        raise ScenarioError("world.bounds", f"goal ({goal[0]:g}, {goal[1]:g}) outside bounds")
    hit = obstacle_containing(np.array([goal]), obstacles)[0]
    if hit is not None:
        raise ScenarioError("goal.position", f"inside obstacle {hit}")

    control = _table(root.get("control", {}), "control", _CONTROL_KEYS)
    operators = _int(control.get("operators", 1), "control.operators", ge=1)
    if operators > n:
        raise ScenarioError("control.operators", f"{operators} operators for {n} agents")
    horizon = control.get("gramian_horizon")
    split_debounce = _float(control.get("split_debounce", 0.2), "control.split_debounce", ge=0.0)

    fault_table = _table(root.get("faults", {}), "faults", ("agent",))
    entries = fault_table.get("agent", [])
    if not _is_seq(entries):
        raise ScenarioError("faults.agent", "must be an array of tables ([[faults.agent]])")
    faults: dict[int, int] = {}
    for i, entry in enumerate(entries):
        path = f"faults.agent[{i}]"
        t = _table(entry, path, ("id", "at"))
        agent = _int(_required(t, "id", path), f"{path}.id", ge=0)
        if agent >= n:
            raise ScenarioError(f"{path}.id", f"no agent {agent} (ids are 0..{n - 1})")
        if agent in faults:
            raise ScenarioError(f"{path}.id", f"agent {agent} already has a fault")
        faults[agent] = round(_float(_required(t, "at", path), f"{path}.at", ge=0.0) / dt)

    scenario = Scenario(
        name=name,
        description=description,
        seed=seed,
        n_agents=n,
        initial_q=_frozen(q),
        initial_p=_frozen(p),
        obstacles=obstacles,
        bounds=bounds,
        goal=goal,
        dt=dt,
        duration=duration,
        delay_ticks=delay_ticks,
        n_ticks=n_ticks,
        record_every=record_every,
        operators=operators,
        pin_selection=_str(control.get("pin_selection", "gramian"), "control.pin_selection", PIN_SELECTIONS),
        gramian_horizon=None if horizon is None else _int(horizon, "control.gramian_horizon", ge=1),
        split=_bool(control.get("split", True), "control.split"),
        split_debounce_ticks=round(split_debounce / dt),
        acceptance_radius=_float(control.get("acceptance_radius", 0.5), "control.acceptance_radius", gt=0.0),
        waypoint_spacing=_float(control.get("waypoint_spacing", 1.0), "control.waypoint_spacing", gt=0.0),
        planner=_str(control.get("planner", "rrt"), "control.planner", PLANNERS),
        planner_max_iterations=_int(
            control.get("planner_max_iterations", 20000), "control.planner_max_iterations", ge=1
        ),
        planner_refine=_bool(control.get("planner_refine", False), "control.planner_refine"),
        informed=_bool(control.get("informed", False), "control.informed"),
        plan_clearance=_str(
            control.get("plan_clearance", "footprint"), "control.plan_clearance", PLAN_CLEARANCES
        ),
        waypoint_advance=_str(
            control.get("waypoint_advance", "auto"), "control.waypoint_advance", WAYPOINT_ADVANCES
        ),
        reference_speed=_float(control.get("reference_speed", 0.0), "control.reference_speed", ge=0.0),
        params=params,
        faults=tuple(sorted(((a, t) for a, t in faults.items()), key=lambda at: (at[1], at[0]))),
        explicit_waypoints=None if waypoints is None else _frozen(waypoints),
        source=source,
        start=start,
        spec=spec,
    )

    if scenario.waypoint_advance == "progress" and waypoints is not None:
        raise ScenarioError(
            "control.waypoint_advance", "'progress' follows a planned path; [waypoints] are served as given"
        )
    if scenario.reference_speed > 0 and scenario.waypoint_rule == "progress":
        raise ScenarioError(
            "control.reference_speed",
            "applies to the paper's operator (waypoint_advance 'pin' or 'centroid'), not to the group-aware "
            "one (waypoint_advance 'progress', the safe model's default with a planned path)",
        )
    if "resolved" in root:
        recorded = _table(root["resolved"], "resolved", _RESOLVED_KEYS + _RESOLVED_INFO)
        actual = scenario.to_dict()["resolved"]
        for key in _RESOLVED_KEYS:
            if key in recorded and _plain(recorded[key]) != actual[key]:
                raise ScenarioError(
                    f"resolved.{key}",
                    f"recorded {recorded[key]!r} but the scenario resolves to {actual[key]!r}",
                )
    return scenario


def _plain(value: Any) -> Any:
    if _is_seq(value):
        return [_plain(v) for v in value]
    return value
