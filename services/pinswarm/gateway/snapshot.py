"""Pure: a mission's protocol messages -> its latest consistent state, metrics and event log.

:class:`MissionSnapshot` is fed the raw samples the gateway's zenoh session receives for one run
(``world/state``, ``monitor/assign``, ``operator/<o>/ref``, ``agents/<s>/cmd``) and answers the API's
read routes. It holds no I/O and no clock of its own (callers pass ``now``), so it is unit-tested on
hand-made messages.

Consistency. The world publishes the state of tick k before the monitor's assignment in force at k and
the operators' references for k are necessarily in, so the snapshot shows the largest tick ``T`` whose
state, assignment (``monitor/assign`` up to T) and every operator's reference (up to T) have all arrived:
row T of the answer is what the in-process engine records as row T. Group goals and paths therefore change
in ``state`` exactly at the tick a goal takes effect.

Every field of ``state`` and ``metrics`` is of that one tick T: the pin effort is the command in force at
T, the safety figures span the ticks up to T, and a claim (which the gateway keeps, not the services) is
shown as it was noted at T (:meth:`ClaimView.at`), never as changed since.

* A message that fails protocol validation (or belongs to another run) is dropped and counted by reason
  (``drops``); it never raises.
* ``cmd`` payloads are decoded only for the shards that hold a pin (pin effort is all the gateway needs).
* Events (inside assign / ref bodies) are appended to the log in the record's order, monitor first then
  operators by id, once every message of their tick is in. The gateway appends its own (claims).
* Group path: the latest ``plan`` event of the group's operator (``waypoints``); current waypoint: the
  reference in force (``q_ref``, ``index``).
"""

from __future__ import annotations

import math
from collections import Counter, deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pinswarm.components.messages import Assignment, Reference, WorldState
from pinswarm.components.operator import Operator
from pinswarm.engine.safety_figures import RunningSafety
from pinswarm.network import remove_edges
from pinswarm.planning import WaypointFollower
from pinswarm.protocol import Keys, ProtocolError, decode
from pinswarm.protocol import messages as pm
from pinswarm.protocol.shards import shard_ids, shard_of
from pinswarm.scenario import Scenario

from .models import (
    AgentState,
    ConnectivityMetric,
    EventModel,
    FoxgloveServer,
    GroupMetrics,
    GroupState,
    Metrics,
    MissionState,
    SafetyMetrics,
)

KEEP_TICKS = 64  # per message kind, the ticks kept for lookups "in force at T"
MAX_EVENTS = 20_000
RATE_WINDOW_S = 2.0


# A claim's route: (waypoints, index of the one served, reference served)
Route = tuple[tuple[tuple[float, float], ...] | None, int, tuple[float, float] | None]


@dataclass
class ClaimView:
    """What the gateway knows of an external operator's hold on a group (for ``state``).

    The fields are the gateway's working copy; every change is noted with the latest tick seen
    (:meth:`note`), and ``state`` of tick T shows the claim as noted at T (:meth:`at`): a claim made
    after T is not shown in the state of T.
    """

    claimant: str
    operator: int
    since_tick: int
    waypoints: list[tuple[float, float]] | None = None
    index: int = 0
    reference: tuple[float, float] | None = None
    acceptance_radius: float | None = None
    log: list[tuple[int, Route]] = field(default_factory=list, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.log:
            self.note(self.since_tick)

    @property
    def route(self) -> Route:
        wps = tuple(self.waypoints) if self.waypoints else None
        return (wps, self.index, self.reference)

    def note(self, tick: int) -> None:
        """Record the current waypoints, index and reference as in force from ``tick``."""
        self.log.append((int(tick), self.route))
        del self.log[:-KEEP_TICKS]

    def at(self, tick: int) -> Route | None:
        """The route as noted at ``tick`` (None: the claim was not made yet at that tick)."""
        return _in_force(dict(self.log), tick)

    def advance(self, tracked, default_radius: float) -> bool:
        """Serve the next waypoints by :class:`~pinswarm.planning.WaypointFollower`'s rule from the
        tracked point; True if the reference changed."""
        if not self.waypoints:
            return False
        radius = self.acceptance_radius if self.acceptance_radius is not None else default_radius
        i = WaypointFollower(np.asarray(self.waypoints, dtype=float), radius).advance(self.index, tracked)
        if i == self.index:
            return False
        self.index, self.reference = i, self.waypoints[i]
        return True


@dataclass
class _Pending:
    monitor: list[dict] = field(default_factory=list)
    operators: dict[int, list[dict]] = field(default_factory=dict)


def _finite(x: float) -> float | None:
    return float(x) if x is not None and math.isfinite(x) else None


def _pt(v) -> tuple[float, float]:
    return (float(v[0]), float(v[1]))


def _figures(r: RunningSafety) -> dict:
    """The fields of :class:`SafetyMetrics` as ``r`` holds them now (a copy)."""
    return {k: getattr(r, k) for k in SafetyMetrics.model_fields}


def _in_force(d: dict[int, Any], tick: int):
    """The value whose key is the largest <= tick (None if there is none)."""
    best = None
    best_k = None
    for k, v in d.items():
        if k <= tick and (best_k is None or k > best_k):
            best, best_k = v, k
    return best


class MissionSnapshot:
    def __init__(self, run: str, scenario: Scenario, agents_per_process: int = 1):
        self.run = run
        self.keys = Keys(run)
        self.sc = scenario
        self.n = scenario.n_agents
        self.ops = scenario.operators
        self.shards = shard_ids(self.n, agents_per_process)
        self.shard_of = shard_of(self.n, agents_per_process)
        self.states: dict[int, WorldState] = {}
        self.assigns: dict[int, Assignment] = {}
        self.observations: dict[int, np.ndarray] = {}  # observed tick -> metric (N,)
        self.refs: list[dict[int, Reference | None]] = [{} for _ in range(self.ops)]
        self.plans: list[list[tuple[int, int, list[tuple[float, float]]]]] = [[] for _ in range(self.ops)]
        self.pending: dict[int, _Pending] = {}
        self.events: deque[EventModel] = deque(maxlen=MAX_EVENTS)
        self.seq = 0
        self.u_pin: dict[int, dict[int, tuple[float, float]]] = {}  # cmd tick -> {agent: u} (pin shards)
        self.pin_shards: set[int] = set()
        self.drops: Counter = Counter()
        self.received: Counter = Counter()
        self.last_state = -1
        self.last_assign = -1
        self.last_ref = [-1] * self.ops
        self.flushed = -1
        self._window: deque[tuple[float, int]] = deque()
        self._cache: tuple | None = None
        self.safety = RunningSafety(scenario.obstacles, scenario.params.d_safe)
        self.safety_by_tick: dict[int, dict] = {}  # state tick -> the run-wide figures up to that tick

    # ------------------------------------------------------------------ ingest
    def ingest(self, key: str, payload: bytes, now: float = 0.0) -> None:
        """Decode, validate and file one sample; malformed or foreign ones are dropped and counted."""
        parsed = self.keys.parse(key)
        if parsed is None:
            self.drops["foreign key"] += 1
            return
        topic, arg = parsed
        try:
            if topic == "state":
                self._on_state(decode(payload, run=self.run, kinds={"state"}), now)
            elif topic == "assign":
                self._on_assign(decode(payload, run=self.run, kinds={"assign"}))
            elif topic == "ref":
                self._on_ref(decode(payload, run=self.run, kinds={"ref"}), arg)
            elif topic == "cmd":
                if arg.isdigit() and int(arg) in self.pin_shards:
                    self._on_cmd(decode(payload, run=self.run, kinds={"cmd"}))
                return
            else:
                return
        except ProtocolError as exc:
            self.drops[str(exc).split(":")[0]] += 1
            return
        self._advance()

    def _on_state(self, msg: dict, now: float) -> None:
        s = pm.state_from(msg, self.n)
        self.received["state"] += 1
        if s.tick > self.last_state:  # each tick counts once towards the run-wide safety figures
            self.safety.update(s.tick, s.q, s.failed)
            self.safety_by_tick[s.tick] = _figures(self.safety)
            self._prune(self.safety_by_tick)
        self.states[s.tick] = s
        self.last_state = max(self.last_state, s.tick)
        self._prune(self.states)
        self._window.append((now, s.tick))
        while self._window and now - self._window[0][0] > RATE_WINDOW_S:
            self._window.popleft()

    def _on_assign(self, msg: dict) -> None:
        a, observed, metric, _stranded, events = pm.assign_from(msg, self.n)
        self.received["assign"] += 1
        self.assigns[a.tick] = a
        self.last_assign = max(self.last_assign, a.tick)
        if observed >= 0 and metric is not None:
            self.observations[observed] = metric
            self._prune(self.observations)
        self._prune(self.assigns)
        self.pending.setdefault(a.tick, _Pending()).monitor.extend(events)
        pins = np.flatnonzero(a.pin)
        self.pin_shards = {int(self.shard_of[p]) for p in pins}

    def _on_ref(self, msg: dict, op_text: str) -> None:
        op, _observed, ref, events = pm.ref_from(msg, self.ops)
        if op_text != str(op):
            raise ProtocolError("ref.operator: does not match its key")
        self.received["ref"] += 1
        tick = msg["tick"]
        self.refs[op][tick] = ref
        self.last_ref[op] = max(self.last_ref[op], tick)
        self._prune(self.refs[op])
        self.pending.setdefault(tick, _Pending()).operators.setdefault(op, []).extend(events)
        for e in events:
            if e.get("kind") == "plan" and isinstance(e.get("waypoints"), list):
                try:
                    wps = [_pt(w) for w in e["waypoints"]]
                    self.plans[op].append((int(e["tick"]), int(e.get("group", -1)), wps))
                except (TypeError, ValueError, IndexError):
                    self.drops["ref.events.plan"] += 1
                del self.plans[op][:-4]

    def _on_cmd(self, msg: dict) -> None:
        _shard, cmd, _tables = pm.cmd_from(msg, self.n, self.shards)
        self.received["cmd"] += 1
        row = self.u_pin.setdefault(cmd.tick, {})
        for i, agent in enumerate(cmd.ids):
            row[int(agent)] = _pt(cmd.u[i])
        self._prune(self.u_pin)

    @staticmethod
    def _prune(d: dict[int, Any]) -> None:
        if len(d) > KEEP_TICKS:
            for k in sorted(d)[: len(d) - KEEP_TICKS]:
                del d[k]

    # ------------------------------------------------------------------ consistency and events
    @property
    def bound(self) -> int:
        """Every assign and ref message up to this tick is in."""
        return min([self.last_assign, *self.last_ref]) if self.ops else self.last_assign

    @property
    def tick(self) -> int | None:
        """The latest consistent tick T (see the module doc), None before the first."""
        b = self.bound
        best = None
        for t in self.states:
            if t <= b and (best is None or t > best):
                best = t
        return best

    def _advance(self) -> None:
        b = self.bound
        if b <= self.flushed:
            return
        for t in sorted(k for k in self.pending if k <= b):
            p = self.pending.pop(t)
            for e in p.monitor:
                self._log(e, "monitor")
            for op in sorted(p.operators):
                for e in p.operators[op]:
                    self._log(e, f"operator-{op}")
        self.flushed = b

    def flush_all(self) -> None:
        """At the end of a run: log what is pending even if a service never sent its last message."""
        self.flushed = -1
        for t in sorted(self.pending):
            p = self.pending.pop(t)
            for e in p.monitor:
                self._log(e, "monitor")
            for op in sorted(p.operators):
                for e in p.operators[op]:
                    self._log(e, f"operator-{op}")

    def _log(self, e: dict, source: str) -> None:
        tick = e.get("tick")
        tick = int(tick) if isinstance(tick, int) and not isinstance(tick, bool) else self.last_state
        data = {k: v for k, v in e.items() if k not in ("tick", "kind")}
        self.events.append(
            EventModel(seq=self.seq, tick=max(0, tick), kind=str(e.get("kind")), source=source, data=data)
        )
        self.seq += 1

    def add_event(self, tick: int, kind: str, data: dict, source: str = "gateway") -> None:
        self._log({"tick": int(tick), "kind": kind, **data}, source)

    def events_since(self, since: int = 0, limit: int = 1000, kind: str | None = None) -> tuple[list, int]:
        """Events with ``seq >= since`` (of ``kind`` if given), at most ``limit``; and the next ``since``."""
        out = []
        for e in self.events:
            if e.seq < since or (kind is not None and e.kind != kind):
                continue
            out.append(e)
            if len(out) >= limit:
                return out, e.seq + 1
        return out, max(since, self.seq)

    # ------------------------------------------------------------------ lookups
    def rate_at(self, now: float | None = None) -> float:
        """Ticks per second over the last RATE_WINDOW_S (0 once no state came for that long)."""
        if len(self._window) < 2:
            return 0.0
        (t0, k0), (t1, k1) = self._window[0], self._window[-1]
        if now is not None and now - t1 > RATE_WINDOW_S:
            return 0.0
        return (k1 - k0) / (t1 - t0) if t1 - t0 > 1e-3 else 0.0

    @property
    def tick_rate(self) -> float:
        return self.rate_at()

    @property
    def dropped(self) -> int:
        return sum(self.drops.values())

    def assignment_at(self, tick: int) -> Assignment | None:
        return _in_force(self.assigns, tick)

    def latest_assignment(self) -> Assignment | None:
        return self.assigns.get(self.last_assign) if self.last_assign >= 0 else None

    def reference_at(self, op: int, tick: int) -> Reference | None:
        return _in_force(self.refs[op], tick) if 0 <= op < self.ops else None

    def plan_at(self, op: int, gid: int, tick: int) -> list[tuple[float, float]]:
        best = None
        for t, g, wps in self.plans[op]:
            if t <= tick and g == gid:
                best = wps
        return best or []

    def group_ids(self) -> set[int]:
        a = self.latest_assignment()
        return {g.gid for g in a.groups} if a else set()

    def tracked_point(self, gid: int) -> tuple[float, float] | None:
        """The point the group's reference steers at T: :meth:`Operator.tracked_point` (the pin, or the
        centre of a minimal group)."""
        t = self.tick
        if t is None:
            return None
        a = self.assignment_at(t)
        g = a.group_by_id(gid) if a else None
        if g is None or not g.members:
            return None
        return _pt(Operator.tracked_point(g, self.states[t]))

    def pin_effort_at(self, agent: int, tick: int) -> float | None:
        """|u| of ``agent``'s command in force at ``tick`` (None if its shard's commands were not read)."""
        best = None
        for k, row in self.u_pin.items():
            if k <= tick and agent in row and (best is None or k > best):
                best = k
        return None if best is None else _finite(float(np.hypot(*self.u_pin[best][agent])))

    # ------------------------------------------------------------------ answers
    def state(
        self,
        status: str,
        paused: bool,
        claims: dict[int, ClaimView] | None = None,
        foxglove: FoxgloveServer | None = None,
    ) -> MissionState | None:
        t = self.tick
        if t is None:
            return None
        # Each claim as noted at T (a claim or route the gateway changed after T shows from that tick on).
        routes = {g: (c, r) for g, c in (claims or {}).items() if (r := c.at(t)) is not None}
        key = (t, status, paused, tuple((g, c.claimant, r) for g, (c, r) in routes.items()), id(foxglove))
        if self._cache is not None and self._cache[0] == key:
            return self._cache[1]
        s = self.states[t]
        a = self.assignment_at(t)
        group = a.group if a is not None else np.full(self.n, -1)
        pin = a.pin if a is not None else np.zeros(self.n, bool)
        minimal = a.minimal if a is not None else np.zeros(self.n, bool)
        agents = [
            AgentState(
                id=i,
                q=_pt(s.q[i]),
                p=_pt(s.p[i]),
                group=int(group[i]),
                pin=bool(pin[i]),
                minimal=bool(minimal[i]),
                failed=bool(s.failed[i]),
            )
            for i in range(self.n)
        ]
        groups = []
        for g in a.groups if a is not None else ():
            ref = self.reference_at(g.operator, t)
            if ref is not None and ref.gid != g.gid:
                ref = None
            claim, route = routes.get(g.gid, (None, None))
            wps, index, reference = route if route is not None else (None, 0, None)
            if claim is not None and wps:
                path = list(wps)
            elif claim is not None:
                path = [reference] if reference else []
            else:
                path = self.plan_at(g.operator, g.gid, t)
            members = list(g.members)
            centroid = _pt(s.q[members].mean(axis=0)) if members else None
            groups.append(
                GroupState(
                    id=g.gid,
                    members=members,
                    pin=g.pin,
                    minimal=g.minimal,
                    operator=g.operator,
                    goal=_pt(g.goal),
                    centroid=centroid,
                    path=path,
                    waypoint=_pt(ref.q_ref) if ref is not None and ref.status != "idle" else None,
                    waypoint_index=(index if claim is not None and wps else ref.waypoint_index)
                    if ref is not None and ref.status != "idle"
                    else None,
                    status=ref.status if ref is not None else None,
                    claimed_by=claim.claimant if claim is not None else None,
                )
            )
        broken = a.broken if a is not None else np.zeros((0, 2), np.int64)
        edges = remove_edges(s.edges, broken) if len(broken) else s.edges
        out = MissionState(
            mission=self.run,
            status=status,
            paused=paused,
            tick=t,
            time=round(t * self.sc.dt, 9),
            agents=agents,
            groups=groups,
            edges=[(int(i), int(j)) for i, j in edges],
            broken=[(int(i), int(j)) for i, j in broken],
            foxglove=foxglove,
        )
        self._cache = (key, out)
        return out

    def metrics(self, now: float | None = None) -> Metrics | None:
        t = self.tick
        if t is None:
            return None
        s = self.states[t]
        a = self.assignment_at(t)
        metric = _in_force(self.observations, t)
        thr = float(self.sc.params.connectivity_threshold)
        finite = metric[np.isfinite(metric)] if metric is not None else np.zeros(0)
        per_group = []
        lead = None
        for g in a.groups if a is not None else ():
            members = list(g.members)
            if not members:
                continue
            ref = self.reference_at(g.operator, t)
            err = None
            if ref is not None and ref.gid == g.gid and ref.status in ("ok", "arrived", "external"):
                c = s.q[members].mean(axis=0)
                err = _finite(float(np.hypot(c[0] - ref.q_ref[0], c[1] - ref.q_ref[1])))
            effort = self.pin_effort_at(g.pin, t) if g.pin >= 0 else None
            gm = metric[members] if metric is not None else np.zeros(0)
            gm = gm[np.isfinite(gm)]
            per_group.append(
                GroupMetrics(
                    id=g.gid,
                    size=len(members),
                    connectivity_max=_finite(float(gm.max())) if len(gm) else None,
                    tracking_error=err,
                    pin_effort=effort,
                )
            )
            if g.pin >= 0 and (lead is None or g.pin < lead[0]):
                lead = (g.pin, per_group[-1])
        return Metrics(
            mission=self.run,
            tick=t,
            time=round(t * self.sc.dt, 9),
            group_count=len(per_group),
            connectivity=ConnectivityMetric(
                max=_finite(float(finite.max())) if len(finite) else None,
                mean=_finite(float(finite.mean())) if len(finite) else None,
                threshold=thr,
            ),
            tracking_error=lead[1].tracking_error if lead else None,
            pin_effort=lead[1].pin_effort if lead else None,
            groups=per_group,
            tick_rate=round(self.rate_at(now), 3),
            dropped_messages=self.dropped,
            safety=self.safety_metrics(t),
        )

    def safety_metrics(self, tick: int | None = None) -> SafetyMetrics:
        """The run-wide safety figures over the ticks up to ``tick`` (default: every tick seen)."""
        figures = _in_force(self.safety_by_tick, tick) if tick is not None else None
        if figures is None:
            figures = _figures(self.safety)
        return SafetyMetrics(**figures)
