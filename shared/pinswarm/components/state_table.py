"""Freshest-state tables relayed between neighbours: eq 14's hop delays done as message passing
(docs/model.md §3).

Protocol, identical in every wiring (c = Δt/dt ticks, c >= 1):

* At tick k every agent i of a minimal group first merges the tables it received (sent at tick k - c),
  keeping for each agent j the entry with the larger stamp, then writes its own entry (k, q_i, p_i).
* Its virtual-node estimate (eq 14) is the mean of the entries it holds for the members of its group.
  Entries not yet received are left out of the mean (at worst the agent knows only itself).
* It then sends its table (entries of its group's members only) to its α-neighbours in the same group.

So j's state reaches i exactly ``h_ij * c`` ticks late along the shortest hop path.
Only members of minimal groups relay: eqs 13-15 are defined for minimal groups only.

Relayed reference (safe model, docs/choices.md "Minimal groups"): with its table each agent passes on
the freshest navigation reference of its group it knows, stamped with the tick its pin wrote it. The
pin writes the operator's reference every tick; a recipient keeps the one with the larger stamp, and
forgets one of another group. So the goal reaches a member ``h * c`` ticks after the pin, through its
neighbours, like the states.
With c = 0 there is no delay at all and the estimate is the exact centroid (eq 13); the caller supplies it.

The merge is order-independent (an entry is a pure function of (agent, stamp)), so every batch of a tick
is merged in one vectorised pass, and the tables a shard sends at a tick travel as one
:class:`~pinswarm.components.messages.TableBatch`.
"""

from __future__ import annotations

import numpy as np

from pinswarm.components.messages import TableBatch
from pinswarm.kernels import f64, i64, lib, u8


def concat_batches(batches: list[TableBatch]) -> TableBatch:
    """One batch holding every sender of ``batches`` (same send tick), in the given order."""
    if len(batches) == 1:
        return batches[0]
    rec_counts = np.concatenate([np.diff(b.recipient_start) for b in batches])
    ent_counts = np.concatenate([np.diff(b.entry_start) for b in batches])
    return TableBatch(
        sent_tick=batches[0].sent_tick,
        senders=np.concatenate([b.senders for b in batches]),
        recipient_start=np.concatenate([[0], np.cumsum(rec_counts)]).astype(np.int64),
        recipients=np.concatenate([b.recipients for b in batches]),
        entry_start=np.concatenate([[0], np.cumsum(ent_counts)]).astype(np.int64),
        ids=np.concatenate([b.ids for b in batches]),
        stamps=np.concatenate([b.stamps for b in batches]),
        q=np.concatenate([b.q for b in batches]),
        p=np.concatenate([b.p for b in batches]),
        ref_group=np.concatenate([b.ref_group for b in batches]),
        ref_stamp=np.concatenate([b.ref_stamp for b in batches]),
        ref=np.concatenate([b.ref for b in batches]),
    )


class StateTables:
    """Tables of the agents of one shard: one dense row per relaying agent over the agents of its swarm.

    Normally the swarm is all ``n_total`` agents. With ``block`` (the batched engine: independent swarms
    of ``block`` agents stacked in one array, agent ``a`` in swarm ``a // block``) a row spans only its
    own swarm's ``block`` agents, so every row, and every estimate reduced from it, is exactly the one
    of a swarm run alone.
    """

    def __init__(self, n_total: int, block: int | None = None):
        self.n_total = n_total
        self.block = width = int(block or n_total)
        if n_total % width:
            raise ValueError(f"block {width} does not divide the {n_total} agents")
        self._row_of = np.full(n_total, -1, dtype=np.int64)
        self._free: list[int] = []
        self._stamp = np.zeros((0, width), dtype=np.int64)
        self._q = np.zeros((0, width, 2))
        self._p = np.zeros((0, width, 2))
        self._sent: tuple | None = None
        # The freshest relayed reference each agent knows: its group, the pin's stamp, (q_goal, p_goal).
        self._ref_group = np.full(n_total, -1, dtype=np.int64)
        self._ref_stamp = np.full(n_total, -1, dtype=np.int64)
        self._ref = np.zeros((n_total, 4))

    def _rows(self, agents: np.ndarray) -> np.ndarray:
        """Table rows of ``agents`` (int array), allocating a fresh row (all entries unknown) if needed."""
        rows = self._row_of[agents]
        missing = rows < 0
        if missing.any():
            for agent in np.unique(agents[missing]).tolist():
                if not self._free:
                    grow = max(1, len(self._stamp))
                    base = len(self._stamp)
                    self._stamp = np.concatenate([self._stamp, np.full((grow, self.block), -1, np.int64)])
                    self._q = np.concatenate([self._q, np.zeros((grow, self.block, 2))])
                    self._p = np.concatenate([self._p, np.zeros((grow, self.block, 2))])
                    self._free = list(range(base + grow - 1, base - 1, -1))
                r = self._free.pop()
                self._stamp[r] = -1
                self._row_of[agent] = r
            rows = self._row_of[agents]
        return rows

    def drop_except(self, keep: np.ndarray) -> None:
        """Forget the tables of the agents that stopped relaying (``keep[agent]`` False)."""
        gone = np.flatnonzero((self._row_of >= 0) & ~keep)
        self._ref_group[gone] = -1
        self._ref_stamp[gone] = -1
        for agent in gone.tolist():
            self._free.append(int(self._row_of[agent]))
            self._row_of[agent] = -1

    def merge_all(
        self,
        batches: list[TableBatch],
        accept: np.ndarray,
        sender_ok: np.ndarray | None = None,
        group: np.ndarray | None = None,
    ) -> None:
        """Merge every (recipient, entry) of ``batches`` whose recipient is set in ``accept`` (bool, N).

        ``sender_ok`` (bool, N), if given, drops the tables of senders where it is False. ``group`` (N,
        int), if given, is every agent's group: a recipient takes a relayed reference of its own group
        only, and the freshest one (module docstring).
        """
        batches = [b for b in batches if len(b)]
        if not batches:
            return
        b = concat_batches(batches)
        n_rec = np.diff(b.recipient_start)
        msg_of = np.repeat(np.arange(len(b.senders)), n_rec)
        ok = accept[b.recipients]
        if sender_ok is not None:
            ok &= sender_ok[b.senders[msg_of]]
        if not ok.any():
            return
        pm = msg_of[ok]
        if group is not None:
            self._merge_references(b, b.recipients[ok], pm, group)
        self._rows(b.recipients[ok])  # allocate the recipients' rows
        # Freshest entry per (row, col), pair by pair (``pk_merge_tables``; tables never cross swarms).
        lib().merge_tables(
            len(b.senders), i64(b.recipient_start), i64(b.recipients), u8(ok),
            i64(b.entry_start), i64(b.ids), i64(b.stamps), f64(b.q), f64(b.p),
            self._row_of, self.block, self._stamp, self._q, self._p,
        )  # fmt: skip

    def _merge_references(self, b: TableBatch, recipients: np.ndarray, msgs: np.ndarray, group) -> None:
        """Each recipient keeps the freshest reference of its own group among those it received."""
        stale = (self._ref_group[recipients] != group[recipients]) & (self._ref_group[recipients] >= 0)
        self._ref_group[recipients[stale]] = -1
        self._ref_stamp[recipients[stale]] = -1
        same = (b.ref_group[msgs] == group[recipients]) & (b.ref_group[msgs] >= 0)
        rec, src = recipients[same], msgs[same]
        if len(rec) == 0:
            return
        stamp = b.ref_stamp[src]
        before = self._ref_stamp[rec]
        np.maximum.at(self._ref_stamp, rec, stamp)
        won = (stamp > before) & (stamp == self._ref_stamp[rec])
        # Equal stamps of one group carry equal references (the pin wrote one per tick).
        self._ref_group[rec[won]] = b.ref_group[src[won]]
        self._ref[rec[won]] = b.ref[src[won]]

    def write_references(self, agents: np.ndarray, tick: int, group: np.ndarray, refs: np.ndarray) -> None:
        """Pins write their operator's reference (q_goal, p_goal), stamped ``tick``, for their group."""
        agents = np.asarray(agents, dtype=np.int64)
        self._ref_group[agents] = group[agents]
        self._ref_stamp[agents] = tick
        self._ref[agents] = refs

    def references_of(self, agents: np.ndarray, group: np.ndarray) -> np.ndarray:
        """The relayed reference (R, 4) each agent knows for its group, NaN where it knows none."""
        agents = np.asarray(agents, dtype=np.int64)
        known = (self._ref_stamp[agents] >= 0) & (self._ref_group[agents] == group[agents])
        return np.where(known[:, None], self._ref[agents], np.nan)

    def relay(
        self, agents: np.ndarray, tick: int, q_own: np.ndarray, p_own: np.ndarray, member_mask: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Own entries, then eq 14 for every relaying agent at once; returns (q_vn, p_vn), each (R, 2).

        ``member_mask[r, j]``: agent j of the swarm of ``agents[r]`` (column j of its row) is in the group of
        ``agents[r]``. Each row is reduced on its own (a contiguous row of the swarm's values, unknown
        entries as 0.0), so a row's estimate does not depend on which other agents share the shard: every
        wiring computes the same numbers.
        """
        rows = self._rows(agents)
        own = agents % self.block
        self._stamp[rows, own] = tick
        self._q[rows, own] = q_own
        self._p[rows, own] = p_own
        known = (self._stamp[rows] >= 0) & member_mask
        count = known.sum(axis=1)
        both = np.concatenate([self._q[rows], self._p[rows]], axis=2)  # (R, N, 4): q_x, q_y, p_x, p_y
        both = np.where(known[:, :, None], both, 0.0)
        sums = np.add.reduce(np.ascontiguousarray(both.transpose(0, 2, 1)), axis=2)  # rows of N values
        mean = sums / count[:, None]
        self._sent = (agents, rows, known)
        return mean[:, :2], mean[:, 2:]

    def batch(self, tick: int, senders: np.ndarray, recipients: np.ndarray) -> TableBatch:
        """The tables sent at ``tick`` by the agents of the last ``relay`` call (entries of their groups).

        ``senders``/``recipients`` are the links (own agent, neighbour), grouped by sender in the order of
        the last ``relay`` call's agents.
        """
        agents, rows, known = self._sent
        r_idx, cols = np.nonzero(known)
        rec_counts = np.zeros(len(agents), dtype=np.int64)
        if len(senders):
            pos = np.searchsorted(agents, senders)
            rec_counts = np.bincount(pos, minlength=len(agents)).astype(np.int64)
        ent_counts = np.bincount(r_idx, minlength=len(agents)).astype(np.int64)
        return TableBatch(
            sent_tick=tick,
            senders=agents.astype(np.int64),
            recipient_start=np.concatenate([[0], np.cumsum(rec_counts)]).astype(np.int64),
            recipients=np.asarray(recipients, dtype=np.int64),
            entry_start=np.concatenate([[0], np.cumsum(ent_counts)]).astype(np.int64),
            ids=(agents[r_idx] - agents[r_idx] % self.block + cols).astype(np.int64),
            stamps=self._stamp[rows[r_idx], cols],
            q=self._q[rows[r_idx], cols],
            p=self._p[rows[r_idx], cols],
            ref_group=self._ref_group[agents].copy(),
            ref_stamp=self._ref_stamp[agents].copy(),
            ref=self._ref[agents].copy(),
        )

    def stamps_of(self, agent: int) -> np.ndarray:
        return self._stamp[self._rows(np.array([agent]))[0]].copy()
