"""AgentController: the control law of eq 17, vectorised over a shard of agents (one agent or all of them).

u_i = u_i^α + u_i^β + u_i^γ + u_i^c  (eq 17), with

* u^α over the α-neighbours: sensed within r, minus the edges broken by splits (eq 3, 6, 7, 10);
* u^β over the β-agents within r' (eq 3, 8, 10);
* u^γ only for the pin (g_i = 1; every agent when ``informed``), eq 16 (or eq 3 by ``Params.gamma_form``);
  in a minimal group it steers the pin's own virtual-node estimate (eq 16, first case). Under the safe
  model every member of a minimal group steers its own estimate so, by the reference its pin relays
  through the tables (:mod:`pinswarm.components.state_table`): one agent's bounded input moves the
  group's centre by at most u_max / N_s, and not at all once its neighbours pack against it;
* u^c for every member of a minimal group, towards its own virtual-node estimate (eq 15). Under the
  safe model a member whose straight line to its estimate crosses a wall or a circle keeps only eq 15's
  velocity part: the position part would press it into the obstacle (or a slot beside it), where the
  operator leads it back instead (:mod:`pinswarm.components.rejoin`), as the α attraction is dropped
  across an obstacle (``nbr_visible``).

A member its operator leads back to its group (``Reference.rejoin``, safe model:
:mod:`pinswarm.components.rejoin`) gets eq 16's plain form towards its rejoin waypoint in place of
u^c, whose straight pull at the group's centre would hold it against the wall it is caught behind.

Under ``Params.model == "safe"`` (the default; docs/choices.md) two departures from the paper: a pair
whose edge a split broke keeps the repulsive part of its α gradient term
(:func:`pinswarm.model.alpha_repulsion_pairs`), and the eq 17 sum is only the *nominal* input, which
:mod:`pinswarm.model.safety` filters into the input applied (recorded as ``u``, the nominal as
``u_nominal``). ``"paper"`` is the literal model: u is eq 17.

The controller is a deterministic ``step`` over tick-stamped inputs and does no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pinswarm.components.messages import Assignment, Command, Reference, SenseFrame, TableBatch, WorldState
from pinswarm.components.state_table import StateTables
from pinswarm.components.terms import extra_input
from pinswarm.geometry import ObstacleSet, sight_blocked
from pinswarm.kernels import ALPHA, BETA
from pinswarm.model import cohesion_term, gamma_term, gamma_term_minimal, pair_sum
from pinswarm.model.safety import (
    BUFFER,
    FilterResult,
    SafetyRows,
    filter_inputs,
    shard_rows,
    speed_limit,
)
from pinswarm.params import Params


@dataclass(frozen=True)
class ControlTerms:
    """Eq 17's terms for a shard, each (n, 2)."""

    alpha: np.ndarray
    beta: np.ndarray
    gamma: np.ndarray
    cohesion: np.ndarray

    @property
    def total(self) -> np.ndarray:
        return self.alpha + self.beta + self.gamma + self.cohesion


def alpha_neighbour_mask(sense: SenseFrame, assignment: Assignment, n_total: int) -> np.ndarray:
    """True for the sensed pairs that are α-edges: not broken by a split, and (safe model) in sight."""
    visible = sense.nbr_visible
    if len(assignment.broken_keys) == 0 or len(sense.nbr_id) == 0:
        return np.ones(len(sense.nbr_id), dtype=bool) if visible is None else visible.copy()
    i = sense.ids[sense.nbr_owner]
    j = sense.nbr_id
    keys = np.minimum(i, j).astype(np.int64) * n_total + np.maximum(i, j)
    mask = ~np.isin(keys, assignment.broken_keys)
    return mask if visible is None else mask & visible


def cohesion_blocked(q, q_vn, obstacles, swarms: np.ndarray | None = None) -> np.ndarray:
    """(R,) bool: the straight line from each member ``q`` to its own virtual-node estimate ``q_vn``
    crosses a wall or a circle. ``obstacles`` is one set, or one per swarm (the batched engine) with
    ``swarms`` (R,) each row's swarm."""
    if isinstance(obstacles, ObstacleSet):
        return sight_blocked(q, q_vn, obstacles)
    out = np.zeros(len(q), dtype=bool)
    for swarm in np.unique(swarms).tolist():
        rows = swarms == swarm
        out[rows] = sight_blocked(q[rows], q_vn[rows], obstacles[swarm])
    return out


def compute_terms(
    sense: SenseFrame,
    assignment: Assignment,
    refs_q: np.ndarray,
    refs_p: np.ndarray,
    gains: np.ndarray,
    q_vn: np.ndarray,
    p_vn: np.ndarray,
    params: Params,
    n_total: int,
    rejoin: np.ndarray | None = None,
    obstacles=None,
    swarms: np.ndarray | None = None,
) -> ControlTerms:
    """Eq 17 for the shard. ``gains`` is g_i (0/1: the pins, and under the safe model every member of
    a minimal group that knows its group's reference); ``q_vn``/``p_vn`` are NaN outside minimal groups;
    ``rejoin`` (n,) bool marks members led back to their group (module docstring). ``obstacles`` (the
    map, or one per swarm with ``swarms`` (n,) each row's swarm) serves the safe model's cohesion
    sight rule; without it eq 15 is applied whole."""
    n = len(sense.ids)
    mask = alpha_neighbour_mask(sense, assignment, n_total)
    repulse = params.safe and not mask.all()  # the safe model keeps the broken pairs' repulsion
    u_alpha = pair_sum(ALPHA, sense.nbr_dq, sense.nbr_dp, sense.nbr_owner, n, params, mask, repulse)
    u_beta = pair_sum(BETA, sense.beta_dq, sense.beta_dp, sense.beta_owner, n, params)
    minimal = assignment.minimal[sense.ids]
    rejoin = np.zeros(n, dtype=bool) if rejoin is None else rejoin
    u_gamma = np.zeros((n, 2))
    pinned = gains > 0
    plain = pinned & (~minimal | rejoin)
    if plain.any():
        u_gamma[plain] = gamma_term(sense.q[plain], sense.p[plain], refs_q[plain], refs_p[plain], params)
    mini_pin = pinned & minimal & ~rejoin
    if mini_pin.any():
        u_gamma[mini_pin] = gamma_term_minimal(
            q_vn[mini_pin], p_vn[mini_pin], refs_q[mini_pin], refs_p[mini_pin], params
        )
    u_coh = np.zeros((n, 2))
    cohesive = minimal & ~rejoin
    if cohesive.any():
        u_coh[cohesive] = cohesion_term(
            sense.q[cohesive], sense.p[cohesive], q_vn[cohesive], p_vn[cohesive], params
        )
        if params.safe and obstacles is not None:
            rows = np.flatnonzero(cohesive)
            where = None if swarms is None else swarms[rows]
            behind = rows[cohesion_blocked(sense.q[rows], q_vn[rows], obstacles, where)]
            u_coh[behind] = params.c2_vn * (p_vn[behind] - sense.p[behind])
    failed = sense.failed
    if failed.any():
        for arr in (u_alpha, u_beta, u_gamma, u_coh):
            arr[failed] = 0.0
    return ControlTerms(alpha=u_alpha, beta=u_beta, gamma=u_gamma, cohesion=u_coh)


def safety_rows(sense: SenseFrame, params: Params, dt: float) -> SafetyRows:
    """The safety filter's rows for the shard (:mod:`pinswarm.model.safety`): every sensed neighbour,
    whatever its group (half the pair's barrier each), the static hazards (the whole barrier), then the
    speed bound under which the barrier holds from first sensing."""
    live = ~sense.failed
    keep = None if live.all() else np.flatnonzero(live[sense.nbr_owner])
    owner, nbr_id, dq, dp = (
        (a if keep is None else a[keep]) for a in (sense.nbr_owner, sense.nbr_id, sense.nbr_dq, sense.nbr_dp)
    )
    v_max = speed_limit(params.a_brake, params.r, params.d_safe + BUFFER, params.clearance + BUFFER, dt)
    pairs = (owner, nbr_id, dq, dp, sense.ids)  # a coincident pair: opposite unit vectors, by id order
    statics = (
        sense.static_owner,
        sense.static_dq,
        -sense.p[sense.static_owner],
        sense.static_reach + BUFFER,
        sense.static_dir,
    )
    return shard_rows(
        pairs, statics, sense.p, d_safe=params.d_safe + BUFFER, a_brake=params.a_brake, v_max=v_max,
        u_max=params.u_max, dt=dt,
    )  # fmt: skip


def safety_filter(sense: SenseFrame, u_nominal: np.ndarray, params: Params, dt: float) -> FilterResult:
    """The input applied under the safe model: u_nominal (eq 17) through the per-agent QP."""
    return filter_inputs(u_nominal, safety_rows(sense, params, dt), params.u_max, active=~sense.failed)


class AgentController:
    """Controllers of the agents ``ids``; ``step`` computes u[k] and the table messages sent at k."""

    def __init__(
        self,
        ids,
        n_total: int,
        params: Params,
        delay_ticks: int,
        informed: bool = False,
        block: int | None = None,
        dt: float | None = None,
        terms: tuple[str, ...] = (),
    ):
        """``block``: agents come in independent swarms of ``block`` (the batched engine; default one).
        ``dt``: the world's step, which the safety filter needs (required under the safe model).
        ``terms``: registered controller terms added to eq 17 (:mod:`pinswarm.components.terms`)."""
        if params.safe and dt is None:
            raise ValueError("the safe model's filter needs the world's dt")
        self.dt = None if dt is None else float(dt)
        self.ids = np.asarray(sorted(int(i) for i in ids), dtype=np.int64)
        self.n_total = int(n_total)
        self.params = params
        self.delay_ticks = int(delay_ticks)
        self.informed = bool(informed)
        self.block = int(block or n_total)
        self.terms = tuple(terms)
        self.tables = StateTables(self.n_total, self.block)
        self.last_terms: ControlTerms | None = None

    def relay_links(self, sense: SenseFrame, assignment: Assignment) -> tuple[np.ndarray, np.ndarray]:
        """The links (own relaying agent i, neighbour j) along which tables travel (docs/model.md §3).

        i sends its table to j at k and receives j's table sent at k (both merged at k + c): j is an
        α-neighbour of i (not broken by a split) in the same minimal group. Grouped by i, ascending.
        """
        mask = alpha_neighbour_mask(sense, assignment, self.n_total)
        owner_ids = self.ids[sense.nbr_owner]
        relaying = assignment.minimal[self.ids] & ~sense.failed
        sel = (
            mask
            & relaying[sense.nbr_owner]
            & assignment.minimal[sense.nbr_id]
            & (assignment.group[sense.nbr_id] == assignment.group[owner_ids])
        )
        order = np.argsort(sense.nbr_owner[sel], kind="stable")
        return owner_ids[sel][order], sense.nbr_id[sel][order]

    def _references(
        self, sense: SenseFrame, assignment: Assignment, references: dict[int, Reference], q_vn: np.ndarray
    ):
        """g_i, the navigation reference (q_goal, p_goal of eq 16) of every shard agent, and the rows
        led back to their group (``Reference.rejoin``)."""
        n = len(self.ids)
        gains = np.zeros(n)
        refs_q = np.full((n, 2), np.nan)
        refs_p = np.zeros((n, 2))
        rejoin = np.zeros(n, dtype=bool)
        groups = assignment.group[self.ids]
        candidates = (groups >= 0) & ~sense.failed
        if not self.informed:
            candidates &= assignment.pin[self.ids]
        for r in np.flatnonzero(candidates):
            ref = references.get(int(groups[r]))
            if ref is None or ref.status in ("idle", "no_path"):
                if self.params.safe and ref is not None:
                    # Safe model: a pin without a route holds its group where it is (brakes) instead
                    # of letting it drift on at its last velocity (a minimal group: its virtual node).
                    gains[r] = 1.0
                    refs_q[r] = q_vn[r] if np.isfinite(q_vn[r]).all() else sense.q[r]
                continue
            gains[r] = 1.0
            refs_q[r] = ref.q_ref
            refs_p[r] = ref.p_ref
        for gid in sorted(references):
            ref = references[gid]
            for agent, x, y in ref.rejoin if ref is not None else ():
                r = int(np.searchsorted(self.ids, agent))
                if r < n and self.ids[r] == agent and assignment.group[agent] == gid and not sense.failed[r]:
                    gains[r] = 1.0
                    refs_q[r] = (x, y)
                    refs_p[r] = 0.0
                    rejoin[r] = True
        return gains, refs_q, refs_p, rejoin

    def _relayed_references(self, k, sense, assignment, references, gains, refs_q, refs_p, rejoin, q_vn):
        """Safe model: the members of minimal groups take their group's reference as their pin relays it
        (:mod:`pinswarm.components.state_table`), in place in ``gains``, ``refs_q``, ``refs_p``.

        With c > 0 the pins write theirs into the tables and the others read the freshest they hold
        (``h * c`` ticks old); with c = 0 there is no delay and every member reads it as its pin does.
        """
        group = assignment.group
        minimal = assignment.minimal[self.ids] & ~sense.failed & ~rejoin
        pins = np.flatnonzero(minimal & (gains > 0))
        members = np.flatnonzero(minimal & (gains == 0))
        if self.delay_ticks > 0:
            if len(pins):
                both = np.concatenate([refs_q[pins], refs_p[pins]], axis=1)
                self.tables.write_references(self.ids[pins], k, group, both)
            relayed = self.tables.references_of(self.ids[members], group)
        else:
            relayed = np.full((len(members), 4), np.nan)
            for i, r in enumerate(members):
                ref = references.get(int(group[self.ids[r]]))
                if ref is None:
                    continue
                if ref.status in ("idle", "no_path"):
                    relayed[i] = (*q_vn[r], 0.0, 0.0)  # the pin's hold: the exact centre, as the pin's own
                else:
                    relayed[i] = (*ref.q_ref, *ref.p_ref)
        known = np.isfinite(relayed).all(axis=1)
        rows = members[known]
        gains[rows] = 1.0
        refs_q[rows] = relayed[known, :2]
        refs_p[rows] = relayed[known, 2:]

    def step(
        self,
        sense: SenseFrame,
        assignment: Assignment,
        references: dict[int, Reference],
        inbox: list[TableBatch],
        exact_state: WorldState | None = None,
        obstacles=None,
    ) -> tuple[Command, list[TableBatch]]:
        """Tick k = ``sense.tick``: merge tables sent at k - c, compute eq 17, send tables for k + c.

        ``references`` maps group id -> operator reference in force at k. ``exact_state`` is used only
        when c = 0 (no delay: eq 13's exact centroid). ``obstacles``: the map the frame was sensed in
        (one set, or one per swarm of ``block`` agents), for the cohesion sight rule (module docstring).
        """
        k = sense.tick
        n = len(self.ids)
        group = assignment.group
        minimal_rows = assignment.minimal[self.ids] & ~sense.failed
        # Agents that stopped relaying forget their tables.
        self.tables.drop_except(assignment.minimal)
        q_vn = np.full((n, 2), np.nan)
        p_vn = np.full((n, 2), np.nan)
        if self.delay_ticks > 0 and inbox:
            relaying = np.zeros(self.n_total, dtype=bool)
            relaying[self.ids[minimal_rows]] = True
            self.tables.merge_all(inbox, relaying, group=group)
        relay_rows = np.flatnonzero(minimal_rows)
        if len(relay_rows):
            agents = self.ids[relay_rows]
            # member_mask[r, j]: agent j of the swarm of agents[r] is in its group.
            swarm_groups = group.reshape(-1, self.block)[agents // self.block]
            member_mask = swarm_groups == group[agents][:, None]
            if self.delay_ticks > 0:
                q_vn[relay_rows], p_vn[relay_rows] = self.tables.relay(
                    agents, k, sense.q[relay_rows], sense.p[relay_rows], member_mask
                )
            else:
                assert exact_state is not None, "c = 0 needs the exact state (eq 13)"
                for i, r in enumerate(relay_rows):
                    members = np.flatnonzero(member_mask[i]) + agents[i] // self.block * self.block
                    q_vn[r] = exact_state.q[members].sum(axis=0) / len(members)
                    p_vn[r] = exact_state.p[members].sum(axis=0) / len(members)
        gains, refs_q, refs_p, rejoin = self._references(sense, assignment, references, q_vn)
        from_operator = gains > 0
        if self.params.safe and not self.informed and len(relay_rows):
            self._relayed_references(k, sense, assignment, references, gains, refs_q, refs_p, rejoin, q_vn)
        swarms = None if isinstance(obstacles, ObstacleSet) or obstacles is None else self.ids // self.block
        terms = compute_terms(
            sense,
            assignment,
            refs_q,
            refs_p,
            gains,
            q_vn,
            p_vn,
            self.params,
            self.n_total,
            rejoin,
            obstacles,
            swarms,
        )
        self.last_terms = terms
        u_nominal = terms.total
        extra = extra_input(self.terms, sense, assignment, self.params)
        if extra is not None:
            u_nominal = u_nominal + extra
        if self.params.safe:
            filtered = safety_filter(sense, u_nominal, self.params, self.dt)
            u, safety = filtered.u, filtered.mode
        else:
            u, safety = u_nominal, np.zeros(n, dtype=np.int8)
        outbox: list[TableBatch] = []
        if self.delay_ticks > 0 and len(relay_rows):
            outbox = [self.tables.batch(k, *self.relay_links(sense, assignment))]
        cmd = Command(
            tick=k,
            ids=self.ids,
            u=u,
            q_ref=np.where(from_operator[:, None], refs_q, np.nan),
            q_vn=q_vn,
            p_vn=p_vn,
            u_nominal=u_nominal,
            safety=safety,
        )
        return cmd, outbox
