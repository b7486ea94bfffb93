"""Each component's part of a tick, as every wiring runs it (docs/model.md §2).

* controller: sense the state of k, merge the tables due at k, compute u[k] (eq 17);
* monitor: apply the goals and merge requests due by k + 1, observe k and decide the assignment for k + 1;
* operators: from k and the assignment in force at k, serve the references for k + 1 (by operator id).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pinswarm.components.messages import Assignment, Event, Reference, TableBatch, WorldState
from pinswarm.components.schedule import MonitorInputs
from pinswarm.components.world import sense

if TYPE_CHECKING:  # annotations only: an agent service runs the controller's part without loading these
    from pinswarm.components import AgentController, MonitorOutput, NetworkMonitor, Operator


@dataclass
class Decisions:
    """One run's decisions on tick k: the assignment in force from k + 1, the references for k + 1, and
    the events in the order they are logged (the monitor's, then the operators' by id). ``metric`` and
    ``stranded`` are the monitor's observation of k (eq 11); None for the inputs of tick 0."""

    assignment: Assignment
    references: dict[int, Reference]
    events: list[Event]
    metric: np.ndarray | None = None
    stranded: np.ndarray | None = None


def controller_command(
    controller: AgentController,
    state: WorldState,
    obstacles,
    params,
    assignment: Assignment,
    references: dict[int, Reference],
    inbox: list[TableBatch],
    swarm: int | None = None,
):
    """(Command of k, tables sent at k) of the controller's agents from the state of k."""
    frame = sense(state, controller.ids, obstacles, params, swarm=swarm)
    return controller.step(frame, assignment, references, inbox, exact_state=state, obstacles=obstacles)


class MonitorRole:
    """The NetworkMonitor with its external inputs (goals, merge requests; ``MonitorInputs``)."""

    def __init__(self, monitor: NetworkMonitor, inputs: MonitorInputs | None = None):
        self.monitor = monitor
        self.inputs = inputs if inputs is not None else MonitorInputs()

    def initial(self, state: WorldState) -> tuple[Assignment, list[Event]]:
        return self.monitor.initial(state)

    def decide(self, state: WorldState) -> MonitorOutput:
        """The decision on tick k: inputs promised for k + 1 (or already due) join it."""
        self.inputs.apply_due(self.monitor, state.tick)
        return self.monitor.step(state)


def serve_references(
    operators: list[Operator], state: WorldState, assignment: Assignment, tick: int | None = None
):
    """Every operator's reference for ``tick`` (default k+1) from tick k and the assignment in force at k."""
    refs: dict[int, Reference] = {}
    events: list[Event] = []
    for op in operators:
        ref, ev = op.step(state, assignment, tick)
        events.extend(ev)
        if ref is not None:
            refs[ref.gid] = ref
    return refs, events


def initial_decisions(monitor: MonitorRole, operators: list[Operator], state: WorldState) -> Decisions:
    """The inputs of tick 0 derived from the state of tick 0."""
    assignment, events = monitor.initial(state)
    refs, ev = serve_references(operators, state, assignment, tick=0)
    return Decisions(assignment, refs, [*events, *ev])


def decide(
    monitor: MonitorRole, operators: list[Operator], state: WorldState, assignment: Assignment
) -> Decisions:
    """One run's decisions on tick k (the monitor first, then the operators by id)."""
    out = monitor.decide(state)
    refs, ev = serve_references(operators, state, assignment)
    return Decisions(out.assignment, refs, [*out.events, *ev], out.metric, out.stranded)
