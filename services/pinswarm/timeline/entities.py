"""The rerun entity paths of a pinswarm recording, in one table (documented in ``docs/rerun.md``).

Every run is logged on two timelines: ``tick`` (a sequence, the tick index k) and ``sim_time`` (a
duration, k * dt). Nothing is stamped with wall-clock time. Paths with ``{i}`` / ``{g}`` / ``{k}`` /
``{kind}`` are templates (agent id, group id, operator id, event kind).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

APPLICATION_ID = "pinswarm"
RRD_NAME = "run.rrd"  # written next to run.npz

# Timelines.
TICK = "tick"  # sequence
SIM_TIME = "sim_time"  # duration, seconds of simulated time

# Scene (a Spatial2DView rooted at WORLD).
WORLD = "world"
BOUNDS = "world/bounds"
OBSTACLE_CIRCLES = "world/obstacles/circles"
OBSTACLE_WALLS = "world/obstacles/walls"
GOALS = "world/goals"
AGENTS = "world/agents"
PINS = "world/pins"
VIRTUAL_NODES = "world/virtual_nodes"
WAYPOINTS = "world/waypoints"
EDGES = "world/edges/active"
BROKEN_EDGES = "world/edges/broken"
PLAN = "world/plans/operator_{k}"
VELOCITY = "world/velocity"
CONTROL = "world/control"

# Time series (TimeSeriesViews rooted at PLOTS).
PLOTS = "plots"
METRIC = "plots/metric/agent_{i}"
METRIC_THRESHOLD = "plots/metric/threshold"
TRACKING_ERROR = "plots/tracking_error/group_{g}"
PIN_EFFORT = "plots/pin_effort/group_{g}"
GROUP_COUNT = "plots/group_count"
MIN_CLEARANCE = "plots/min_obstacle_clearance"
MIN_DISTANCE = "plots/min_inter_agent_distance"
D_SAFE = "plots/d_safe"
SAFETY_FILTERED = "plots/safety_filtered_agents"
TICK_LATENCY = "plots/tick_latency"

# Events (a TextLogView rooted at EVENTS).
EVENTS = "events"
EVENT = "events/{kind}"


def metric_path(i: int) -> str:
    return METRIC.format(i=int(i))


def tracking_error_path(g: int) -> str:
    return TRACKING_ERROR.format(g=int(g))


def pin_effort_path(g: int) -> str:
    return PIN_EFFORT.format(g=int(g))


def plan_path(k: int) -> str:
    return PLAN.format(k=int(k))


def event_path(kind: str) -> str:
    return EVENT.format(kind=re.sub(r"[^A-Za-z0-9_]", "_", str(kind)))


@dataclass(frozen=True)
class Entity:
    path: str  # template
    archetype: str
    when: str  # static | every recorded tick | ...
    what: str


ENTITIES: tuple[Entity, ...] = (
    Entity(
        WORLD,
        "Transform3D",
        "static",
        "scale (1, -1, 1): the 2D view draws y up; the logged values are the record's metres, unchanged",
    ),
    Entity(BOUNDS, "Boxes2D", "static", "the map rectangle (world.bounds)"),
    Entity(OBSTACLE_CIRCLES, "Ellipses2D", "static", "circle obstacles (only if any)"),
    Entity(OBSTACLE_WALLS, "LineStrips2D", "static", "wall segments (only if any)"),
    Entity(
        GOALS, "Points2D", "tick 0 and each goal event", "the goals in force, one point per distinct goal"
    ),
    Entity(
        AGENTS,
        "Points2D",
        "every recorded tick",
        "positions q; colour = group (grey = failed); labels `i:g<group>` (+ pin / stranded / failed), "
        "re-sent only when they change, not drawn on the map (show_labels off: hover or select an agent); "
        "radii static",
    ),
    Entity(
        PINS,
        "Points2D",
        "every recorded tick",
        "a halo under each pin (g_i = 1), group colour, label `pin g<group>`",
    ),
    Entity(
        VIRTUAL_NODES,
        "Points2D",
        "every recorded tick",
        "each minimal-group member's own virtual-node estimate q_vn (eq 14); empty if none",
    ),
    Entity(WAYPOINTS, "Points2D", "every recorded tick", "the current waypoint q_ref of each pin (eq 16)"),
    Entity(
        EDGES,
        "LineStrips2D",
        "every recorded tick",
        "proximity edges (|q_i - q_j| < r, live agents) that no split has broken",
    ),
    Entity(
        BROKEN_EDGES,
        "LineStrips2D",
        "every recorded tick",
        "proximity pairs removed by a split (kept broken for the rest of the run), red",
    ),
    Entity(PLAN, "LineStrips2D", "each plan event; cleared on operator_idle", "operator k's planned path"),
    Entity(VELOCITY, "Arrows2D", "every recorded tick, with arrows=True", "velocity p at q"),
    Entity(CONTROL, "Arrows2D", "every recorded tick, with arrows=True", "control input u (eq 17) at q"),
    Entity(METRIC, "Scalars", "every recorded tick", "connectivity metric m_i (eq 11); NaN when isolated"),
    Entity(METRIC_THRESHOLD, "Scalars", "every recorded tick", "params.connectivity_threshold"),
    Entity(
        TRACKING_ERROR,
        "Scalars",
        "recorded ticks where group g exists",
        "|centroid of g - its current waypoint| (m); NaN without a waypoint",
    ),
    Entity(PIN_EFFORT, "Scalars", "recorded ticks where group g exists", "|u| of g's pin; NaN without a pin"),
    Entity(GROUP_COUNT, "Scalars", "every recorded tick", "number of groups with a live member"),
    Entity(
        MIN_CLEARANCE,
        "Scalars",
        "every recorded tick (only if obstacles)",
        "minimum signed distance of a live agent to an obstacle surface (m)",
    ),
    Entity(
        MIN_DISTANCE,
        "Scalars",
        "every recorded tick",
        "minimum distance between two live agents (m); NaN with fewer than two",
    ),
    Entity(
        D_SAFE, "Scalars", "every recorded tick", "the minimum separation d_safe the safety layer keeps (m)"
    ),
    Entity(
        SAFETY_FILTERED,
        "Scalars",
        "every recorded tick (records with a safety array)",
        "number of agents whose input the safety filter changed beyond saturation (a barrier row bound)",
    ),
    Entity(
        TICK_LATENCY,
        "Scalars",
        "every recorded tick (only when given)",
        "the distributed runtime's tick latency (ms)",
    ),
    Entity(
        EVENT,
        "TextLog",
        "at each event's tick",
        "one text line per event (split, pin_change, fault, goal, plan, fragmented, ...)",
    ),
)

_TEMPLATE_RE = [
    (e.path, re.compile("^" + re.sub(r"\\\{[a-z]+\\\}", r"[A-Za-z0-9_]+", re.escape(e.path)) + "$"))
    for e in ENTITIES
]


def template_of(path: str) -> str | None:
    """The documented template a concrete entity path belongs to (``None`` if undocumented)."""
    p = path.lstrip("/")
    for template, rx in _TEMPLATE_RE:
        if rx.match(p):
            return template
    return None
