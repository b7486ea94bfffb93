"""Freshest-state tables relayed between neighbours: eq 14's hop delays done as message passing (DESIGN §4).

Protocol, identical in every wiring (c = Δt/dt ticks, c >= 1):

* At tick k every agent i of a minimal group first merges the tables it received (sent at tick k - c),
  keeping for each agent j the entry with the larger stamp, then writes its own entry (k, q_i, p_i).
* Its virtual-node estimate (eq 14) is the mean of the entries it holds for the members of its group.
  Entries not yet received are left out of the mean (at worst the agent knows only itself).
* It then sends its table (entries of its group's members only) to its α-neighbours in the same group.

So j's state reaches i exactly ``h_ij * c`` ticks late along the shortest hop path.
Only members of minimal groups relay: eqs 13-15 are defined for minimal groups only.
With c = 0 there is no delay at all and the estimate is the exact centroid (eq 13); the caller supplies it.
"""

from __future__ import annotations

import numpy as np

from pinswarm.components.messages import TableMessage


class StateTables:
    """Tables of the agents of one shard, stored sparsely: one dense row over N only per relaying agent."""

    def __init__(self, n_total: int):
        self.n_total = n_total
        self._stamp: dict[int, np.ndarray] = {}
        self._q: dict[int, np.ndarray] = {}
        self._p: dict[int, np.ndarray] = {}

    def _row(self, agent: int):
        if agent not in self._stamp:
            self._stamp[agent] = np.full(self.n_total, -1, dtype=np.int64)
            self._q[agent] = np.zeros((self.n_total, 2))
            self._p[agent] = np.zeros((self.n_total, 2))
        return self._stamp[agent], self._q[agent], self._p[agent]

    def drop(self, agent: int) -> None:
        """Forget the table of an agent that stopped relaying."""
        self._stamp.pop(agent, None)
        self._q.pop(agent, None)
        self._p.pop(agent, None)

    def active_agents(self) -> list[int]:
        return sorted(self._stamp)

    def merge(self, agent: int, msg: TableMessage) -> None:
        """Keep, for each entry of ``msg``, the fresher of the held and the received state."""
        stamp, q, p = self._row(agent)
        if len(msg.ids) == 0:
            return
        fresher = msg.stamps > stamp[msg.ids]
        if fresher.any():
            idx = msg.ids[fresher]
            stamp[idx] = msg.stamps[fresher]
            q[idx] = msg.q[fresher]
            p[idx] = msg.p[fresher]

    def set_own(self, agent: int, tick: int, q_i: np.ndarray, p_i: np.ndarray) -> None:
        stamp, q, p = self._row(agent)
        stamp[agent] = tick
        q[agent] = q_i
        p[agent] = p_i

    def virtual_node(self, agent: int, members: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
        """Eq 14: mean (q, p) over the known entries of ``members``; returns (q_vn, p_vn, known count)."""
        stamp, q, p = self._row(agent)
        members = np.asarray(members, dtype=np.int64)
        known = members[stamp[members] >= 0]
        return q[known].mean(axis=0), p[known].mean(axis=0), len(known)

    def message(
        self, agent: int, tick: int, members: np.ndarray, recipients: tuple[int, ...]
    ) -> TableMessage:
        stamp, q, p = self._row(agent)
        members = np.asarray(members, dtype=np.int64)
        known = members[stamp[members] >= 0]
        return TableMessage(
            sent_tick=tick,
            sender=agent,
            recipients=recipients,
            ids=known.copy(),
            stamps=stamp[known].copy(),
            q=q[known].copy(),
            p=p[known].copy(),
        )

    def stamps_of(self, agent: int) -> np.ndarray:
        stamp, _, _ = self._row(agent)
        return stamp.copy()
