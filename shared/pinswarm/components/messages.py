"""Messages exchanged by the components, each stamped with the tick it belongs to.

Fixed latencies (identical in every wiring; docs/model.md §2):

* ``WorldState`` for tick k is published after integrating ``u[k-1]``.
* ``Assignment`` decided by the monitor at tick k applies at tick k+1 (``tick`` = k+1).
* ``Reference`` computed by an operator at tick k applies at tick k+1.
* ``TableBatch`` (the tables agents send at tick k) is merged by its recipients at tick k + c, c = Δt/dt.
* ``Command`` (u for a shard) computed at tick k is integrated by the world from k to k+1.

The dataclasses hold numpy arrays; ``pinswarm.protocol`` turns them into versioned payloads.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def _no_rows(*shape: int, dtype=float):
    return lambda: np.zeros((0, *shape), dtype=dtype)


@dataclass(frozen=True)
class WorldState:
    """Physical state at ``tick`` and what the sensors see (proximity within r, active agents only)."""

    tick: int
    q: np.ndarray  # (N, 2)
    p: np.ndarray  # (N, 2)
    failed: np.ndarray  # (N,) bool
    edges: np.ndarray  # (E, 2) proximity pairs i<j with |q_i - q_j| < r among active agents


@dataclass(frozen=True)
class SenseFrame:
    """What the agents of one shard sense at ``tick`` (docs/model.md §1: agents get only their sensors' data).

    Pair arrays are indexed by ``owner``, a row index into ``ids``.
    """

    tick: int
    ids: np.ndarray  # (n,) global agent ids of the shard
    q: np.ndarray  # (n, 2) own positions
    p: np.ndarray  # (n, 2) own velocities
    failed: np.ndarray  # (n,) bool
    nbr_owner: np.ndarray  # (E,) int
    nbr_id: np.ndarray  # (E,) int, global id of the sensed neighbour
    nbr_dq: np.ndarray  # (E, 2) q_j - q_i
    nbr_dp: np.ndarray  # (E, 2) p_j - p_i
    beta_owner: np.ndarray  # (K,) int
    beta_dq: np.ndarray  # (K, 2) q_hat - q_i
    beta_dp: np.ndarray  # (K, 2) p_hat - p_i
    beta_inside: np.ndarray  # (K,) bool
    # Safe model: False for a sensed pair whose line of sight an obstacle blocks (no α attraction, no
    # table relay; the pair keeps its repulsion and its safety row). None: every pair is in sight.
    nbr_visible: np.ndarray | None = None  # (E,) bool
    # Static hazards for the safety filter (pinswarm.model.safety), sensed within r: obstacles (a circle
    # by its centre, a wall by its closest point) and failed agents. Empty under the paper model.
    static_owner: np.ndarray = field(default_factory=_no_rows(dtype=np.int64))  # (S,) int
    static_dq: np.ndarray = field(default_factory=_no_rows(2))  # (S, 2) hazard point - q_i
    static_reach: np.ndarray = field(default_factory=_no_rows())  # (S,) distance to keep from the point
    static_dir: np.ndarray = field(default_factory=_no_rows(2))  # (S, 2) unit n to use where dq = 0


@dataclass(frozen=True)
class GroupInfo:
    """One group of the logical network."""

    gid: int
    members: tuple[int, ...]
    pin: int  # -1 when the group has no live pin
    minimal: bool
    operator: int
    goal: tuple[float, float]


@dataclass(frozen=True)
class Assignment:
    """The monitor's decision, in force from ``tick`` on.

    ``group[i]`` is the group id of agent i (-1 failed), ``pin`` / ``minimal`` per agent, ``broken`` the
    edges removed by splits (kept broken for the rest of the run), ``groups`` per group details.
    """

    tick: int
    group: np.ndarray  # (N,) int
    pin: np.ndarray  # (N,) bool
    minimal: np.ndarray  # (N,) bool
    broken: np.ndarray  # (B, 2) int
    groups: tuple[GroupInfo, ...]
    broken_keys: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        n = len(self.group)
        keys = (
            np.sort(self.broken[:, 0].astype(np.int64) * n + self.broken[:, 1])
            if len(self.broken)
            else (np.zeros(0, dtype=np.int64))
        )
        object.__setattr__(self, "broken_keys", keys)

    def group_by_id(self, gid: int) -> GroupInfo | None:
        for g in self.groups:
            if g.gid == gid:
                return g
        return None


@dataclass(frozen=True)
class Reference:
    """An operator's navigation reference for its group, in force from ``tick`` on (eq 16: q_goal, p_goal).

    ``status`` is "ok", "arrived", "no_path", "idle" or "external" (an external operator holds the group).
    ``rejoin`` (safe model) lists ``(agent, x, y)``: members cut off from the rest of the group and the
    waypoint of the route that leads them back (:mod:`pinswarm.components.rejoin`).
    """

    tick: int
    operator: int
    gid: int
    q_ref: tuple[float, float]
    p_ref: tuple[float, float]
    waypoint_index: int
    status: str
    rejoin: tuple[tuple[int, float, float], ...] = ()


@dataclass(frozen=True, eq=False)
class TableBatch:
    """Freshest-state tables (docs/model.md §3) sent at ``sent_tick`` by the agents ``senders``, in flat
    arrays.

    Sender ``senders[m]`` sends the entries ``e`` in ``[entry_start[m], entry_start[m + 1])`` (agent
    ``ids[e]`` with the tick ``stamps[e]`` of the state ``q[e]``, ``p[e]``) to the agents
    ``recipients[recipient_start[m]:recipient_start[m + 1]]``. One batch carries every table a shard
    sends at a tick, so the merge and the wire handle a tick in a fixed number of array operations.

    Each sender also passes on the freshest navigation reference of its group it knows (safe model,
    minimal groups: the pin's q_goal, p_goal of eq 16 relayed to the members, docs/model.md §3):
    ``ref_group[m]`` (-1: none), the tick ``ref_stamp[m]`` the pin wrote it and ``ref[m]`` (q_goal,
    p_goal).
    """

    sent_tick: int
    senders: np.ndarray  # (M,) int
    recipient_start: np.ndarray  # (M + 1,) int, non-decreasing, from 0
    recipients: np.ndarray  # (R,) int
    entry_start: np.ndarray  # (M + 1,) int, non-decreasing, from 0
    ids: np.ndarray  # (E,) int
    stamps: np.ndarray  # (E,) int
    q: np.ndarray  # (E, 2)
    p: np.ndarray  # (E, 2)
    ref_group: np.ndarray = field(default_factory=_no_rows(dtype=np.int64))  # (M,) int
    ref_stamp: np.ndarray = field(default_factory=_no_rows(dtype=np.int64))  # (M,) int
    ref: np.ndarray = field(default_factory=_no_rows(4))  # (M, 4): q_goal, p_goal

    def __post_init__(self):
        m = len(self.senders)
        if len(self.ref_group) != m:  # a batch without relayed references: none known
            object.__setattr__(self, "ref_group", np.full(m, -1, dtype=np.int64))
            object.__setattr__(self, "ref_stamp", np.full(m, -1, dtype=np.int64))
            object.__setattr__(self, "ref", np.zeros((m, 4)))

    def __len__(self) -> int:
        return len(self.senders)


@dataclass(frozen=True)
class Command:
    """Control inputs of one shard for tick ``tick`` (applied from k to k+1), with the parts of eq 17."""

    tick: int
    ids: np.ndarray  # (n,)
    u: np.ndarray  # (n, 2)
    q_ref: np.ndarray  # (n, 2), NaN where g_i = 0
    q_vn: np.ndarray  # (n, 2), NaN outside minimal groups
    p_vn: np.ndarray  # (n, 2)
    u_nominal: np.ndarray | None = None  # (n, 2) eq 17 before the safety filter; None: equal to u
    safety: np.ndarray | None = None  # (n,) int8 filter mode (pinswarm.model.safety); None: all 0

    def nominal(self) -> np.ndarray:
        return self.u if self.u_nominal is None else self.u_nominal

    def safety_modes(self) -> np.ndarray:
        return np.zeros(len(self.ids), dtype=np.int8) if self.safety is None else self.safety


def merge_commands(commands, n: int, tick: int) -> Command:
    """One command over all ``n`` agents from shard commands (agents no command covers get u = 0)."""
    u = np.zeros((n, 2))
    u_nominal = np.zeros((n, 2))
    safety = np.zeros(n, dtype=np.int8)
    q_ref, q_vn, p_vn = (np.full((n, 2), np.nan) for _ in range(3))
    for cmd in commands:
        u[cmd.ids] = cmd.u
        u_nominal[cmd.ids] = cmd.nominal()
        safety[cmd.ids] = cmd.safety_modes()
        q_ref[cmd.ids] = cmd.q_ref
        q_vn[cmd.ids] = cmd.q_vn
        p_vn[cmd.ids] = cmd.p_vn
    return Command(tick, np.arange(n), u, q_ref, q_vn, p_vn, u_nominal, safety)


@dataclass(frozen=True)
class Event:
    """A logged event: splits, pin changes, plans, goals, faults."""

    tick: int
    kind: str
    data: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"tick": self.tick, "kind": self.kind, **self.data}
