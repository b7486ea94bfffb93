"""NetworkMonitor: the logical network. Proximity graph, connectivity metric (eq 11), active splitting
(§3.2), groups and minimal groups, pin selection (eq 12, §3.3) and operator assignment (§3.1).

Rules (documented choices where the paper is silent; docs/model.md §6):

* Graph: proximity pairs within r among live agents, minus every edge a split has broken (kept broken).
* N_min = floor(N / operators) with the initial N; a group is minimal when |S| < 2 N_min.
* A non-minimal group is split when some member's metric m_i >= threshold has held for ``debounce``
  consecutive ticks, a free operator exists, and a cut exists that leaves both parts connected and
  >= N_min (``find_split``). Attempts are retried at most every ``debounce`` ticks. Minimal groups
  are never split. So groups never outnumber operators.
* After a split both parts get a pin by the scenario's method; the part holding the old pin keeps the
  group id, the operator and the goal; the other part gets a new id and the lowest free operator, and
  inherits the goal.
* A failed agent leaves its group; if it was the pin, the group gets a new pin by the same method.
* Decisions taken at tick k apply from tick k+1.

Under the safe default (``Params.model == "safe"``; docs/choices.md, "Navigation") two departures from
the paper's literal rule (``"paper"`` keeps it):

* splits serve avoidance: a member's metric counts towards a split only while an obstacle surface lies
  within its sensing range r, and no split fires during the first ``SETTLE_SECONDS`` of a run (a random
  start is stretched everywhere, with no obstacle in sight);
* a stuck group may split: a non-minimal group whose centre has moved less than ``STUCK_DISTANCE``
  in ``STUCK_SECONDS``, away from its goal and with an obstacle within r of a member, is split as if
  stretched (the split event's ``reason`` says which), so that smaller groups with pins and routes of
  their own can pass where the whole could not;
* a piece of a group cut off from its pin (the group's own graph in pieces for ``debounce`` ticks)
  becomes a group of its own when an operator is free (event ``regroup``), so that it is led to the
  goal and can merge there, instead of drifting; it may be smaller than N_min, but the groups never
  outnumber the operators;
* a pin cut off from the largest piece of its group (members in sight of one another within r) for
  ``PIN_CUT_SECONDS`` without closing in by ``PIN_CLOSING`` is replaced by a pin of that piece
  (``pin_change``, reason ``cut off``);
* groups merge again: two groups with the same goal (within ``MERGE_GOAL_TOLERANCE``) whose members
  sense each other for ``debounce`` consecutive ticks, while no member of either would trigger a split
  (stretched near an obstacle) and ``MERGE_COOLDOWN_SECONDS`` after either was last split, become one
  group (the lower id
  keeps its id and operator; the edges broken between them are restored; the pin is chosen anew by the
  scenario's method; the other operator returns to the pool). Only if the merged group can stop at
  its goal: its centre's speed v̄ obeys v̄² <= 2 a D + ``MERGE_REST_SPEED``², with D the centre's
  distance to the goal and a the deceleration the centre drive budgets for the merged size
  (:func:`pinswarm.planning.drive.group_deceleration`): one pin's bounded input decelerates N agents
  by at most u_max / N, so two groups that meet at speed just short of their goal would coast past it
  as one (they merge once at rest there instead). An operator's merge request is not gated.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pinswarm.arrival import arrival_radius
from pinswarm.components.messages import Assignment, Event, GroupInfo, WorldState
from pinswarm.components.pieces import pin_cut_off
from pinswarm.geometry import ObstacleSet
from pinswarm.network import (
    components,
    connectivity_metric,
    find_split,
    is_minimal,
    n_min,
    remove_edges,
    select_pin_in_graph,
)
from pinswarm.params import Params
from pinswarm.planning.drive import group_deceleration
from pinswarm.seeding import child_rng

SETTLE_SECONDS = 3.0  # safe model: no split before this much simulated time
MERGE_GOAL_TOLERANCE = 1.0  # m: goals this close count as the same goal
MERGE_REST_SPEED = 0.1  # m/s: a merged group this slow counts as at rest, wherever it is
MERGE_COOLDOWN_SECONDS = 5.0  # a group split this recently does not merge
STUCK_DISTANCE = 0.5  # m: a group whose centre moves less than this ...
STUCK_SECONDS = 10.0  # ... in this long, away from its goal and beside an obstacle, may be split
PIN_CHECK_TICKS = 25  # safe model: ticks between two looks at whether a pin is cut off from its group
PIN_CUT_SECONDS = 4.0  # a pin cut off this long without closing in by PIN_CLOSING is replaced
PIN_CLOSING = 1.0  # m


@dataclass
class _Group:
    gid: int
    members: np.ndarray
    pin: int
    operator: int
    goal: tuple[float, float]
    fire_count: int = 0
    last_attempt: int = -(10**9)
    fragmented: bool = False
    fragment_count: int = 0  # consecutive ticks the group's own graph has been in pieces
    last_split: int = -(10**9)
    anchor: tuple[int, np.ndarray] | None = None  # (tick, centre) of the stuck test
    cut_mark: tuple[int, float] | None = None  # (tick, gap) since the pin was seen cut off (safe model)


@dataclass(frozen=True)
class MonitorOutput:
    assignment: Assignment  # in force from tick k+1
    metric: np.ndarray  # (N,) eq 11 at tick k, NaN when isolated
    stranded: np.ndarray  # (N,) bool: live agents in a graph component that holds no pin
    events: list[Event] = field(default_factory=list)


class NetworkMonitor:
    def __init__(
        self,
        n_agents: int,
        operators: int,
        params: Params,
        seed: int,
        goal: tuple[float, float],
        pin_selection: str = "gramian",
        gramian_horizon: int | None = None,
        split: bool = True,
        debounce_ticks: int = 10,
        obstacles: ObstacleSet | None = None,
        dt: float = 0.02,
    ):
        """``obstacles`` and ``dt`` serve the safe model's split and merge rules (module docstring)."""
        self.n = int(n_agents)
        self.operators = int(operators)
        self.params = params
        self.nmin = n_min(self.n, self.operators)
        self.pin_selection = pin_selection
        self.gramian_horizon = gramian_horizon
        self.split_enabled = bool(split)
        self.debounce = max(1, int(debounce_ticks))
        self.default_goal = (float(goal[0]), float(goal[1]))
        self.rng = child_rng(seed, "monitor", "pins")
        self.groups: dict[int, _Group] = {}
        self.broken = np.zeros((0, 2), dtype=np.int64)
        self.next_gid = 0
        self.failed = np.zeros(self.n, dtype=bool)
        self._labels_cache: tuple | None = None
        self._assignment: Assignment | None = None
        self._pending_goals: list[tuple[int | None, tuple[float, float]]] = []
        self.obstacles = obstacles if obstacles is not None else ObstacleSet()
        self.safe_rules = params.safe
        self.settle_ticks = int(round(SETTLE_SECONDS / dt))
        self.merge_cooldown = int(round(MERGE_COOLDOWN_SECONDS / dt))
        self.stuck_ticks = int(round(STUCK_SECONDS / dt))
        self.dt = float(dt)
        self._merge_count: dict[tuple[int, int], int] = {}
        self._pending_merges: list[tuple[int, int]] = []

    # ------------------------------------------------------------------ helpers
    def _graph(self, state: WorldState) -> np.ndarray:
        return remove_edges(state.edges, self.broken) if len(self.broken) else state.edges

    def _choose_pin(self, members: np.ndarray, graph: np.ndarray) -> int:
        return select_pin_in_graph(
            self.pin_selection, members, graph, rng=self.rng, horizon=self.gramian_horizon
        )

    def _free_operator(self) -> int | None:
        used = {g.operator for g in self.groups.values()}
        for op in range(self.operators):
            if op not in used:
                return op
        return None

    def _assignment_for(self, tick: int) -> Assignment:
        group = np.full(self.n, -1, dtype=np.int64)
        pin = np.zeros(self.n, dtype=bool)
        minimal = np.zeros(self.n, dtype=bool)
        infos = []
        for gid in sorted(self.groups):
            g = self.groups[gid]
            group[g.members] = gid
            mini = is_minimal(len(g.members), self.nmin)
            minimal[g.members] = mini
            if g.pin >= 0:
                pin[g.pin] = True
            infos.append(
                GroupInfo(
                    gid=gid,
                    members=tuple(g.members.tolist()),
                    pin=int(g.pin),
                    minimal=bool(mini),
                    operator=int(g.operator),
                    goal=g.goal,
                )
            )
        return Assignment(
            tick=tick, group=group, pin=pin, minimal=minimal, broken=self.broken.copy(), groups=tuple(infos)
        )

    # ------------------------------------------------------------------ API
    def initial(self, state: WorldState) -> tuple[Assignment, list[Event]]:
        """Groups at tick 0: the connected components of the initial graph, one pin each."""
        graph = self._graph(state)
        live = np.flatnonzero(~state.failed)
        labels = components(self.n, graph, live)
        comps = [np.flatnonzero(labels == lab) for lab in np.unique(labels[labels >= 0])]
        if len(comps) > self.operators:
            raise ValueError(
                f"agents: the initial proximity graph has {len(comps)} components but only "
                f"{self.operators} operators"
            )
        events = []
        for op, members in enumerate(comps):
            gid = self.next_gid
            self.next_gid += 1
            pin = self._choose_pin(members, graph)
            self.groups[gid] = _Group(gid=gid, members=members, pin=pin, operator=op, goal=self.default_goal)
            events.append(
                Event(
                    0,
                    "group_created",
                    {
                        "group": gid,
                        "members": members.tolist(),
                        "pin": pin,
                        "operator": op,
                        "method": self.pin_selection,
                    },
                )
            )
        self.failed = state.failed.copy()
        self._assignment = self._assignment_for(0)
        return self._assignment, events

    def set_goal(self, gid: int | None, goal: tuple[float, float]) -> None:
        """Queue a goal for group ``gid`` (None: every group); it takes effect with the next decision."""
        self._pending_goals.append((gid, (float(goal[0]), float(goal[1]))))

    def step(self, state: WorldState) -> MonitorOutput:
        """Observe tick k; decide the assignment in force from k+1."""
        k = state.tick
        events: list[Event] = []
        # Goals queued since the last tick.
        for gid, goal in self._pending_goals:
            if gid is None:
                self.default_goal = goal
            for t in list(self.groups) if gid is None else [gid]:
                if t in self.groups:
                    self.groups[t].goal = goal
                    events.append(Event(k + 1, "goal", {"group": t, "goal": list(goal)}))
        self._pending_goals = []
        # Faults.
        newly_failed = np.flatnonzero(state.failed & ~self.failed)
        self.failed = state.failed.copy()
        graph = self._graph(state)
        for agent in newly_failed:
            agent = int(agent)
            for g in list(self.groups.values()):
                if agent in g.members:
                    g.members = g.members[g.members != agent]
                    events.append(
                        Event(k, "fault", {"agent": agent, "group": g.gid, "was_pin": agent == g.pin})
                    )
                    if len(g.members) == 0:
                        del self.groups[g.gid]
                        events.append(Event(k + 1, "group_removed", {"group": g.gid}))
                    elif agent == g.pin:
                        g.pin = self._choose_pin(g.members, graph)
                        events.append(
                            Event(
                                k + 1,
                                "pin_change",
                                {
                                    "group": g.gid,
                                    "old": agent,
                                    "new": g.pin,
                                    "reason": "fault",
                                    "method": self.pin_selection,
                                },
                            )
                        )
        metric = connectivity_metric(state.q, graph, self.n)
        near = self._near_obstacle(state) if self.safe_rules else None
        if self.split_enabled:
            events.extend(self._consider_splits(k, state, graph, metric, near))
        merges: list[Event] = []
        for a, b in self._pending_merges:
            merges.extend(self._merge(k, state, a, b, reason="requested"))
        self._pending_merges = []
        if self.safe_rules:
            stretched = near & ~np.isnan(metric) & (metric >= self.params.connectivity_threshold)
            merges.extend(self._consider_merges(k, state, stretched))
        if any(e.kind == "merge" for e in merges):
            graph = self._graph(state)  # the edges broken between merged groups are restored
        events.extend(merges)
        if self.safe_rules:
            events.extend(self._regroup_fragments(k, graph))
            if k % PIN_CHECK_TICKS == 0:
                events.extend(self._repin_cut_off(k, state, graph))
        stranded = self._stranded_and_fragments(k, graph, events)
        self._assignment = self._assignment_for(k + 1)
        return MonitorOutput(assignment=self._assignment, metric=metric, stranded=stranded, events=events)

    def _regroup_fragments(self, k: int, graph: np.ndarray) -> list[Event]:
        """Safe model: a piece of a group cut off from its pin for ``debounce`` ticks becomes a group of
        its own when an operator is free (the largest such piece first), so that it is led to the goal
        rather than left to drift; the groups never outnumber the operators."""
        events: list[Event] = []
        live = np.flatnonzero(~self.failed)
        _, intra = self._labels(graph, live)
        for gid in sorted(self.groups):
            g = self.groups[gid]
            parts = intra[g.members]
            if g.pin < 0 or not (parts != parts[0]).any():
                g.fragment_count = 0
                continue
            g.fragment_count += 1
            if g.fragment_count < self.debounce:
                continue
            op = self._free_operator()
            if op is None:
                continue
            labels, counts = np.unique(parts[parts != intra[g.pin]], return_counts=True)
            piece = g.members[parts == labels[np.argmax(counts)]]
            g.members = g.members[~np.isin(g.members, piece)]
            g.fragment_count = 0
            new_gid = self.next_gid
            self.next_gid += 1
            new = _Group(gid=new_gid, members=np.sort(piece), pin=-1, operator=op, goal=g.goal)
            new.pin = self._choose_pin(new.members, graph)
            new.last_split = k
            self.groups[new_gid] = new
            self._labels_cache = None
            events.append(
                Event(
                    k + 1,
                    "regroup",
                    {
                        "group": gid,
                        "new_group": new_gid,
                        "members": g.members.tolist(),
                        "new_members": new.members.tolist(),
                        "new_pin": int(new.pin),
                        "operator": g.operator,
                        "new_operator": op,
                        "reason": "cut off from the pin",
                    },
                )
            )
        return events

    def _repin_cut_off(self, k: int, state: WorldState, graph: np.ndarray) -> list[Event]:
        """Safe model: a pin cut off from the largest piece of its group (members in sight of one
        another within r, :func:`pinswarm.components.pieces.pin_cut_off`) for ``PIN_CUT_SECONDS``
        without closing in by ``PIN_CLOSING`` is replaced by a pin of that piece, chosen by the
        scenario's method. A minimal group's pin steers its estimate of the centre, which goes stale
        once it has no neighbour in the group, so a cut-off pin leads nobody; its old piece is then the
        stranded one that the operator leads back (:mod:`pinswarm.components.rejoin`)."""
        events: list[Event] = []
        for gid in sorted(self.groups):
            g = self.groups[gid]
            cut = pin_cut_off(state.q, g.members, g.pin, self.params.r, self.obstacles)
            if cut is None:
                g.cut_mark = None
                continue
            main, _ = cut
            gap = float(np.hypot(*(state.q[g.pin] - state.q[main].mean(axis=0))))
            if g.cut_mark is None or gap <= g.cut_mark[1] - PIN_CLOSING:
                g.cut_mark = (k, gap)
                continue
            if (k - g.cut_mark[0]) * self.dt < PIN_CUT_SECONDS:
                continue
            old = g.pin
            g.pin = self._choose_pin(main, graph)
            g.cut_mark = None
            events.append(
                Event(
                    k + 1,
                    "pin_change",
                    {
                        "group": g.gid,
                        "old": int(old),
                        "new": int(g.pin),
                        "reason": "cut off",
                        "gap": gap,
                        "method": self.pin_selection,
                    },
                )
            )
        return events

    def _stuck(self, k: int, g: _Group, state: WorldState) -> bool:
        """Safe model: the group's centre has moved less than ``STUCK_DISTANCE`` in ``STUCK_SECONDS``
        while it is not within the arrival radius of its goal (the anchor then restarts)."""
        centre = state.q[g.members].mean(axis=0)
        if g.anchor is None or np.hypot(*(centre - g.anchor[1])) >= STUCK_DISTANCE:
            g.anchor = (k, centre)
            return False
        if (k - g.anchor[0]) < self.stuck_ticks:
            return False
        g.anchor = (k, centre)
        at_goal = np.hypot(centre[0] - g.goal[0], centre[1] - g.goal[1]) <= arrival_radius(
            len(g.members), self.params.d
        )
        return not at_goal

    def _near_obstacle(self, state: WorldState) -> np.ndarray:
        """(N,) bool: an obstacle surface lies within the sensing range r of the agent."""
        if self.obstacles.n_circles + self.obstacles.n_walls == 0:
            return np.zeros(self.n, dtype=bool)
        return self.obstacles.clearance(state.q) < self.params.r

    def _consider_merges(self, k: int, state: WorldState, stretched: np.ndarray) -> list[Event]:
        """The safe model's merge rule (module docstring)."""
        events: list[Event] = []
        group = np.full(self.n, -1, dtype=np.int64)
        for g in self.groups.values():
            group[g.members] = g.gid
        e = state.edges
        touching = set()
        if len(e):
            a, b = group[e[:, 0]], group[e[:, 1]]
            cross = (a >= 0) & (b >= 0) & (a != b)
            touching = {(int(min(x, y)), int(max(x, y))) for x, y in zip(a[cross], b[cross], strict=True)}
        counts: dict[tuple[int, int], int] = {}
        for pair in sorted(touching):
            ga, gb = self.groups[pair[0]], self.groups[pair[1]]
            goal_gap = np.hypot(ga.goal[0] - gb.goal[0], ga.goal[1] - gb.goal[1])
            clear = not stretched[ga.members].any() and not stretched[gb.members].any()
            cooled = min(k - ga.last_split, k - gb.last_split) >= self.merge_cooldown
            if goal_gap <= MERGE_GOAL_TOLERANCE and clear and cooled and self._can_stop(state, ga, gb):
                counts[pair] = self._merge_count.get(pair, 0) + 1
        self._merge_count = counts
        merged: set[int] = set()
        for (a, b), c in sorted(counts.items()):
            if c < self.debounce or a in merged or b in merged:
                continue
            events.extend(self._merge(k, state, a, b, reason="met"))
            merged.update((a, b))
        return events

    def _can_stop(self, state: WorldState, ga: _Group, gb: _Group) -> bool:
        """The merged group of ``ga`` and ``gb`` can stop at ``ga``'s goal (module docstring)."""
        members = np.concatenate([ga.members, gb.members])
        centre = state.q[members].mean(axis=0)
        v = state.p[members].mean(axis=0)
        distance = float(np.hypot(centre[0] - ga.goal[0], centre[1] - ga.goal[1]))
        a = group_deceleration(len(members), self.params.u_max)
        return float(v[0] * v[0] + v[1] * v[1]) <= 2.0 * a * distance + MERGE_REST_SPEED**2

    def request_merge(self, a: int, b: int) -> None:
        """Queue an operator's request to merge groups ``a`` and ``b``; decided with the next tick."""
        self._pending_merges.append((int(a), int(b)))

    def _merge(self, k: int, state: WorldState, a: int, b: int, reason: str) -> list[Event]:
        """Merge groups ``a`` and ``b`` from tick k+1 (module docstring); a ``merge_refused`` event if
        either is gone or they are the same group."""
        if a == b or a not in self.groups or b not in self.groups:
            return [Event(k + 1, "merge_refused", {"group": a, "merged_group": b, "reason": reason})]
        keep, gone = (self.groups[a], self.groups[b]) if a < b else (self.groups[b], self.groups[a])
        members = np.sort(np.concatenate([keep.members, gone.members]))
        if len(self.broken):
            inside = np.zeros(self.n, dtype=bool)
            inside[members] = True
            self.broken = self.broken[~(inside[self.broken[:, 0]] & inside[self.broken[:, 1]])]
        old_pin = keep.pin
        keep.members = members
        keep.fire_count = 0
        keep.pin = self._choose_pin(members, self._graph(state))
        del self.groups[gone.gid]
        self._merge_count = {p: c for p, c in self._merge_count.items() if gone.gid not in p}
        return [
            Event(
                k + 1,
                "merge",
                {
                    "group": keep.gid,
                    "merged_group": gone.gid,
                    "members": members.tolist(),
                    "operator": keep.operator,
                    "freed_operator": gone.operator,
                    "reason": reason,
                },
            ),
            Event(
                k + 1,
                "pin_change",
                {
                    "group": keep.gid,
                    "old": int(old_pin),
                    "new": int(keep.pin),
                    "reason": "merge",
                    "method": self.pin_selection,
                },
            ),
        ]

    def _consider_splits(
        self, k: int, state: WorldState, graph: np.ndarray, metric: np.ndarray, near: np.ndarray | None
    ) -> list[Event]:
        events: list[Event] = []
        thr = self.params.connectivity_threshold
        for gid in sorted(self.groups):
            g = self.groups[gid]
            if is_minimal(len(g.members), self.nmin):
                g.fire_count = 0
                continue
            m = metric[g.members]
            stretched = ~np.isnan(m) & (m >= thr)
            if near is not None:  # safe model: splits serve avoidance, and wait for the start to settle
                stretched &= near[g.members] & (k >= self.settle_ticks)
            fire = bool(np.any(stretched))
            g.fire_count = g.fire_count + 1 if fire else 0
            stuck = near is not None and self._stuck(k, g, state) and bool(near[g.members].any())
            if (g.fire_count < self.debounce and not stuck) or k - g.last_attempt < self.debounce:
                continue
            reason = "stretched" if g.fire_count >= self.debounce else "stuck"
            op = self._free_operator()
            if op is None:
                continue
            g.last_attempt = k
            in_group = np.zeros(self.n, dtype=bool)
            in_group[g.members] = True
            g_edges = graph[in_group[graph[:, 0]] & in_group[graph[:, 1]]] if len(graph) else graph
            split = find_split(g.members, g_edges, state.q, self.nmin, self.params)
            if split is None:
                continue
            part_a, part_b = np.asarray(split.part_a), np.asarray(split.part_b)
            keep, other = (part_a, part_b) if g.pin in part_a else (part_b, part_a)
            if (
                g.pin not in keep
            ):  # the pin failed earlier and left no trace: keep the part with the lowest id
                keep, other = (part_a, part_b) if part_a.min() < part_b.min() else (part_b, part_a)
            crossing = np.asarray(split.crossing, dtype=np.int64).reshape(-1, 2)
            self.broken = np.unique(np.vstack([self.broken, crossing]), axis=0)
            graph = remove_edges(graph, crossing)
            old_pin = g.pin
            g.members = np.sort(keep)
            g.pin = self._choose_pin(g.members, graph)
            g.fire_count = 0
            g.last_split = k
            new_gid = self.next_gid
            self.next_gid += 1
            new = _Group(gid=new_gid, members=np.sort(other), pin=-1, operator=op, goal=g.goal)
            new.pin = self._choose_pin(new.members, graph)
            new.last_attempt = k
            new.last_split = k
            self.groups[new_gid] = new
            events.append(
                Event(
                    k + 1,
                    "split",
                    {
                        "group": gid,
                        "new_group": new_gid,
                        "members": g.members.tolist(),
                        "new_members": new.members.tolist(),
                        "broken_edges": crossing.tolist(),
                        "cut_weight": float(split.weight),
                        "trigger_metric": float(np.nanmax(m)) if np.any(~np.isnan(m)) else None,
                        "reason": reason,
                        "operator": g.operator,
                        "new_operator": op,
                    },
                )
            )
            events.append(
                Event(
                    k + 1,
                    "pin_change",
                    {
                        "group": gid,
                        "old": int(old_pin),
                        "new": int(g.pin),
                        "reason": "split",
                        "method": self.pin_selection,
                    },
                )
            )
            events.append(
                Event(
                    k + 1,
                    "pin_change",
                    {
                        "group": new_gid,
                        "old": -1,
                        "new": int(new.pin),
                        "reason": "split",
                        "method": self.pin_selection,
                    },
                )
            )
        return events

    def _labels(self, graph: np.ndarray, live: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Components of the live graph, and of its intra-group part (both cached: the graph of a
        flock changes far less often than every tick)."""
        group = np.full(self.n, -1, dtype=np.int64)
        for g in self.groups.values():
            group[g.members] = g.gid
        key = (graph.tobytes(), live.tobytes(), group.tobytes())
        if self._labels_cache is not None and self._labels_cache[0] == key:
            return self._labels_cache[1]
        labels = components(self.n, graph, live)
        if len(graph):
            same = group[graph[:, 0]] == group[graph[:, 1]]
            intra = labels if same.all() else components(self.n, graph[same], live)
        else:
            intra = np.arange(self.n)
        self._labels_cache = (key, (labels, intra))
        return labels, intra

    def _stranded_and_fragments(self, k: int, graph: np.ndarray, events: list[Event]) -> np.ndarray:
        live = np.flatnonzero(~self.failed)
        labels, intra = self._labels(graph, live)
        pinned_label = np.zeros(self.n + 1, dtype=bool)
        pinned_label[[int(labels[g.pin]) for g in self.groups.values() if g.pin >= 0]] = True
        stranded = np.zeros(self.n, dtype=bool)
        stranded[live] = ~pinned_label[labels[live]]
        # A group whose own induced graph falls apart is fragmented (not by a split).
        for g in self.groups.values():
            parts = intra[g.members]
            frag = bool(len(parts)) and bool((parts != parts[0]).any())
            if frag != g.fragmented:
                g.fragmented = frag
                events.append(Event(k, "fragmented" if frag else "reconnected", {"group": g.gid}))
        return stranded
