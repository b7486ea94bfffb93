"""The ROS 2 topics of a pinswarm run, in one table (documented in ``docs/foxglove.md``).

The MCAP export and the live Foxglove server carry the same channels. Every message is stamped with
sim time (tick k at k * dt, from 0), in its header where the type has one and as the MCAP log time.
Positions are in the ``map`` frame (metres, the record's values). ``{g}`` is a group id.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

MAP_FRAME = "map"
WORLD_FRAME = "world"

TF_STATIC = "/tf_static"
BOUNDS = "/map/bounds"
OBSTACLES = "/map/obstacles"
GOALS = "/map/goals"
AGENTS = "/swarm/agents"
GROUP_AGENTS = "/swarm/group_{g}/agents"
GROUPS = "/swarm/groups"
EDGES = "/swarm/edges"
BROKEN_EDGES = "/swarm/broken_edges"
PLANS = "/swarm/plans"
WAYPOINTS = "/swarm/waypoints"
VIRTUAL_NODES = "/swarm/virtual_nodes"
CONNECTIVITY = "/metrics/connectivity"
THRESHOLD = "/metrics/connectivity_threshold"
GROUP_COUNT = "/metrics/group_count"
TRACKING_ERROR = "/metrics/tracking_error/group_{g}"
PIN_EFFORT = "/metrics/pin_effort/group_{g}"
TICK_LATENCY = "/metrics/tick_latency"
MIN_DISTANCE = "/safety/min_inter_agent_distance"
MIN_CLEARANCE = "/safety/min_obstacle_clearance"
D_SAFE = "/safety/d_safe"
SAFETY_FILTERED = "/safety/filtered_agents"
ROSOUT = "/rosout"

POSE_ARRAY = "geometry_msgs/msg/PoseArray"
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
FLOAT64 = "std_msgs/msg/Float64"
INT32 = "std_msgs/msg/Int32"
FLOAT64_ARRAY = "std_msgs/msg/Float64MultiArray"
LOG = "rcl_interfaces/msg/Log"


@dataclass(frozen=True)
class Topic:
    name: str  # template for per-group topics
    type: str
    when: str
    what: str


TOPICS: tuple[Topic, ...] = (
    Topic(
        TF_STATIC, TF_MESSAGE, "once, at t = 0", f"the `{MAP_FRAME}` frame: identity under `{WORLD_FRAME}`"
    ),
    Topic(BOUNDS, MARKER_ARRAY, "once, at t = 0", "the map rectangle (world.bounds): one closed LINE_STRIP"),
    Topic(
        OBSTACLES,
        MARKER_ARRAY,
        "once, at t = 0",
        "one marker per obstacle: CYLINDER per circle (ns `circles`), LINE_STRIP per wall (ns `walls`), "
        "closed LINE_STRIP per area (ns `areas`); marker id = the obstacle's index",
    ),
    Topic(
        GOALS,
        MARKER_ARRAY,
        "t = 0 and each change of goals",
        "DELETEALL, then one SPHERE per distinct goal in force (ns `goals`), green",
    ),
    Topic(
        AGENTS,
        POSE_ARRAY,
        "every recorded tick",
        "every agent in id order (failed ones too): position q, orientation the heading of p (identity at "
        "rest)",
    ),
    Topic(
        GROUP_AGENTS,
        POSE_ARRAY,
        "recorded ticks where group g has a live member",
        "the live members of group g in id order, as in /swarm/agents",
    ),
    Topic(
        GROUPS,
        MARKER_ARRAY,
        "every recorded tick",
        "one SPHERE_LIST per live group (ns `groups`, id g) in the group's colour, its members' positions; "
        "a DELETE for each group gone since the previous tick",
    ),
    Topic(
        EDGES,
        MARKER_ARRAY,
        "every recorded tick",
        "one LINE_LIST (ns `edges`): proximity edges (|q_i - q_j| < r, live agents) no split has broken",
    ),
    Topic(
        BROKEN_EDGES,
        MARKER_ARRAY,
        "every recorded tick",
        "one LINE_LIST (ns `broken_edges`), red: proximity pairs removed by a split",
    ),
    Topic(
        PLANS,
        MARKER_ARRAY,
        "each plan event; each operator_idle",
        "operator k's planned path: LINE_STRIP (ns `plans`, id k) in its group's colour; DELETE when idle",
    ),
    Topic(
        WAYPOINTS,
        MARKER_ARRAY,
        "every recorded tick",
        "one SPHERE_LIST (ns `waypoints`): the current waypoint q_ref of each pin (eq 16), group colours",
    ),
    Topic(
        VIRTUAL_NODES,
        MARKER_ARRAY,
        "every recorded tick",
        "one SPHERE_LIST (ns `virtual_nodes`): each minimal-group member's virtual-node estimate q_vn "
        "(eq 14)",
    ),
    Topic(
        CONNECTIVITY,
        FLOAT64_ARRAY,
        "every recorded tick",
        "connectivity metric m_i (eq 11) of each agent, in id order; NaN when isolated",
    ),
    Topic(THRESHOLD, FLOAT64, "every recorded tick", "params.connectivity_threshold"),
    Topic(GROUP_COUNT, INT32, "every recorded tick", "number of groups with a live member"),
    Topic(
        TRACKING_ERROR,
        FLOAT64,
        "recorded ticks where group g exists",
        "|centroid of g - its current waypoint| (m); NaN without a waypoint",
    ),
    Topic(
        PIN_EFFORT,
        FLOAT64,
        "recorded ticks where group g exists",
        "|u| of g's pin (m/s^2); NaN without a pin",
    ),
    Topic(
        MIN_DISTANCE,
        FLOAT64,
        "every recorded tick",
        "minimum distance between two live agents (m); NaN with fewer than two",
    ),
    Topic(
        MIN_CLEARANCE,
        FLOAT64,
        "every recorded tick (only if obstacles)",
        "minimum signed distance of a live agent to an obstacle surface (m)",
    ),
    Topic(D_SAFE, FLOAT64, "every recorded tick", "the minimum separation d_safe the safety layer keeps (m)"),
    Topic(
        SAFETY_FILTERED,
        INT32,
        "every recorded tick (records with a safety array)",
        "agents whose input the safety filter changed beyond saturation (a barrier row bound)",
    ),
    Topic(
        TICK_LATENCY,
        FLOAT64,
        "every tick, live from `up` only",
        "the distributed runtime's tick latency (ms)",
    ),
    Topic(
        ROSOUT,
        LOG,
        "at each event's tick",
        "one line per event: name `pinswarm.<kind>`, msg the event's text (as in rerun), function the kind, "
        "level DEBUG/INFO/WARN/ERROR",
    ),
)

_TEMPLATES = [
    (t, re.compile("^" + re.sub(r"\\\{[a-z]+\\\}", r"[0-9]+", re.escape(t.name)) + "$")) for t in TOPICS
]


def group_topic(template: str, g: int) -> str:
    return template.format(g=int(g))


def topic_of(name: str) -> Topic | None:
    """The documented topic a concrete topic name belongs to (None if undocumented)."""
    for t, rx in _TEMPLATES:
        if rx.match(name):
            return t
    return None
