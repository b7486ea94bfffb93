"""Run record -> rerun: the batch logger (:func:`log_run`) and the per-tick logger (:class:`TickLogger`).

Both take the content of a run record -- rows with the arrays of ``run.npz``, the event dicts of
``run.json`` and the resolved scenario -- which both wirings (in-process engine, zenoh services) produce
identically, and both push it through the same conversion code (:mod:`pinswarm.timeline.convert`) and
the same :func:`_log_rows` / :func:`_log_events`: the batch logger sends the whole run as columns
(``send_columns``), the per-tick logger sends one-row columns as the run goes. Entity paths:
:mod:`pinswarm.timeline.entities`.

Determinism: data are indexed only by ``tick`` and ``sim_time``; ``log_time`` / ``log_tick`` are switched
off on the stream, recording properties (which carry a wall-clock start time) are not sent, and the
recording id derives from the scenario (:func:`recording_id_for`).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from pinswarm.scenario import Scenario, parse_scenario
from pinswarm.timeline import convert as cv
from pinswarm.timeline import entities as ent

AGENT_RADIUS = 0.12
PIN_RADIUS = 0.26
VIRTUAL_NODE_RADIUS = 0.07
WAYPOINT_RADIUS = 0.16
GOAL_RADIUS = 0.3
EDGE_RADIUS = 0.02
BROKEN_EDGE_RADIUS = 0.035
PLAN_RADIUS = 0.04
ARROW_RADIUS = 0.025

ROW_KEYS = ("tick", "q", "p", "u", "group", "pin", "minimal", "metric", "q_ref", "q_vn", "p_vn", "stranded")


# ------------------------------------------------------------------------------------------- recordings


def scenario_from_doc(doc: Mapping[str, Any]) -> Scenario:
    """The scenario of a run.json document (``parse_scenario(doc["scenario"])``)."""
    return parse_scenario(doc["scenario"], source="run.json")


def recording_id_for(scenario: Scenario, wiring: str | None = None) -> str:
    """``<name>-seed<seed>-<12 hex>[-<wiring>]``: the hash covers the resolved scenario, so the id is the
    same for every recording of the same run and differs between runs. A ``wiring`` other than
    ``inprocess`` (e.g. ``services``) is appended, so both wirings' recordings open side by side."""
    d = scenario.to_dict()
    for key in ("source", "start"):
        d["resolved"].pop(key, None)
    digest = hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:12]
    rid = f"{scenario.name}-seed{scenario.seed}-{digest}"
    if wiring and wiring != "inprocess":
        rid += "-" + "".join(c if c.isalnum() or c in "-_" else "_" for c in str(wiring))
    return rid


def make_deterministic(rec: rr.RecordingStream) -> None:
    """No wall-clock ``log_time`` nor call-counting ``log_tick`` on what ``rec.log`` writes."""
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)


def new_recording(
    scenario: Scenario, *, recording_id: str | None = None, wiring: str | None = None
) -> rr.RecordingStream:
    """A fresh stream (application ``pinswarm``, id from :func:`recording_id_for`), no sink yet."""
    rid = recording_id or recording_id_for(scenario, wiring)
    rec = rr.RecordingStream(ent.APPLICATION_ID, recording_id=rid, send_properties=False)
    make_deterministic(rec)
    rec.send_recording_name(scenario.name)
    return rec


def default_blueprint(scenario: Scenario, *, tick_latency: bool = False) -> rrb.Blueprint:
    """The map on the left; metric / tracking / effort / swarm plots and the event log on the right
    (a tick-latency tab with ``tick_latency``)."""
    b = scenario.bounds
    pad = 0.5
    scene = rrb.Spatial2DView(
        origin="/",
        contents=[f"/{ent.WORLD}/**"],
        name="swarm",
        visual_bounds=rrb.VisualBounds2D(
            x_range=[b.xmin - pad, b.xmax + pad], y_range=[-b.ymax - pad, -b.ymin + pad]
        ),
    )
    tabs = [
        rrb.TimeSeriesView(origin="/plots/metric", name="metric m_i (eq 11)"),
        rrb.TimeSeriesView(origin="/plots/tracking_error", name="tracking error"),
        rrb.TimeSeriesView(origin="/plots/pin_effort", name="|u_pin|"),
        rrb.TimeSeriesView(
            origin="/plots",
            contents=[f"/{p}" for p in (ent.GROUP_COUNT, ent.MIN_CLEARANCE, ent.MIN_DISTANCE, ent.D_SAFE)],
            name="swarm",
        ),
        rrb.TimeSeriesView(origin=f"/{ent.SAFETY_FILTERED}", name="safety filter"),
    ]
    if tick_latency:
        tabs.append(rrb.TimeSeriesView(origin=f"/{ent.TICK_LATENCY}", name="tick latency"))
    plots = rrb.Tabs(*tabs)
    side = rrb.Vertical(plots, rrb.TextLogView(origin=f"/{ent.EVENTS}", name="events"), row_shares=[3, 2])
    return rrb.Blueprint(rrb.Horizontal(scene, side, column_shares=[3, 2]), collapse_panels=False)


# --------------------------------------------------------------------------------------------- helpers


def _index(ticks: np.ndarray, dt: float) -> list[rr.TimeColumn]:
    ticks = np.asarray(ticks, dtype=np.int64)
    ns = cv.sim_time_ns(ticks, dt).astype("timedelta64[ns]")
    return [rr.TimeColumn(ent.TICK, sequence=ticks), rr.TimeColumn(ent.SIM_TIME, duration=ns)]


def _strips(segments: np.ndarray):
    """(M, 2, 2) segments as a LineStrip2D arrow array (built directly: ~10x faster than a list)."""
    seg = np.ascontiguousarray(segments, dtype=np.float32).reshape(-1, 2, 2)
    dtype = getattr(rr.components.LineStrip2DBatch, "_ARROW_DATATYPE", None)
    if dtype is None:
        return seg
    import pyarrow as pa

    points = pa.FixedSizeListArray.from_arrays(pa.array(seg.reshape(-1)), type=dtype.value_type)
    offsets = pa.array(np.arange(0, 2 * len(seg) + 1, 2, dtype=np.int32))
    return pa.ListArray.from_arrays(offsets, points, type=dtype)


def _scalars(rec: rr.RecordingStream, path: str, ticks: np.ndarray, dt: float, values: np.ndarray) -> None:
    if len(ticks):
        rec.send_columns(path, _index(ticks, dt), rr.Scalars.columns(scalars=np.asarray(values, np.float64)))


def _series_style(rec: rr.RecordingStream, path: str, name: str, color: int | None = None) -> None:
    style = rr.SeriesLines(names=name, colors=None if color is None else [int(color)])
    rec.log(path, style, static=True)


def log_static(rec: rr.RecordingStream, scenario: Scenario) -> None:
    """The map (y up), obstacles, and the static styling of every entity."""
    rec.log(ent.WORLD, rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True)  # map y up in the 2D view
    b = scenario.bounds
    rec.log(
        ent.BOUNDS,
        rr.Boxes2D(mins=[b.xmin, b.ymin], sizes=[b.xmax - b.xmin, b.ymax - b.ymin], colors=cv.BOUNDS_RGBA),
        static=True,
    )
    obs = scenario.obstacles
    if obs.n_circles:
        rec.log(
            ent.OBSTACLE_CIRCLES,
            rr.Ellipses2D(
                centers=obs.circle_centers,
                half_sizes=np.repeat(obs.circle_radii[:, None], 2, axis=1),
                colors=cv.OBSTACLE_RGBA,
                line_radii=0.05,
            ),
            static=True,
        )
    if obs.n_walls:
        rec.log(
            ent.OBSTACLE_WALLS,
            rr.LineStrips2D(
                np.stack([obs.wall_starts, obs.wall_ends], axis=1), colors=cv.OBSTACLE_RGBA, radii=0.06
            ),
            static=True,
        )
    rec.log(ent.GOALS, rr.Points2D.from_fields(radii=GOAL_RADIUS, colors=cv.GOAL_RGBA), static=True)
    # Per-agent labels would cover a dense swarm: they stay in the data (hover, selection panel) but are
    # not drawn on the map; the pins carry their group's label instead.
    rec.log(
        ent.AGENTS,
        rr.Points2D.from_fields(radii=AGENT_RADIUS, draw_order=30.0, show_labels=False),
        static=True,
    )
    rec.log(
        ent.PINS, rr.Points2D.from_fields(radii=PIN_RADIUS, draw_order=25.0, show_labels=True), static=True
    )
    rec.log(
        ent.VIRTUAL_NODES, rr.Points2D.from_fields(radii=VIRTUAL_NODE_RADIUS, draw_order=35.0), static=True
    )
    rec.log(ent.WAYPOINTS, rr.Points2D.from_fields(radii=WAYPOINT_RADIUS, draw_order=28.0), static=True)
    rec.log(
        ent.EDGES,
        rr.LineStrips2D.from_fields(radii=EDGE_RADIUS, colors=cv.EDGE_RGBA, draw_order=10.0),
        static=True,
    )
    rec.log(
        ent.BROKEN_EDGES,
        rr.LineStrips2D.from_fields(radii=BROKEN_EDGE_RADIUS, colors=cv.BROKEN_EDGE_RGBA, draw_order=11.0),
        static=True,
    )
    for i in range(scenario.n_agents):
        _series_style(rec, ent.metric_path(i), f"m_{i}")
    thr = scenario.params.connectivity_threshold
    _series_style(rec, ent.METRIC_THRESHOLD, f"threshold {thr:g}", cv.THRESHOLD_RGBA)
    _series_style(rec, ent.GROUP_COUNT, "groups")
    _series_style(rec, ent.MIN_CLEARANCE, "min obstacle clearance [m]")
    _series_style(rec, ent.MIN_DISTANCE, "min inter-agent distance [m]")
    _series_style(rec, ent.D_SAFE, f"d_safe {scenario.params.d_safe:g} m", cv.THRESHOLD_RGBA)
    _series_style(rec, ent.SAFETY_FILTERED, "agents the safety filter bound")


@dataclass
class _State:
    """What logging a row depends on beyond the row: the edges broken so far, the labels last sent,
    the entities already styled, the goals in force."""

    n: int
    default_goal: tuple[float, float]
    broken_keys: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    broken_since: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    broken_until: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    split_events: list = field(default_factory=list)
    last_label_state: np.ndarray | None = None
    styled: set = field(default_factory=set)  # entity paths whose static style is logged
    goals: cv.GoalTracker | None = None

    def __post_init__(self) -> None:
        self.goals = cv.GoalTracker(self.default_goal)


def _log_rows(
    rec: rr.RecordingStream,
    sc: Scenario,
    rows: Mapping[str, np.ndarray],
    state: _State,
    *,
    arrows: bool = False,
    tick_latency: np.ndarray | None = None,
) -> None:
    """Everything derived from T recorded rows (arrays with a leading row axis)."""
    ticks = np.asarray(rows["tick"], dtype=np.int64)
    t_rows = len(ticks)
    if t_rows == 0:
        return
    dt = sc.dt
    q = np.asarray(rows["q"], dtype=np.float64)
    n = q.shape[1]
    group = np.asarray(rows["group"], dtype=np.int64)
    pin = np.asarray(rows["pin"], dtype=bool)
    stranded = np.asarray(rows["stranded"], dtype=bool)
    idx = _index(ticks, dt)
    per_row = np.full(t_rows, n, dtype=np.int64)

    # Agents: positions and colours every row, labels when they change.
    rec.send_columns(
        ent.AGENTS,
        idx,
        rr.Points2D.columns(positions=q.reshape(-1, 2), colors=cv.group_rgba(group).reshape(-1)).partition(
            per_row
        ),
    )
    ch, state.last_label_state = cv.label_change_rows(group, pin, stranded, state.last_label_state)
    if len(ch):
        labels = [lab for k in ch for lab in cv.agent_labels(group[k], pin[k], stranded[k])]
        rec.send_columns(
            ent.AGENTS, _index(ticks[ch], dt), rr.Points2D.columns(labels=labels).partition(per_row[ch])
        )

    # Pins, virtual nodes, current waypoints.
    def points(path: str, values: np.ndarray, mask: np.ndarray, label: str | None) -> None:
        rag, _ = cv.masked_points(values, mask)
        gids = group[np.nonzero(mask)]
        cols: dict[str, Any] = {"positions": rag.values, "colors": cv.group_rgba(gids)}
        if label is not None:
            cols["labels"] = [label.format(g=g) for g in gids.tolist()]
        rec.send_columns(path, idx, rr.Points2D.columns(**cols).partition(rag.lengths))

    points(ent.PINS, q, cv.pin_mask(group, pin), "pin g{g}")
    q_vn = np.asarray(rows["q_vn"], dtype=np.float64)
    points(ent.VIRTUAL_NODES, q_vn, cv.virtual_node_mask(group, rows["minimal"], q_vn), None)
    q_ref = np.asarray(rows["q_ref"], dtype=np.float64)
    points(ent.WAYPOINTS, q_ref, cv.waypoint_mask(group, q_ref), "wp g{g}")

    # Edges.
    frames = cv.edge_frames(
        q, group, ticks, sc.params.r, (state.broken_keys, state.broken_since, state.broken_until)
    )
    for path, rag in ((ent.EDGES, frames.active), (ent.BROKEN_EDGES, frames.broken)):
        rec.send_columns(
            path, idx, rr.LineStrips2D.columns(strips=_strips(rag.values)).partition(rag.lengths)
        )

    if arrows:
        for path, vec, color in ((ent.VELOCITY, rows["p"], 0x1F77B4FF), (ent.CONTROL, rows["u"], 0xFF7F0EFF)):
            rec.send_columns(
                path,
                idx,
                rr.Arrows2D.columns(
                    origins=q.reshape(-1, 2), vectors=np.asarray(vec, np.float64).reshape(-1, 2)
                ).partition(per_row),
            )
            if path not in state.styled:
                rec.log(path, rr.Arrows2D.from_fields(colors=color, radii=ARROW_RADIUS), static=True)
                state.styled.add(path)

    # Time series.
    metric = np.asarray(rows["metric"], dtype=np.float64)
    for i in range(n):
        _scalars(rec, ent.metric_path(i), ticks, dt, metric[:, i])
    _scalars(rec, ent.METRIC_THRESHOLD, ticks, dt, np.full(t_rows, sc.params.connectivity_threshold))
    series = cv.group_series(group, pin, q, np.asarray(rows["u"], np.float64), q_ref)
    for g, gs in series.items():
        if ent.tracking_error_path(g) not in state.styled:
            color = int(cv.group_rgba(g))
            _series_style(rec, ent.tracking_error_path(g), f"group {g}", color)
            _series_style(rec, ent.pin_effort_path(g), f"group {g}", color)
            state.styled.add(ent.tracking_error_path(g))
        _scalars(rec, ent.tracking_error_path(g), ticks[gs.rows], dt, gs.tracking_error)
        _scalars(rec, ent.pin_effort_path(g), ticks[gs.rows], dt, gs.pin_effort)
    _scalars(rec, ent.GROUP_COUNT, ticks, dt, cv.group_count(group).astype(np.float64))
    clearance = cv.min_clearance(q, group, sc.obstacles)
    if clearance is not None:
        _scalars(rec, ent.MIN_CLEARANCE, ticks, dt, clearance)
    _scalars(rec, ent.MIN_DISTANCE, ticks, dt, frames.min_distance)
    _scalars(rec, ent.D_SAFE, ticks, dt, np.full(t_rows, float(sc.params.d_safe)))
    if "safety" in rows:
        bound = (np.asarray(rows["safety"]) >= 2) & (group >= 0)
        _scalars(rec, ent.SAFETY_FILTERED, ticks, dt, bound.sum(axis=1).astype(np.float64))
    if tick_latency is not None:
        lat = np.asarray(tick_latency, dtype=np.float64).reshape(-1)
        if len(lat) != t_rows:
            raise ValueError(f"tick_latency: {len(lat)} values for {t_rows} rows")
        if ent.TICK_LATENCY not in state.styled:
            _series_style(rec, ent.TICK_LATENCY, "tick latency [ms]")
            state.styled.add(ent.TICK_LATENCY)
        _scalars(rec, ent.TICK_LATENCY, ticks, dt, lat * 1e3)


def _log_events(
    rec: rr.RecordingStream, sc: Scenario, events: list[Mapping[str, Any]], state: _State
) -> None:
    """Text logs, plans, goals and the broken-edge schedule for a batch of event dicts."""
    dt = sc.dt
    by_kind: dict[str, list[Mapping[str, Any]]] = {}
    for e in sorted(events, key=lambda e: int(e["tick"])):
        by_kind.setdefault(str(e.get("kind", "event")), []).append(e)
    for kind, evs in sorted(by_kind.items()):
        texts, levels = zip(*(cv.event_text(e) for e in evs), strict=True)
        ticks = np.array([int(e["tick"]) for e in evs], dtype=np.int64)
        rec.send_columns(
            ent.event_path(kind), _index(ticks, dt), rr.TextLog.columns(text=texts, level=levels)
        )
    for frame in cv.plan_frames(events):
        if len(frame.waypoints):
            cols = rr.LineStrips2D.columns(
                strips=[frame.waypoints],
                labels=[frame.label],
                colors=[int(cv.group_rgba(frame.group))],
                radii=[PLAN_RADIUS],
            ).partition([1])
        else:  # idle: no path
            cols = rr.LineStrips2D.columns(strips=np.zeros((0, 2, 2))).partition([0])
        rec.send_columns(ent.plan_path(frame.operator), _index(np.array([frame.tick]), dt), cols)
    _goal_frames(rec, sc, state.goals.frames(events))
    splits = [e for e in events if e.get("kind") in ("split", "merge")]
    if splits:
        state.split_events.extend(splits)
        state.broken_keys, state.broken_since, state.broken_until = cv.broken_schedule(
            state.split_events, state.n
        )


def _goal_frames(rec: rr.RecordingStream, sc: Scenario, frames) -> None:
    for tick, pts, labels in frames:
        rec.send_columns(
            ent.GOALS,
            _index(np.array([tick]), sc.dt),
            rr.Points2D.columns(positions=pts, labels=labels).partition([len(pts)]),
        )


# ------------------------------------------------------------------------------------------------ API


def log_run(
    rec: rr.RecordingStream,
    arrays: Mapping[str, np.ndarray],
    doc: Mapping[str, Any],
    *,
    arrows: bool = False,
    tick_latency: np.ndarray | None = None,
    scenario: Scenario | None = None,
) -> None:
    """Log a whole run record (``run.npz`` arrays, ``run.json`` document) to ``rec`` as columns.

    ``arrows`` adds velocity and control arrows; ``tick_latency`` (seconds, one per row) adds the
    distributed runtime's tick latency series. ``scenario`` saves re-parsing ``doc["scenario"]``.
    """
    sc = scenario if scenario is not None else scenario_from_doc(doc)
    make_deterministic(rec)
    log_static(rec, sc)
    state = _State(n=sc.n_agents, default_goal=sc.goal)
    _log_events(rec, sc, list(doc.get("events", [])), state)
    if "tick" in arrays and len(arrays["tick"]):
        _log_rows(rec, sc, {k: arrays[k] for k in ROW_KEYS}, state, arrows=arrows, tick_latency=tick_latency)


class TickLogger:
    """Log a run as it goes, one recorded tick at a time (the zenoh recorder service uses this).

    ``log_tick(row, events)``: ``row`` maps the ``run.npz`` names (``tick``, ``q``, ``p``, ``u``,
    ``group``, ``pin``, ``minimal``, ``metric``, ``q_ref``, ``q_vn``, ``p_vn``, ``stranded``) to that
    tick's values (``Recorder`` rows); ``events`` are event dicts (``Event.to_dict()``), each logged at its
    own tick. Give every event no later than the row of its tick (a split decided at k carries tick k+1:
    pass it with row k), and the tick-0 events with the first row. Fed the same rows and events, it logs
    the same values as :func:`log_run`.
    """

    def __init__(
        self,
        rec: rr.RecordingStream,
        scenario: Scenario,
        *,
        arrows: bool = False,
        static: bool = True,
    ):
        self.rec = rec
        self.scenario = scenario
        self.arrows = arrows
        self._state = _State(n=scenario.n_agents, default_goal=scenario.goal)
        make_deterministic(rec)
        if static:
            log_static(rec, scenario)

    def log_events(self, events: Iterable[Mapping[str, Any]]) -> None:
        _log_events(self.rec, self.scenario, list(events), self._state)

    def log_tick(
        self,
        row: Mapping[str, Any],
        events: Iterable[Mapping[str, Any]] = (),
        *,
        tick_latency: float | None = None,
    ) -> None:
        """Log one recorded tick; ``tick_latency`` in seconds (optional)."""
        self.log_events(events)
        rows = {k: np.asarray(row[k])[None] for k in ROW_KEYS}
        lat = None if tick_latency is None else np.array([float(tick_latency)])
        _log_rows(self.rec, self.scenario, rows, self._state, arrows=self.arrows, tick_latency=lat)
