"""World: double-integrator physics (eq 1), integration and sensing.

Integrator: semi-implicit (symplectic) Euler, ``p[k+1] = p[k] + u[k] dt`` then ``q[k+1] = q[k] + p[k+1] dt``.
A failed agent stops actuating and stands still (``p = 0``) where it failed; it is removed from sensing,
so it leaves the network.
"""

from __future__ import annotations

import numpy as np

from pinswarm.components.messages import SenseFrame, WorldState
from pinswarm.geometry import ObstacleSet, sight_blocked
from pinswarm.kernels import f64, i64, lib, u8
from pinswarm.model import beta_agents_for_params
from pinswarm.network import block_proximity_edges, proximity_edges
from pinswarm.params import Params


class World:
    """Owns q, p for all agents. ``state()`` publishes tick k; ``step(u)`` integrates to k+1."""

    def __init__(
        self,
        q0: np.ndarray,
        p0: np.ndarray,
        obstacles: ObstacleSet,
        params: Params,
        dt: float,
        faults: tuple[tuple[int, int], ...] = (),
        block: int | None = None,
    ):
        """``block``: the agents form independent swarms of ``block`` (the batched engine) that never
        sense each other; by default they are one swarm."""
        self.block = block
        self.q = np.array(q0, dtype=float).reshape(-1, 2).copy()
        self.p = np.array(p0, dtype=float).reshape(-1, 2).copy()
        self.n = len(self.q)
        self.obstacles = obstacles
        self.params = params
        self.dt = float(dt)
        self.tick = 0
        self.failed = np.zeros(self.n, dtype=bool)
        self._fault_schedule: dict[int, list[int]] = {}
        for agent, tick in faults:
            self._fault_schedule.setdefault(int(tick), []).append(int(agent))
        self._apply_faults()
        self._state = self._make_state()

    def fail(self, agent: int) -> None:
        """Mark ``agent`` failed from the current tick on (an injected fault)."""
        self.failed[agent] = True
        self.p[agent] = 0.0

    def _apply_faults(self) -> list[int]:
        newly = [a for a in self._fault_schedule.get(self.tick, []) if not self.failed[a]]
        for a in newly:
            self.fail(a)
        return newly

    def _make_state(self) -> WorldState:
        active = ~self.failed
        if self.block is None:
            edges = proximity_edges(self.q, self.params.r, active)
        else:
            edges = block_proximity_edges(self.q, self.params.r, self.block, active)
        return WorldState(
            tick=self.tick, q=self.q.copy(), p=self.p.copy(), failed=self.failed.copy(), edges=edges
        )

    def state(self) -> WorldState:
        return self._state

    def refresh(self) -> WorldState:
        """Recompute the published state after an out-of-band change (a fault injected at this tick)."""
        self._state = self._make_state()
        return self._state

    def step(self, u: np.ndarray) -> WorldState:
        """Integrate u[k] from tick k to k+1 (semi-implicit Euler) and publish the state of k+1."""
        u = np.where(self.failed[:, None], 0.0, np.asarray(u, dtype=float))
        self.p = self.p + u * self.dt
        self.p[self.failed] = 0.0
        self.q = self.q + self.p * self.dt
        self.tick += 1
        self._apply_faults()
        self._state = self._make_state()
        return self._state


def sense(
    state: WorldState,
    ids: np.ndarray,
    obstacles: ObstacleSet | tuple[ObstacleSet, ...],
    params: Params,
    swarm: int | None = None,
) -> SenseFrame:
    """The sense frame of the shard ``ids`` (sorted global ids) at ``state.tick``.

    Neighbours are the active agents within r (strict); β-agents are the obstacle projections within r'.
    Under the safe model the frame also holds the static hazards within r (obstacles and failed agents,
    for :mod:`pinswarm.model.safety`) and which neighbours are in sight (``nbr_visible``: no wall or
    circle on the line between the pair). ``obstacles`` may also be one obstacle set per swarm of the
    batched engine (``ids`` is then every agent, in swarms of ``len(ids) // len(obstacles)``); each
    swarm's β-agents are then exactly the ones it would sense alone. ``swarm``: the agents form
    independent swarms of this size (the batched engine; default: one swarm, or one per obstacle set).
    """
    ids = np.asarray(ids, dtype=np.int64)
    n_total = len(state.q)
    row_of = np.full(n_total, -1, dtype=np.int64)
    row_of[ids] = np.arange(len(ids))
    owner, dst, nbr_dq, nbr_dp = _neighbours(state, row_of)
    q_own = state.q[ids]
    p_own = state.p[ids]
    active_rows = ~state.failed[ids]
    if isinstance(obstacles, ObstacleSet):
        obstacles = (obstacles,)
    block = max(1, len(ids) // len(obstacles))
    starts = range(0, len(ids), block)
    spans = [(s, s + block, obs) for s, obs in zip(starts, obstacles, strict=True)]
    parts = [_beta_part(q_own[a:b], p_own[a:b], active_rows[a:b], obs, params) for a, b, obs in spans]
    b_owner, b_dq, b_dp, b_inside = _stack_parts(parts, starts)
    statics = {}
    if params.safe:
        statics["nbr_visible"] = _visible(state.q, ids[owner], dst, owner, spans)
        failed_ids = np.flatnonzero(state.failed)
        swarm = swarm or n_total // len(obstacles)  # agents of one swarm (the batched engine's block)
        parts = [
            _static_part(q_own[a:b], ids[a:b], active_rows[a:b], obs, state.q, failed_ids, swarm, params)
            for a, b, obs in spans
        ]
        owner_s, dq_s, reach_s, dir_s = _stack_parts(parts, starts)
        statics |= {"static_owner": owner_s, "static_dq": dq_s, "static_reach": reach_s, "static_dir": dir_s}
    return SenseFrame(
        tick=state.tick,
        ids=ids,
        q=q_own,
        p=p_own,
        failed=state.failed[ids].copy(),
        nbr_owner=owner,
        nbr_id=dst,
        nbr_dq=nbr_dq,
        nbr_dp=nbr_dp,
        beta_owner=b_owner,
        beta_dq=b_dq,
        beta_dp=b_dp,
        beta_inside=b_inside,
        **statics,
    )


def _neighbours(state: WorldState, row_of: np.ndarray):
    """(owner row, neighbour id, q_j - q_i, p_j - p_i) of every edge that touches the shard, both
    directions (``pk_neighbours``). No sort is needed for determinism: for each owner i the pairs come
    as (j > i ascending) then (j < i ascending) whatever the shard, so per-owner sums (in row order) are
    identical in every wiring."""
    e = i64(state.edges).reshape(-1, 2)
    size = 2 * len(e)
    owner, nbr_id = np.empty(size, dtype=np.int64), np.empty(size, dtype=np.int64)
    dq, dp = np.empty((size, 2)), np.empty((size, 2))
    q, p = f64(state.q), f64(state.p)
    k = lib().neighbours(len(e), e, row_of, q, p, owner, nbr_id, dq, dp)
    return owner[:k], nbr_id[:k], dq[:k], dp[:k]


def _visible(q_all, src, dst, owner, spans) -> np.ndarray | None:
    """(E,) bool: no obstacle of the owner's swarm blocks the line of sight of the pair src-dst (safe
    model; docs/choices.md, "Navigation"). None when no obstacle could (every pair in sight)."""
    if not any(obs.n_walls + obs.n_circles for _, _, obs in spans) or len(src) == 0:
        return None
    visible = np.ones(len(src), dtype=bool)
    for a, b, obs in spans:
        if obs.n_walls + obs.n_circles == 0:
            continue
        rows = np.flatnonzero((owner >= a) & (owner < b)) if len(spans) > 1 else np.arange(len(src))
        visible[rows] = ~sight_blocked(q_all[src[rows]], q_all[dst[rows]], obs)
    return visible


def _stack_parts(parts, starts):
    """Concatenate per-swarm (owner row, ...) parts, shifting each owner by its swarm's first row."""
    if len(parts) == 1:
        return parts[0]
    owner = np.concatenate([part[0] + s for part, s in zip(parts, starts, strict=True)])
    return (owner, *(np.concatenate([part[i] for part in parts]) for i in range(1, len(parts[0]))))


def _static_part(q_own, ids, active_rows, obstacles: ObstacleSet, q_all, failed_ids, swarm: int, params):
    """The static hazards (owner row, point - q, reach, fallback n) the active agents sense within r
    (compiled: ``pk_static_hazards``).

    Circles by their centre (reach R + clearance), walls by their closest point (reach clearance),
    failed agents of the same swarm (reach d_safe); rows ordered by owner, then circles, walls, failed.
    The fallback n (used where the agent sits exactly on the point) points into the obstacle, opposite
    to the β-agents' outward default, and along -x for a failed agent.
    """
    n = len(q_own)
    nf = len(failed_ids)
    size = n * (obstacles.n_circles + obstacles.n_walls + nf)
    owner, reach = np.empty(size, dtype=np.int64), np.empty(size)
    dq, direction = np.empty((size, 2)), np.empty((size, 2))
    failed_q = f64(q_all[failed_ids]) if nf else np.zeros((0, 2))
    count = lib().static_hazards(
        n, q_own, i64(ids), u8(active_rows),
        obstacles.n_circles, obstacles.circle_centers, obstacles.circle_radii,
        obstacles.n_walls, obstacles.wall_starts, obstacles.wall_ends,
        nf, failed_q, i64(failed_ids), int(swarm),
        float(params.r), float(params.clearance), float(params.d_safe),
        owner, dq, reach, direction,
    )  # fmt: skip
    return owner[:count], dq[:count], reach[:count], direction[:count]


def _beta_part(q_own, p_own, active_rows, obstacles: ObstacleSet, params: Params):
    """(owner row, q̂ - q, p̂ - p, inside) of the β-agents the active agents sense within r'."""
    ba = beta_agents_for_params(q_own, p_own, obstacles, params, active=active_rows)
    owner = ba.agent
    return owner, ba.q_hat - q_own[owner], ba.p_hat - p_own[owner], ba.inside
