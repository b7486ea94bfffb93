"""The transport of a wiring: how states, commands, assignments and references move between the
components, and when each is available (the tick kernel, :mod:`pinswarm.engine.kernel`, owns the rest).

Three wirings implement it: the in-process engine (direct calls, tables over a :class:`DelayLine`), the
batched engine (B runs stacked in one world and one controller) and the zenoh world service (messages
to and from the agent shards, the monitor and the operators, each one process).
"""

from __future__ import annotations

from collections import defaultdict
from typing import Protocol

from pinswarm.components import Assignment, Command, Reference, TableBatch, WorldState
from pinswarm.engine.roles import Decisions


class Transport(Protocol):
    """What the kernel asks of a wiring on each tick; a method returning None means the run stops there
    (a stop request, or an input that never came)."""

    def initial(self, state: WorldState) -> list[Decisions] | None:
        """Each run's inputs of tick 0 (the monitor's initial assignment and the operators' references
        for tick 0), derived from ``state`` (tick 0)."""

    def commands(
        self, state: WorldState, assignments: list[Assignment], references: list[dict[int, Reference]]
    ) -> Command | None:
        """The merged command of tick k (every agent's u[k], eq 17) from the controllers, given the
        state of k and each run's assignment and references in force at k."""

    def integrated(self, tick: int) -> None:
        """Called once the world has integrated u[k] to k + 1 (``tick`` is k)."""

    def decisions(self, state: WorldState, assignments: list[Assignment]) -> list[Decisions] | None:
        """Each run's decisions on tick k: the monitor's assignment for k + 1 with its observation of k,
        and the operators' references for k + 1 (served from k and the assignment in force at k)."""


class DelayLine:
    """The in-memory bus for agent-to-agent tables: a batch sent at k is delivered at k + c."""

    def __init__(self, delay_ticks: int):
        self.delay = int(delay_ticks)
        self._queue: dict[int, list[TableBatch]] = defaultdict(list)

    def send(self, batches: list[TableBatch]) -> None:
        for b in batches:
            self._queue[b.sent_tick + self.delay].append(b)

    def deliver(self, tick: int) -> list[TableBatch]:
        return self._queue.pop(tick, [])
