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

The merge is order-independent (an entry is a pure function of (agent, stamp)), so the whole inbox of a
tick is merged in one vectorised pass.
"""

from __future__ import annotations

import numpy as np

from pinswarm.components.messages import TableMessage


class StateTables:
    """Tables of the agents of one shard: one dense row over the N agents per relaying agent."""

    def __init__(self, n_total: int):
        self.n_total = n_total
        self._row_of: dict[int, int] = {}
        self._free: list[int] = []
        self._stamp = np.zeros((0, n_total), dtype=np.int64)
        self._q = np.zeros((0, n_total, 2))
        self._p = np.zeros((0, n_total, 2))

    def _row(self, agent: int) -> int:
        r = self._row_of.get(agent)
        if r is not None:
            return r
        if not self._free:
            grow = max(1, len(self._stamp))
            base = len(self._stamp)
            self._stamp = np.concatenate([self._stamp, np.full((grow, self.n_total), -1, dtype=np.int64)])
            self._q = np.concatenate([self._q, np.zeros((grow, self.n_total, 2))])
            self._p = np.concatenate([self._p, np.zeros((grow, self.n_total, 2))])
            self._free = list(range(base + grow - 1, base - 1, -1))
        r = self._free.pop()
        self._stamp[r] = -1
        self._row_of[agent] = r
        return r

    def drop(self, agent: int) -> None:
        """Forget the table of an agent that stopped relaying."""
        r = self._row_of.pop(agent, None)
        if r is not None:
            self._free.append(r)

    def active_agents(self) -> list[int]:
        return sorted(self._row_of)

    def merge_all(self, messages: list[TableMessage], accept: np.ndarray) -> None:
        """Merge every (recipient, entry) of ``messages`` whose recipient is set in ``accept`` (bool, N)."""
        msgs = [m for m in messages if len(m.ids) and m.recipients]
        if not msgs:
            return
        n_rec = np.array([len(m.recipients) for m in msgs], dtype=np.int64)
        rec = np.fromiter((r for m in msgs for r in m.recipients), dtype=np.int64, count=int(n_rec.sum()))
        msg_of = np.repeat(np.arange(len(msgs)), n_rec)
        ok = accept[rec]
        if not ok.any():
            return
        rec, pm = rec[ok], msg_of[ok]
        pair_row = np.array([self._row(a) for a in rec.tolist()], dtype=np.int64)
        lengths = np.array([len(m.ids) for m in msgs], dtype=np.int64)
        offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]])
        all_ids = np.concatenate([m.ids for m in msgs]).astype(np.int64)
        all_stamps = np.concatenate([m.stamps for m in msgs]).astype(np.int64)
        all_q = np.concatenate([m.q for m in msgs])
        all_p = np.concatenate([m.p for m in msgs])
        counts = lengths[pm]
        # Entry indices of every (message, recipient) pair, expanded without a Python loop.
        starts = np.repeat(offsets[pm] - (np.cumsum(counts) - counts), counts)
        entry = starts + np.arange(counts.sum())
        row = np.repeat(pair_row, counts)
        col, stamp, q, p = all_ids[entry], all_stamps[entry], all_q[entry], all_p[entry]
        # Freshest entry per (row, col): sort by (row, col, stamp) and keep the last of each run.
        cell = row * self.n_total + col
        order = np.lexsort((stamp, cell))
        cell_sorted = cell[order]
        last = np.ones(len(order), dtype=bool)
        last[:-1] = cell_sorted[1:] != cell_sorted[:-1]
        pick = order[last]
        row, col, stamp = row[pick], col[pick], stamp[pick]
        fresher = stamp > self._stamp[row, col]
        row, col = row[fresher], col[fresher]
        self._stamp[row, col] = stamp[fresher]
        self._q[row, col] = q[pick][fresher]
        self._p[row, col] = p[pick][fresher]

    def relay(
        self, agents: np.ndarray, tick: int, q_own: np.ndarray, p_own: np.ndarray, member_mask: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Own entries, then eq 14 for every relaying agent at once; returns (q_vn, p_vn), each (R, 2).

        ``member_mask[r, j]``: agent j is in the group of ``agents[r]``. Each row is reduced on its own
        (a contiguous row of N values, unknown entries as 0.0), so a row's estimate does not depend on
        which other agents share the shard: every wiring computes the same numbers.
        """
        rows = np.array([self._row(int(a)) for a in agents], dtype=np.int64)
        self._stamp[rows, agents] = tick
        self._q[rows, agents] = q_own
        self._p[rows, agents] = p_own
        known = (self._stamp[rows] >= 0) & member_mask
        count = known.sum(axis=1)
        out = []
        for table in (self._q, self._p):
            sub = table[rows]
            out.append(
                np.stack(
                    [
                        np.add.reduce(np.where(known, np.ascontiguousarray(sub[:, :, d]), 0.0), axis=1)
                        for d in (0, 1)
                    ],
                    axis=1,
                )
                / count[:, None]
            )
        self._known = (agents, rows, known)
        return out[0], out[1]

    def messages(self, tick: int, recipients: dict[int, tuple[int, ...]]) -> list[TableMessage]:
        """The tables sent at ``tick`` by the agents of the last ``relay`` call (entries of their groups)."""
        agents, rows, known = self._known
        r_idx, cols = np.nonzero(known)
        stamps = self._stamp[rows[r_idx], cols]
        q = self._q[rows[r_idx], cols]
        p = self._p[rows[r_idx], cols]
        bounds = np.searchsorted(r_idx, np.arange(len(agents) + 1))
        out = []
        for i, agent in enumerate(agents.tolist()):
            if agent not in recipients:
                continue
            lo, hi = bounds[i], bounds[i + 1]
            out.append(
                TableMessage(tick, agent, recipients[agent], cols[lo:hi], stamps[lo:hi], q[lo:hi], p[lo:hi])
            )
        return out

    def stamps_of(self, agent: int) -> np.ndarray:
        return self._stamp[self._row(agent)].copy()
