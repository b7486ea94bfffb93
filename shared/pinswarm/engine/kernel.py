"""The tick kernel: the order of one tick, the event log, injected faults and recording, once for
every wiring (the in-process engine, the batched engine and the zenoh world service).

Per tick k (docs/model.md §2), with the inputs in force at k (the assignment and references decided
on k - 1, or the initial ones at k = 0):

1. the world's state of k goes to the controllers, which return the merged command u[k] (eq 17);
2. the world integrates u[k] (semi-implicit Euler) to k + 1;
3. the monitor observes k and decides the assignment for k + 1; each operator serves its reference for
   k + 1 from k and the assignment in force at k;
4. the kernel logs the tick's events (the monitor's, the operators' by id, then the faults injected at
   k + 1) and records row k: the state and command of k, the assignment in force at k and the monitor's
   observation of k.

How each input travels, and when it is there, is the wiring's :class:`~pinswarm.engine.transport.Transport`.
A kernel runs B >= 1 runs in lockstep (the batched engine stacks them in one world); each run has its
own event log, and one recorder spans the world's agents.
"""

from __future__ import annotations

import numpy as np

from pinswarm.components import Assignment, Event, Reference, World
from pinswarm.engine.roles import Decisions
from pinswarm.engine.transport import Transport
from pinswarm.record import Recorder
from pinswarm.scenario import Scenario


def fault_events(scenario: Scenario, tick: int) -> list[Event]:
    """The ``fault_injected`` events of the faults the scenario injects at ``tick``."""
    return [Event(tick, "fault_injected", {"agent": int(agent)}) for agent, t in scenario.faults if t == tick]


class TickKernel:
    """Runs the ticks of ``scenarios`` (one, or a batch sharing ``world``) over ``transport``."""

    def __init__(
        self,
        scenarios: list[Scenario],
        world: World,
        transport: Transport,
        recorder: Recorder | None = None,
    ):
        self.scenarios = list(scenarios)
        self.world = world
        self.transport = transport
        self.recorder = recorder
        self.events: list[list[Event]] = [[] for _ in self.scenarios]
        self.assignments: list[Assignment] = []
        self.references: list[dict[int, Reference]] = []
        self.tick = 0

    def start(self) -> bool:
        """Take the inputs of tick 0; False when they never came."""
        decided = self.transport.initial(self.world.state())
        if decided is None:
            return False
        self._log(decided, 0)
        self._take(decided)
        return True

    def step(self) -> bool:
        """One tick; False (the tick not recorded) when the transport stopped within it."""
        state = self.world.state()
        k = state.tick
        cmd = self.transport.commands(state, self.assignments, self.references)
        if cmd is None:
            return False
        self.world.step(cmd.u)
        self.transport.integrated(k)
        decided = self.transport.decisions(state, self.assignments)
        if decided is None:
            return False
        self._log(decided, k + 1)
        if self.recorder is not None and self.recorder.due(k):
            self._record(state, cmd, decided)
        self._take(decided)
        self.tick = k + 1
        return True

    def _log(self, decided: list[Decisions], fault_tick: int) -> None:
        for events, sc, d in zip(self.events, self.scenarios, decided, strict=True):
            events.extend(d.events)
            events.extend(fault_events(sc, fault_tick))

    def _take(self, decided: list[Decisions]) -> None:
        self.assignments = [d.assignment for d in decided]
        self.references = [d.references for d in decided]

    def _record(self, state, cmd, decided: list[Decisions]) -> None:
        """Row k: the assignment in force at k and the monitor's observation of k (eq 11)."""
        a = self.assignments
        if len(a) == 1:
            group, pin, minimal = a[0].group, a[0].pin, a[0].minimal
            metric, stranded = decided[0].metric, decided[0].stranded
        else:
            group = np.concatenate([x.group for x in a])
            pin = np.concatenate([x.pin for x in a])
            minimal = np.concatenate([x.minimal for x in a])
            metric = np.concatenate([d.metric for d in decided])
            stranded = np.concatenate([d.stranded for d in decided])
        self.recorder.add(
            self.scenarios[0].dt,
            state,
            cmd,
            group=group,
            pin=pin,
            minimal=minimal,
            metric=metric,
            stranded=stranded,
        )
