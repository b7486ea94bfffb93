"""Run record -> ROS 2 messages (plain dicts): pure numpy, no ``mcap`` or ``foxglove`` import.

:class:`RosStream` turns the content of a run record -- rows with the arrays of ``run.npz``, the event
dicts of ``run.json`` and the resolved scenario -- into :class:`Message` s on the topics of
:mod:`pinswarm.ros2.topics`. The batch export (:func:`run_messages`) and the live Foxglove server (the
recorder service, one row at a time) go through the same methods, as the rerun loggers do, and reuse the
rerun conversion (:mod:`pinswarm.timeline.convert`: edges, masks, group series, event texts, colours).

Every message is stamped with sim time: tick k at ``round(k * dt * 1e9)`` ns (the rerun ``sim_time``).
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pinswarm.ros2 import topics as tp
from pinswarm.timeline import convert as cv

# Marker types and actions (visualization_msgs/msg/Marker constants).
CYLINDER, LINE_STRIP, LINE_LIST, SPHERE, SPHERE_LIST = 3, 4, 5, 2, 7
ADD, DELETE, DELETEALL = 0, 2, 3
# rcl_interfaces/msg/Log levels.
LEVELS = {"DEBUG": 10, "INFO": 20, "WARN": 30, "ERROR": 40, "FATAL": 50}

AGENT_DIAMETER = 0.24
WAYPOINT_DIAMETER = 0.32
VIRTUAL_NODE_DIAMETER = 0.14
GOAL_DIAMETER = 0.6
EDGE_WIDTH = 0.04
BROKEN_EDGE_WIDTH = 0.07
PLAN_WIDTH = 0.08
WALL_WIDTH = 0.12
BOUNDS_WIDTH = 0.05
OBSTACLE_HEIGHT = 0.3

ROW_KEYS = ("tick", "q", "p", "u", "group", "pin", "minimal", "metric", "q_ref", "q_vn", "stranded")


@dataclass(frozen=True)
class Message:
    """One message: its topic, its ROS 2 type (``pkg/msg/Type``), its sim time (ns) and its fields."""

    topic: str
    type: str
    time_ns: int
    data: dict[str, Any]


# ------------------------------------------------------------------------------------------- primitives


def stamp(ns: int) -> dict[str, int]:
    ns = int(ns)
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def header(ns: int) -> dict[str, Any]:
    return {"stamp": stamp(ns), "frame_id": tp.MAP_FRAME}


def point(x: float, y: float, z: float = 0.0) -> dict[str, float]:
    return {"x": float(x), "y": float(y), "z": float(z)}


def color(packed: int) -> dict[str, float]:
    """A packed 0xRRGGBBAA colour as std_msgs/ColorRGBA (0..1)."""
    p = int(packed)
    return {
        "r": ((p >> 24) & 255) / 255,
        "g": ((p >> 16) & 255) / 255,
        "b": ((p >> 8) & 255) / 255,
        "a": (p & 255) / 255,
    }


IDENTITY = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}


def heading(px: float, py: float) -> dict[str, float]:
    """The quaternion of a rotation about z by the heading of velocity (px, py); identity at rest."""
    if px == 0.0 and py == 0.0:
        return dict(IDENTITY)
    half = 0.5 * math.atan2(py, px)
    return {"x": 0.0, "y": 0.0, "z": math.sin(half), "w": math.cos(half)}


def marker(
    ns_time: int,
    ns: str,
    mid: int,
    mtype: int,
    *,
    action: int = ADD,
    position: tuple[float, float] = (0.0, 0.0),
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0),
    rgba: int = 0xFFFFFFFF,
    points: Iterable[dict] = (),
    colors: Iterable[dict] = (),
    text: str = "",
) -> dict[str, Any]:
    return {
        "header": header(ns_time),
        "ns": ns,
        "id": int(mid),
        "type": int(mtype),
        "action": int(action),
        "pose": {"position": point(*position), "orientation": dict(IDENTITY)},
        "scale": {"x": float(scale[0]), "y": float(scale[1]), "z": float(scale[2])},
        "color": color(rgba),
        "lifetime": {"sec": 0, "nanosec": 0},
        "frame_locked": False,
        "points": list(points),
        "colors": list(colors),
        "text": text,
    }


def pose_array(ns_time: int, q: np.ndarray, p: np.ndarray) -> dict[str, Any]:
    poses = [
        {"position": point(x, y), "orientation": heading(vx, vy)}
        for (x, y), (vx, vy) in zip(q.tolist(), p.tolist(), strict=True)
    ]
    return {"header": header(ns_time), "poses": poses}


def _offsets(lengths: np.ndarray) -> np.ndarray:
    return np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)


# ---------------------------------------------------------------------------------------------- stream


class RosStream:
    """The messages of one run, fed its events and rows in order (see the module docstring).

    ``static_messages()`` once; ``event_messages(events)`` for the events of a tick no later than the row
    of that tick (a split decided at k carries tick k+1: give it with row k, as the rerun TickLogger
    takes it); ``row_messages(rows)`` for one or more recorded rows (arrays with a leading row axis).
    """

    def __init__(self, scenario):
        self.sc = scenario
        self.n = scenario.n_agents
        self._split_events: list[Mapping[str, Any]] = []
        empty = np.zeros(0, dtype=np.int64)
        self._broken = (empty, empty, empty)
        self._goals = cv.GoalTracker(scenario.goal)
        self._groups: set[int] = set()  # live groups of the last row given

    # -- static
    def static_messages(self) -> list[Message]:
        """The map frame, the bounds and the obstacles, at t = 0."""
        tf = {
            "transforms": [
                {
                    "header": {"stamp": stamp(0), "frame_id": tp.WORLD_FRAME},
                    "child_frame_id": tp.MAP_FRAME,
                    "transform": {"translation": point(0, 0), "rotation": dict(IDENTITY)},
                }
            ]
        }
        b = self.sc.bounds
        corners = [(b.xmin, b.ymin), (b.xmax, b.ymin), (b.xmax, b.ymax), (b.xmin, b.ymax), (b.xmin, b.ymin)]
        bounds = marker(
            0,
            "bounds",
            0,
            LINE_STRIP,
            scale=(BOUNDS_WIDTH, 0, 0),
            rgba=cv.BOUNDS_RGBA,
            points=[point(x, y) for x, y in corners],
        )
        return [
            Message(tp.TF_STATIC, tp.TF_MESSAGE, 0, tf),
            Message(tp.BOUNDS, tp.MARKER_ARRAY, 0, {"markers": [bounds]}),
            Message(tp.OBSTACLES, tp.MARKER_ARRAY, 0, {"markers": self.obstacle_markers()}),
        ]

    def obstacle_markers(self) -> list[dict]:
        obs = self.sc.obstacles
        out = []
        for i, (c, r) in enumerate(zip(obs.circle_centers.tolist(), obs.circle_radii.tolist(), strict=True)):
            out.append(
                marker(
                    0,
                    "circles",
                    i,
                    CYLINDER,
                    position=(c[0], c[1]),
                    scale=(2 * r, 2 * r, OBSTACLE_HEIGHT),
                    rgba=cv.OBSTACLE_RGBA,
                )
            )
        for i, (s, e) in enumerate(zip(obs.wall_starts.tolist(), obs.wall_ends.tolist(), strict=True)):
            out.append(
                marker(
                    0,
                    "walls",
                    i,
                    LINE_STRIP,
                    scale=(WALL_WIDTH, 0, 0),
                    rgba=cv.OBSTACLE_RGBA,
                    points=[point(*s), point(*e)],
                )
            )
        for i, area in enumerate(obs.areas):
            pts = [point(x, y) for x, y in area] + [point(*area[0])]
            out.append(
                marker(0, "areas", i, LINE_STRIP, scale=(WALL_WIDTH, 0, 0), rgba=cv.OBSTACLE_RGBA, points=pts)
            )
        return out

    # -- events
    def event_messages(self, events: Iterable[Mapping[str, Any]]) -> list[Message]:
        """``/rosout`` lines, plans and goals of a batch of events, in time order (stable)."""
        events = sorted(events, key=lambda e: int(e["tick"]))
        dt = self.sc.dt
        out: list[Message] = []
        for e in events:
            text, level = cv.event_text(e)
            kind = str(e.get("kind", "event"))
            t = int(cv.sim_time_ns(max(0, int(e["tick"])), dt))
            log = {
                "stamp": stamp(t),
                "level": LEVELS[level],
                "name": f"pinswarm.{kind}",
                "msg": text,
                "file": "",
                "function": kind,
                "line": 0,
            }
            out.append(Message(tp.ROSOUT, tp.LOG, t, log))
        for f in cv.plan_frames(events):
            t = int(cv.sim_time_ns(f.tick, dt))
            if len(f.waypoints):
                m = marker(
                    t,
                    "plans",
                    f.operator,
                    LINE_STRIP,
                    scale=(PLAN_WIDTH, 0, 0),
                    rgba=int(cv.group_rgba(f.group)),
                    points=[point(x, y) for x, y in f.waypoints.tolist()],
                    text=f.label,
                )
            else:
                m = marker(t, "plans", f.operator, LINE_STRIP, action=DELETE)
            out.append(Message(tp.PLANS, tp.MARKER_ARRAY, t, {"markers": [m]}))
        for tick, pts, labels in self._goals.frames(events):
            t = int(cv.sim_time_ns(tick, dt))
            ms = [marker(t, "goals", 0, SPHERE, action=DELETEALL)]
            for j, ((x, y), label) in enumerate(zip(pts.tolist(), labels, strict=True)):
                ms.append(
                    marker(
                        t,
                        "goals",
                        j,
                        SPHERE,
                        position=(x, y),
                        scale=(GOAL_DIAMETER,) * 3,
                        rgba=cv.GOAL_RGBA,
                        text=label,
                    )
                )
            out.append(Message(tp.GOALS, tp.MARKER_ARRAY, t, {"markers": ms}))
        splits = [e for e in events if e.get("kind") in ("split", "merge")]
        if splits:
            self._split_events.extend(splits)
            self._broken = cv.broken_schedule(self._split_events, self.n)
        out.sort(key=lambda m: m.time_ns)
        return out

    # -- rows
    def row_messages(
        self, rows: Mapping[str, np.ndarray], tick_latency: np.ndarray | None = None
    ) -> Iterator[Message]:
        """The messages of T recorded rows, row after row (a generator: use it up before the next call)."""
        sc = self.sc
        ticks = np.asarray(rows["tick"], dtype=np.int64)
        if len(ticks) == 0:
            return
        t_ns = cv.sim_time_ns(ticks, sc.dt).tolist()
        q = np.asarray(rows["q"], dtype=np.float64)
        p = np.asarray(rows["p"], dtype=np.float64)
        u = np.asarray(rows["u"], dtype=np.float64)
        group = np.asarray(rows["group"], dtype=np.int64)
        pin = np.asarray(rows["pin"], dtype=bool)
        q_ref = np.asarray(rows["q_ref"], dtype=np.float64)
        q_vn = np.asarray(rows["q_vn"], dtype=np.float64)
        metric = np.asarray(rows["metric"], dtype=np.float64)
        frames = cv.edge_frames(q, group, ticks, sc.params.r, self._broken)
        act_off, brk_off = _offsets(frames.active.lengths), _offsets(frames.broken.lengths)
        wp_mask = cv.waypoint_mask(group, q_ref)
        vn_mask = cv.virtual_node_mask(group, rows["minimal"], q_vn)
        series = cv.group_series(group, pin, q, u, q_ref)
        series_at = {g: {int(r): i for i, r in enumerate(gs.rows.tolist())} for g, gs in series.items()}
        counts = cv.group_count(group).tolist()
        clearance = cv.min_clearance(q, group, sc.obstacles)
        filtered = None
        if "safety" in rows:
            filtered = ((np.asarray(rows["safety"]) >= 2) & (group >= 0)).sum(axis=1).tolist()
        latency = None if tick_latency is None else np.asarray(tick_latency, np.float64).reshape(-1).tolist()
        thr = float(sc.params.connectivity_threshold)
        d_safe = float(sc.params.d_safe)
        for k, t in enumerate(t_ns):
            yield Message(tp.AGENTS, tp.POSE_ARRAY, t, pose_array(t, q[k], p[k]))
            live = sorted(set(group[k][group[k] >= 0].tolist()))
            for g in live:
                members = np.flatnonzero(group[k] == g)
                yield Message(
                    tp.group_topic(tp.GROUP_AGENTS, g),
                    tp.POSE_ARRAY,
                    t,
                    pose_array(t, q[k, members], p[k, members]),
                )
            ms = []
            for g in live:
                members = np.flatnonzero(group[k] == g)
                ms.append(
                    marker(
                        t,
                        "groups",
                        g,
                        SPHERE_LIST,
                        scale=(AGENT_DIAMETER,) * 3,
                        rgba=int(cv.group_rgba(g)),
                        points=[point(x, y) for x, y in q[k, members].tolist()],
                        text=f"g{g}",
                    )
                )
            ms += [
                marker(t, "groups", g, SPHERE_LIST, action=DELETE) for g in sorted(self._groups - set(live))
            ]
            self._groups = set(live)
            yield Message(tp.GROUPS, tp.MARKER_ARRAY, t, {"markers": ms})
            for topic, ns, rag, off, width, rgba in (
                (tp.EDGES, "edges", frames.active, act_off, EDGE_WIDTH, cv.EDGE_RGBA),
                (
                    tp.BROKEN_EDGES,
                    "broken_edges",
                    frames.broken,
                    brk_off,
                    BROKEN_EDGE_WIDTH,
                    cv.BROKEN_EDGE_RGBA,
                ),
            ):
                seg = rag.values[off[k] : off[k + 1]].reshape(-1, 2)
                m = marker(
                    t,
                    ns,
                    0,
                    LINE_LIST,
                    scale=(width, 0, 0),
                    rgba=rgba,
                    points=[point(x, y) for x, y in seg.tolist()],
                )
                yield Message(topic, tp.MARKER_ARRAY, t, {"markers": [m]})
            for topic, ns, values, mask, size in (
                (tp.WAYPOINTS, "waypoints", q_ref, wp_mask, WAYPOINT_DIAMETER),
                (tp.VIRTUAL_NODES, "virtual_nodes", q_vn, vn_mask, VIRTUAL_NODE_DIAMETER),
            ):
                ids = np.flatnonzero(mask[k])
                m = marker(
                    t,
                    ns,
                    0,
                    SPHERE_LIST,
                    scale=(size,) * 3,
                    points=[point(x, y) for x, y in values[k, ids].tolist()],
                    colors=[color(c) for c in cv.group_rgba(group[k, ids]).tolist()],
                )
                yield Message(topic, tp.MARKER_ARRAY, t, {"markers": [m]})
            n = metric.shape[1]
            yield Message(
                tp.CONNECTIVITY,
                tp.FLOAT64_ARRAY,
                t,
                {
                    "layout": {"dim": [{"label": "agent", "size": n, "stride": n}], "data_offset": 0},
                    "data": metric[k].tolist(),
                },
            )
            yield Message(tp.THRESHOLD, tp.FLOAT64, t, {"data": thr})
            yield Message(tp.GROUP_COUNT, tp.INT32, t, {"data": int(counts[k])})
            for g in sorted(series):
                i = series_at[g].get(k)
                if i is None:
                    continue
                gs = series[g]
                yield Message(
                    tp.group_topic(tp.TRACKING_ERROR, g), tp.FLOAT64, t, {"data": float(gs.tracking_error[i])}
                )
                yield Message(
                    tp.group_topic(tp.PIN_EFFORT, g), tp.FLOAT64, t, {"data": float(gs.pin_effort[i])}
                )
            yield Message(tp.MIN_DISTANCE, tp.FLOAT64, t, {"data": float(frames.min_distance[k])})
            if clearance is not None:
                yield Message(tp.MIN_CLEARANCE, tp.FLOAT64, t, {"data": float(clearance[k])})
            yield Message(tp.D_SAFE, tp.FLOAT64, t, {"data": d_safe})
            if filtered is not None:
                yield Message(tp.SAFETY_FILTERED, tp.INT32, t, {"data": int(filtered[k])})
            if latency is not None:
                yield Message(tp.TICK_LATENCY, tp.FLOAT64, t, {"data": latency[k] * 1e3})


# ------------------------------------------------------------------------------------------------ batch

BLOCK_ROWS = 256  # rows converted at once by the batch export (bounds the memory of a long run)


def run_messages(
    arrays: Mapping[str, np.ndarray],
    doc: Mapping[str, Any],
    *,
    scenario=None,
    tick_latency: Sequence[float] | None = None,
) -> Iterator[Message]:
    """Every message of a run record, in time order: the static ones, then events and rows merged by sim
    time (at equal times, events first). ``tick_latency``: seconds, one per row (optional)."""
    from pinswarm.scenario import parse_scenario

    sc = scenario if scenario is not None else parse_scenario(doc["scenario"], source="run.json")
    stream = RosStream(sc)
    yield from stream.static_messages()
    event_msgs = stream.event_messages(list(doc.get("events", [])))  # the whole broken-edge schedule first

    def rows() -> Iterator[Message]:
        total = len(arrays["tick"]) if "tick" in arrays else 0
        keys = [k for k in (*ROW_KEYS, "safety") if k in arrays]
        for lo in range(0, total, BLOCK_ROWS):
            hi = min(total, lo + BLOCK_ROWS)
            block = {k: np.asarray(arrays[k][lo:hi]) for k in keys}
            lat = None if tick_latency is None else np.asarray(tick_latency)[lo:hi]
            yield from stream.row_messages(block, lat)

    yield from heapq.merge(event_msgs, rows(), key=lambda m: m.time_ns)
