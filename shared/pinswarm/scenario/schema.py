"""Scenario validation: a TOML (or JSON / dict) mapping checked into a frozen :class:`Scenario`.

The format -- every table and key, its type, default and range -- is declared once, in
:mod:`pinswarm.scenario.model` (and described in ``docs/scenario-format.md``, whose ranges table is
generated from it). Validation has two passes, and each reports every problem it finds at once:

1. the models: types, ranges, unknown keys (with a "did you mean"), required keys;
2. the rules that span keys: ``xmin < xmax``; ``n_ticks = round(duration / dt) >= 1``; ``comm_delay`` a
   whole multiple of ``dt``; exactly one of ``agents.positions`` / ``agents.region``; points inside
   ``world.bounds`` and outside every obstacle; ``operators <= count``; fault ids below ``count``; the
   parameter rules of :class:`pinswarm.params.Params`; the start drawn (``start.py``); a recorded
   ``[resolved]`` table agreeing with what the scenario resolves to.

Before either pass the input is copied into plain Python types, refusing nesting deeper than
``MAX_DEPTH`` and more than ``MAX_NODES`` values (so hostile input cannot recurse or balloon), and the
modules named in ``plugins`` are imported (:mod:`pinswarm.plugins`), so their registered methods are
valid names.

Errors
======

:class:`ScenarioError`: ``field`` is the dotted path of the first culprit as written in the TOML
(``obstacles.circle[2].radius``), ``errors`` lists every ``(field, message)`` found, and ``str`` is
``"<field>: <message>"`` joined by ``"; "``, e.g. ``agents.count: must be >= 1, got 0``,
``control.operators: 5 operators for 3 agents``, ``goal.position: inside obstacle obstacles.circle[0]``,
``agents.colour: unknown key (did you mean 'count'?)``.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import PurePath
from typing import Any

import numpy as np
from pydantic import ValidationError

from pinswarm.geometry import Bounds, ObstacleSet, segment_distance
from pinswarm.params import ParameterError, Params
from pinswarm.scenario import model as M
from pinswarm.scenario.errors import ScenarioError, _loc, _model_errors, _short, _words
from pinswarm.scenario.mapping import MAX_DEPTH, MAX_NODES, apply_overrides, plain  # noqa: F401
from pinswarm.scenario.start import StartError, lattice_start, random_connected_start, start_rng
from pinswarm.shapes import ObstacleLayout, lower_obstacles

FORMAT_VERSION = M.FORMAT_VERSION
DEFAULT_DT = M.DEFAULT_DT
DT_RECOMMENDED = M.DT_RECOMMENDED
DT_MAX = M.DT_MAX
MULTIPLE_TOL = 1e-9
START_MODES = M.START_MODES
PLAN_CLEARANCES = M.PLAN_CLEARANCES
WAYPOINT_ORIGINS = M.WAYPOINT_ORIGINS
#: Neighbour pairs within ``params.r`` a start may have (each tick's graph and α terms scale with them).
MAX_PAIRS = 20_000_000
#: count x max_attempts budget of a generated start (each attempt draws and tests every agent).
START_BUDGET = 20_000_000

WAYPOINT_ADVANCES = M.WAYPOINT_ADVANCES
_RESOLVED_KEYS = ("n_agents", "n_ticks", "delay_ticks", "split_debounce_ticks", "n_min", "faults")
_RESOLVED_INFO = ("start", "source")


def _ticks_exact(seconds: float, dt: float) -> tuple[int, str | None]:
    k = round(seconds / dt)
    if abs(seconds / dt - k) > MULTIPLE_TOL:
        return k, f"{seconds} s is not an integer multiple of world.dt = {dt} s"
    return k, None


def obstacle_containing(points: np.ndarray, obstacles: ObstacleSet | ObstacleLayout) -> list[str | None]:
    """For each point, the field name of the first obstacle containing it (``"obstacles.circle[0]"``,
    ``"obstacles.polygon[1]"`` for a point inside that polygon's area or on its outline). Given a bare
    :class:`ObstacleSet`, the primitives are named ``obstacles.circle[i]``, ``obstacles.wall[i]``,
    ``obstacles.area[i]`` by their index in the set."""
    layout = obstacles if isinstance(obstacles, ObstacleLayout) else None
    obstacles = layout.obstacles if layout is not None else obstacles

    def label(kind: str, labels: tuple[str, ...] | None, k: int) -> str:
        return labels[k] if labels else f"obstacles.{kind}[{k}]"

    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    out: list[str | None] = [None] * len(pts)
    if obstacles.n_circles:
        dist = np.linalg.norm(pts[:, None, :] - obstacles.circle_centers[None], axis=2)
        inside = dist <= obstacles.circle_radii[None]
        for i in np.flatnonzero(inside.any(axis=1)):
            out[i] = label("circle", layout and layout.circle_labels, int(np.argmax(inside[i])))
    if obstacles.n_walls:
        on = segment_distance(pts, obstacles.wall_starts, obstacles.wall_ends) <= 0.0
        for i in np.flatnonzero(on.any(axis=1)):
            out[i] = out[i] or label("wall", layout and layout.wall_labels, int(np.argmax(on[i])))
    if obstacles.n_areas:
        within = obstacles.inside_area(pts)
        for i in np.flatnonzero(within.any(axis=1)):
            out[i] = out[i] or label("area", layout and layout.area_labels, int(np.argmax(within[i])))
    return out


def _placement_errors(points: np.ndarray, path: str, bounds: Bounds, obstacles: ObstacleLayout) -> list:
    """Each point must lie within ``bounds`` and outside every obstacle; ``path[i]`` names point i."""
    errors = []
    inside = np.ones(len(points), dtype=bool)
    if len(points) > 256:  # many points: test them in chunks, reporting at most 10
        names: list[str | None] = []
        for a in range(0, len(points), 256):
            names.extend(obstacle_containing(points[a : a + 256], obstacles))
    else:
        names = obstacle_containing(points, obstacles)
    for i, name in enumerate(names):
        x, y = points[i]
        inside[i] = bounds.contains(x, y)
        if not inside[i]:
            errors.append((f"{path}[{i}]", f"({x:g}, {y:g}) is outside world.bounds"))
        elif name is not None:
            errors.append((f"{path}[{i}]", f"inside obstacle {name}"))
        if len(errors) >= 10:
            break
    return errors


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
    plugins: tuple[str, ...] = ()  # modules imported before validation (absolute paths for .py files)
    terms: tuple[str, ...] = ()  # extra controller terms (pinswarm.components.terms), in order
    waypoint_advance: str = "auto"
    reference_speed: float = 0.0
    # The [obstacles] table as validated, one list per shape (pinswarm.shapes); ``obstacles`` is its
    # lowering. None: just the primitives of ``obstacles`` (written as circles and walls).
    obstacle_table: dict | None = field(default=None, repr=False)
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
            **({"plugins": list(self.plugins)} if self.plugins else {}),
            "scenario": {"name": self.name, "description": self.description},
            "agents": {
                "count": int(self.n_agents),
                "positions": _pts_list(self.initial_q),
                "velocity": _pts_list(self.initial_p),
            },
            "obstacles": plain(self.obstacle_table)
            if self.obstacle_table is not None
            else _obstacles_mapping(self.obstacles),
            "goal": {"position": [float(self.goal[0]), float(self.goal[1])]},
            "world": {
                "bounds": {k: float(getattr(self.bounds, k)) for k in ("xmin", "xmax", "ymin", "ymax")},
                "dt": float(self.dt),
                "duration": float(self.duration),
                "comm_delay": float(self.comm_delay),
                "record_every": int(self.record_every),
            },
            "control": {
                k: float(self.split_debounce) if k == "split_debounce" else getattr(self, k)
                for k in M.Control.model_fields
                if k != "terms"
            }
            | ({"terms": list(self.terms)} if self.terms else {}),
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
        ``obstacles`` takes an ``[obstacles]`` mapping (any registered shapes), or an ObstacleSet, written
        as its circles, its walls and one ``polygon`` per area (the walls then come back in the
        registry's order: the set's own walls first, the areas' outlines after).
        ``start`` and ``spec`` cannot be replaced.
        """
        unknown = set(changes) - {f.name for f in dataclasses.fields(self)} | (
            set(changes) & {"start", "spec", "plugins"}
        )
        if unknown:
            raise TypeError(f"Scenario.replace: cannot replace {', '.join(sorted(unknown))}")
        spec = plain(self.spec)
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
                put(
                    "obstacles", _obstacles_mapping(value) if isinstance(value, ObstacleSet) else plain(value)
                )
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
    **{k: f"control.{k}" for k in M.Control.model_fields if k != "split_debounce"},
}
_CONTROL_FIELDS = tuple(k for k in M.Control.model_fields if k != "split_debounce")


def _obstacles_mapping(obstacles: ObstacleSet) -> dict:
    """An obstacle set as an ``[obstacles]`` table: its circles and walls, each area as a ``polygon``
    (whose outline, among the walls, is then left out of them)."""
    from pinswarm.shapes import set_mapping

    prims = set_mapping(obstacles)
    edges = {
        (tuple(a), tuple(b))
        for outline in prims["area"]
        for a, b in zip(outline, outline[1:] + outline[:1], strict=True)
    }
    walls = [w for w in prims["wall"] if (tuple(w["start"]), tuple(w["end"])) not in edges]
    out = {"circle": prims["circle"], "wall": walls}
    if prims["area"]:
        out["polygon"] = [{"vertices": outline} for outline in prims["area"]]
    return out


# ---------------------------------------------------------------------------------------------- parsing


def safe_name(text: str) -> str:
    """``text`` made into a name of :data:`pinswarm.scenario.model.NAME_PATTERN` (a safe folder name):
    other characters become ``-``, leading ``. , + = @ -`` are dropped, at most 128 characters."""
    name = re.sub(r"[^A-Za-z0-9_.,+=@-]", "-", text)
    name = re.sub(r"^[.,+=@-]+", "", name)[:128]
    return name or "inline"


def _default_name(source: str) -> str:
    return safe_name(PurePath(source.removeprefix("bundled:")).stem.strip("<>"))


class _Problems:
    """The errors of the second pass, in the order found."""

    def __init__(self) -> None:
        self.items: list[tuple[str, str]] = []

    def add(self, where: str, message: str) -> None:
        self.items.append((where, message))

    def extend(self, items) -> None:
        self.items.extend(items)

    def __bool__(self) -> bool:
        return bool(self.items)


def _rect(r: M.Rect, path: str, errs: _Problems) -> Bounds | None:
    ok = True
    if not r.xmin < r.xmax:
        errs.add(path, f"xmin must be < xmax, got {r.xmin} >= {r.xmax}")
        ok = False
    if not r.ymin < r.ymax:
        errs.add(path, f"ymin must be < ymax, got {r.ymin} >= {r.ymax}")
        ok = False
    return Bounds(r.xmin, r.xmax, r.ymin, r.ymax) if ok else None


def _params(table, errs: _Problems) -> Params | None:
    try:
        return Params.from_overrides(table.model_dump(exclude_unset=True))
    except ParameterError as exc:
        errs.add(f"params.{exc.field}", str(exc).removeprefix(f"{exc.field}: "))
        return None


def _obstacles(table, errs: _Problems) -> ObstacleLayout:
    """The ``[obstacles]`` table lowered to primitives by the shape registry (:mod:`pinswarm.shapes`)."""
    layout, problems = lower_obstacles(table)
    errs.extend(problems)
    return layout


def _pairs_estimate(n: int, area: float, r: float) -> float:
    """Expected neighbour pairs within ``r`` of ``n`` uniform points in ``area`` (capped at all pairs)."""
    return min(n * (n - 1) / 2.0, n * n * math.pi * r * r / (2.0 * max(area, 1e-300)))


def _velocity(value: Any, n: int, errs: _Problems) -> np.ndarray | None:
    if value is None:
        return np.zeros((n, 2))
    point = M.Point

    from pydantic import TypeAdapter

    try:
        if isinstance(value, list) and value and all(isinstance(v, list) for v in value):
            p = np.array(TypeAdapter(list[point]).validate_python(value), dtype=float).reshape(-1, 2)
            if len(p) != n:
                errs.add("agents.velocity", f"{len(p)} velocities for count = {n}")
                return None
            return p
        return np.tile(np.array(TypeAdapter(point).validate_python(value), dtype=float), (n, 1))
    except ValidationError as exc:
        errs.extend(
            (_loc(("agents", "velocity", *e["loc"])), _words(e)) for e in exc.errors(include_url=False)
        )
        return None


def _speed_errors(p: np.ndarray, errs: _Problems) -> None:
    bad = np.flatnonzero(np.abs(p).max(axis=1) > M.SPEED_MAX) if len(p) else []
    if len(bad):
        errs.add("agents.velocity", f"components must lie in [-{M.SPEED_MAX:g}, {M.SPEED_MAX:g}] m/s")


def _agents(a: M.Agents, seed: int, bounds, layout: ObstacleLayout, params, errs: _Problems):
    """(q, p, start) of the agents, or None where the errors so far make it impossible."""
    obstacles = layout.obstacles
    n = a.count
    given = a.model_fields_set
    if (a.positions is None) == (a.region is None):
        errs.add("agents", "give exactly one of positions = [[x, y], ...] or region = {...}")
        return None
    n_obstacles = obstacles.n_circles + obstacles.n_walls
    if n * n_obstacles > M.MAX_AGENTS * 200:
        errs.add(
            "agents.count", f"{n} agents x {n_obstacles} obstacles is above {M.MAX_AGENTS * 200:.0e} pairs"
        )
        return None
    if a.positions is not None:
        for key in ("start", "jitter", "max_attempts"):
            if key in given:
                errs.add(f"agents.{key}", "only used with region (a generated start)")
        q = np.array(a.positions, dtype=float).reshape(-1, 2)
        if len(q) != n:
            errs.add("agents.positions", f"{len(q)} positions for count = {n}")
            return None
        if bounds is not None:
            errs.extend(_placement_errors(q, "agents.positions", bounds, layout))
        start = "explicit"
    else:
        region = _rect(a.region, "agents.region", errs)
        if region is None or bounds is None:
            return None
        if not (bounds.contains(region.xmin, region.ymin) and bounds.contains(region.xmax, region.ymax)):
            errs.add("agents.region", "extends outside world.bounds")
        if "jitter" in given and a.start != "lattice":
            errs.add("agents.jitter", "only used with start = 'lattice'")
        if n * a.max_attempts > START_BUDGET and n > 1:
            errs.add(
                "agents.max_attempts",
                f"count x max_attempts = {n * a.max_attempts:.3g} is above {START_BUDGET:.0e}; lower it",
            )
        if params is not None:
            area = (region.xmax - region.xmin) * (region.ymax - region.ymin)
            pairs = _pairs_estimate(n, area, params.r)
            if pairs > MAX_PAIRS:
                errs.add(
                    "agents.region",
                    f"{n} agents in {area:.3g} m² would have ~{pairs:.3g} neighbour pairs within r = "
                    f"{params.r} m (limit {MAX_PAIRS:.0e}); use a larger region",
                )
        if errs or params is None:
            return None
        rng = start_rng(seed)
        try:
            if a.start == "lattice":
                q = lattice_start(rng, n, region, params.d, a.jitter, params.r, obstacles, a.max_attempts)
            else:
                d_min = params.d_safe if params.safe else 0.0  # the safe model starts collision-free
                q = random_connected_start(rng, n, region, params.r, obstacles, a.max_attempts, d_min)
        except StartError as exc:
            errs.add(f"agents.{exc.key}", str(exc))
            return None
        start = a.start
    p = _velocity(a.velocity, n, errs)
    if p is None:
        return None
    _speed_errors(p, errs)
    return q, p, start


def _load_plugins(spec: dict, source: str, allow: bool) -> list[str]:
    value = spec.get("plugins")
    if not isinstance(value, list) or not value:
        return []
    if not allow:
        from pinswarm.plugins import loaded

        refused = [
            (f"plugins[{i}]", f"{_short(v)} is not imported here, and importing modules is not allowed")
            for i, v in enumerate(value)
            if not loaded(v)
        ]
        if refused:
            raise ScenarioError.of(refused)
        return [str(v) for v in value]
    from pinswarm.plugins import PluginError, load_plugins

    try:
        return load_plugins(value, source)
    except PluginError as exc:
        raise ScenarioError(exc.field, exc.message) from None


def parse_scenario(
    mapping: Mapping[str, Any],
    source: str = "<inline>",
    *,
    overrides: Mapping[str, Any] | None = None,
    allow_plugins: bool = True,
) -> Scenario:
    """Validate a scenario mapping (parsed TOML, JSON or a dict) into a :class:`Scenario`.

    ``source`` names where it came from (a path, ``"bundled:NAME"``, ``"<inline>"``); ``overrides`` are
    applied first (see :func:`apply_overrides`; they also drop a recorded ``[resolved]`` table).
    ``allow_plugins`` False (the gateway) refuses ``plugins`` that are not already imported.
    Raises :class:`ScenarioError` listing every problem found.
    """
    spec = apply_overrides(mapping, overrides)
    if overrides:
        spec.pop("resolved", None)  # overrides change the meaning on purpose
    plugins = _load_plugins(spec, source, allow_plugins)
    try:
        doc = M.ScenarioFile.model_validate(spec)
    except ValidationError as exc:
        raise ScenarioError.of(_model_errors(exc)) from None
    if plugins:
        spec["plugins"] = plugins
    errs = _Problems()
    seed = doc.seed
    name = doc.scenario.name if doc.scenario.name is not None else _default_name(source)

    world = doc.world
    bounds = _rect(world.bounds, "world.bounds", errs)
    dt = world.dt
    n_ticks = round(world.duration / dt)
    if n_ticks < 1:
        errs.add("world.duration", f"{world.duration} s is shorter than one step of {dt} s")
    delay_ticks, problem = _ticks_exact(dt if world.comm_delay is None else world.comm_delay, dt)
    if problem:
        errs.add("world.comm_delay", problem)

    params = _params(doc.params, errs)
    layout = _obstacles(doc.obstacles, errs)
    obstacles = layout.obstacles
    n = doc.agents.count
    placed = _agents(doc.agents, seed, bounds, layout, params, errs)

    waypoints = None
    if doc.waypoints is not None:
        path = np.array(doc.waypoints.path, dtype=float).reshape(-1, 2)
        if doc.waypoints.origin == "centroid" and placed is not None:
            path = path + placed[0].mean(axis=0)
        if bounds is not None and (placed is not None or doc.waypoints.origin == "absolute"):
            errs.extend(_placement_errors(path, "waypoints.path", bounds, layout))
        waypoints = path

    if doc.goal.position is not None:
        goal = (doc.goal.position[0], doc.goal.position[1])
    elif waypoints is not None:
        goal = (float(waypoints[-1, 0]), float(waypoints[-1, 1]))
    else:
        goal = None
        errs.add("goal.position", "required (or give [waypoints].path)")
    if goal is not None and bounds is not None:
        if not bounds.contains(*goal):
            errs.add("world.bounds", f"goal ({goal[0]:g}, {goal[1]:g}) outside bounds")
        else:
            hit = obstacle_containing(np.array([goal]), layout)[0]
            if hit is not None:
                errs.add("goal.position", f"inside obstacle {hit}")

    control = doc.control
    if control.operators > n:
        errs.add("control.operators", f"{control.operators} operators for {n} agents")
    _large_group_check(control.pin_selection, n, errs)

    faults: dict[int, int] = {}
    for i, entry in enumerate(doc.faults.agent):
        if entry.id >= n:
            errs.add(f"faults.agent[{i}].id", f"no agent {entry.id} (ids are 0..{n - 1})")
        elif entry.id in faults:
            errs.add(f"faults.agent[{i}].id", f"agent {entry.id} already has a fault")
        else:
            faults[entry.id] = round(entry.at / dt)
    if errs:
        raise ScenarioError.of(errs.items)
    q, p, start = placed

    scenario = Scenario(
        name=name,
        description=doc.scenario.description,
        seed=seed,
        n_agents=n,
        initial_q=_frozen(q),
        initial_p=_frozen(p),
        obstacles=obstacles,
        bounds=bounds,
        goal=goal,
        dt=dt,
        duration=world.duration,
        delay_ticks=delay_ticks,
        n_ticks=n_ticks,
        record_every=world.record_every,
        **{k: getattr(control, k) for k in _CONTROL_FIELDS if k != "terms"},
        terms=tuple(control.terms),
        split_debounce_ticks=round(control.split_debounce / dt),
        params=params,
        faults=tuple(sorted(((a, t) for a, t in faults.items()), key=lambda at: (at[1], at[0]))),
        explicit_waypoints=None if waypoints is None else _frozen(waypoints),
        source=source,
        start=start,
        plugins=tuple(plugins),
        obstacle_table=layout.table,
        spec=spec,
    )

    if scenario.waypoint_advance == "progress" and waypoints is not None:
        errs.add(
            "control.waypoint_advance", "'progress' follows a planned path; [waypoints] are served as given"
        )
    if scenario.reference_speed > 0 and scenario.waypoint_rule == "progress":
        errs.add(
            "control.reference_speed",
            "applies to the paper's operator (waypoint_advance 'pin' or 'centroid'), not to the group-aware "
            "one (waypoint_advance 'progress', the safe model's default with a planned path)",
        )
    if errs:
        raise ScenarioError.of(errs.items)
    if doc.resolved is not None:
        actual = scenario.to_dict()["resolved"]
        recorded = doc.resolved.model_dump(exclude_unset=True)
        for key in _RESOLVED_KEYS:
            if key in recorded and recorded[key] != actual[key]:
                errs.add(
                    f"resolved.{key}",
                    f"recorded {_short(recorded[key])} but the scenario resolves to {_short(actual[key])}",
                )
        if errs:
            raise ScenarioError.of(errs.items)
    return scenario


def _large_group_check(method: str, n: int, errs: _Problems) -> None:
    """A swarm that could form a group above the dense limit needs a method with a large-group form."""
    from pinswarm.network.pins import DENSE_PIN_LIMIT, PIN_SELECTIONS

    if n > DENSE_PIN_LIMIT and method in PIN_SELECTIONS and PIN_SELECTIONS.get(method).large is None:
        errs.add(
            "control.pin_selection",
            f"{method!r} has no large-group form, and {n} agents can form a group above "
            f"{DENSE_PIN_LIMIT} members",
        )
