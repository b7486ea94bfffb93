"""In-process engine: the four components wired over an in-memory bus with the distributed latencies.

Per tick k (docs/model.md §2):

1. the world publishes ``WorldState(k)`` (after integrating u[k-1]) and the shard's sense frame;
2. the controller merges the tables sent at k - c, computes u[k] (eq 17) with the assignment and the
   references in force at k, and sends its tables for k + c;
3. the monitor observes k and decides the assignment for k + 1;
4. each operator observes k and the assignment in force at k and serves its reference for k + 1;
5. the world integrates u[k] (semi-implicit Euler) to k + 1.

All agents sit in one vectorised shard. Determinism: every random draw comes from the scenario seed.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pinswarm.components import (
    AgentController,
    Assignment,
    Event,
    NetworkMonitor,
    Operator,
    OperatorConfig,
    Reference,
    TableBatch,
    World,
    WorldState,
    sense,
)
from pinswarm.components.schedule import MonitorInputs
from pinswarm.engine.summary import RunSummary, summarize
from pinswarm.record import ChunkWriter, MemoryRows, Recorder
from pinswarm.scenario import Scenario

EXTRA_TERMS: tuple[str, ...] = ()  # terms beyond eq 17 (none: u_nominal is exactly eq 17)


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


def build_monitor(scenario: Scenario) -> NetworkMonitor:
    """The scenario's NetworkMonitor (every wiring builds it here)."""
    return NetworkMonitor(
        n_agents=scenario.n_agents,
        operators=scenario.operators,
        params=scenario.params,
        seed=scenario.seed,
        goal=scenario.goal,
        pin_selection=scenario.pin_selection,
        gramian_horizon=scenario.gramian_horizon,
        split=scenario.split,
        debounce_ticks=scenario.split_debounce_ticks,
        obstacles=scenario.obstacles,
        dt=scenario.dt,
    )


def build_controller(scenario: Scenario, ids, *, batch: int = 1) -> AgentController:
    """The AgentController of the agents ``ids`` (every wiring builds it here); ``batch`` runs of the
    scenario stacked in one controller (the batched engine) give ``batch · N`` agents in blocks of N."""
    n = scenario.n_agents
    return AgentController(
        ids,
        batch * n,
        scenario.params,
        scenario.delay_ticks,
        informed=scenario.informed,
        block=n if batch > 1 else None,
        dt=scenario.dt,
        terms=scenario.terms,
    )


def build_operators(scenario: Scenario) -> list[Operator]:
    return [Operator(i, operator_config(scenario)) for i in range(scenario.operators)]


def build_components(scenario: Scenario):
    """World, monitor and operators for ``scenario`` (shared by both wirings)."""
    world = World(
        scenario.initial_q,
        scenario.initial_p,
        scenario.obstacles,
        scenario.params,
        scenario.dt,
        faults=scenario.faults,
    )
    return world, build_monitor(scenario), build_operators(scenario)


def operator_config(scenario: Scenario) -> OperatorConfig:
    return OperatorConfig(
        obstacles=scenario.obstacles,
        bounds=scenario.bounds,
        inflate=scenario.params.r_prime,
        planner=scenario.planner,
        max_iterations=scenario.planner_max_iterations,
        refine=scenario.planner_refine,
        spacing=scenario.waypoint_spacing,
        acceptance_radius=scenario.acceptance_radius,
        seed=scenario.seed,
        explicit_waypoints=scenario.explicit_waypoints,
        group_aware=scenario.waypoint_rule == "progress",
        advance_on="centroid" if scenario.waypoint_rule == "centroid" else "pin",
        reference_speed=scenario.reference_speed,
        footprint=scenario.plan_clearance == "footprint",
        d=scenario.params.d,
        dt=scenario.dt,
        sense_range=scenario.params.r,
        drive=scenario.params.gamma_form == "eq16",
        c1_gamma=scenario.params.c1_gamma,
        u_max=scenario.params.u_max,
    )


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


@dataclass
class RunResult:
    arrays: dict[str, np.ndarray]
    events: list[dict]
    summary: dict
    scenario: dict
    final_q: np.ndarray
    final_p: np.ndarray
    wiring: str = "inprocess"

    def document(self) -> dict:
        return {**record_header(self.scenario, self.wiring), "events": self.events, "summary": self.summary}


def record_header(scenario: dict, wiring: str) -> dict:
    """What run.json says of a run before it starts (also the header of its streamed chunks)."""
    return {
        "scenario": scenario,
        "wiring": wiring,
        "extra_terms": list(EXTRA_TERMS),
        "integrator": "semi-implicit Euler: p += u dt; q += p dt",
    }


def disk_recorder(
    scenario: Scenario, out: str | Path, run_id: str, wiring: str, events: Callable[[], list]
) -> tuple[Recorder, RunSummary]:
    """A recorder streaming the run to ``out/chunks/`` (see ``pinswarm.record.chunks``), with the
    running summary fed chunk by chunk; ``Recorder.sink.finish(doc)`` writes run.npz + run.json."""
    summary = RunSummary(scenario)
    header = record_header(scenario.to_dict(), wiring)
    writer = ChunkWriter(out, run_id, header, events=events, on_chunk=summary.add)
    return Recorder(scenario.n_agents, scenario.record_every, writer), summary


class Engine:
    """Runs a scenario in one process. ``on_tick(k)`` is called after each tick (progress bars).

    The record is kept in memory (``RunResult.arrays``), or, with ``out`` (and its ``run_id``),
    streamed to ``out/chunks/`` as the run goes; :meth:`write_record` then writes run.npz + run.json.
    """

    def __init__(
        self,
        scenario: Scenario,
        *,
        record: bool = True,
        on_tick: Callable[[int], None] | None = None,
        out: str | Path | None = None,
        run_id: str | None = None,
    ):
        self.scenario = scenario
        self.record = record
        self.on_tick = on_tick
        self.world, self.monitor, self.operators = build_components(scenario)
        self.controller = build_controller(scenario, range(scenario.n_agents))
        self.bus = DelayLine(scenario.delay_ticks)
        self.events: list[Event] = []
        state = self.world.state()
        self.assignment, ev = self.monitor.initial(state)
        self.events.extend(ev)
        self.references, ev = serve_references(self.operators, state, self.assignment, tick=0)
        self.events.extend(ev)
        for agent, tick in scenario.faults:
            if tick == 0:
                self.events.append(Event(0, "fault_injected", {"agent": int(agent)}))
        self.tick = 0
        self.inputs = MonitorInputs()
        self.summary: RunSummary | None = None
        if out is not None:  # last: a scenario refused above leaves no chunks behind
            self.recorder, self.summary = disk_recorder(
                scenario, out, run_id, "inprocess", lambda: self.events
            )
        else:
            self.recorder = Recorder(scenario.n_agents, scenario.record_every)

    def schedule_goal(self, at: int, group: int | None, goal: tuple[float, float]) -> None:
        """A goal for ``group`` (None: all) in force from tick ``at`` (the decision of tick at-1)."""
        self.inputs.goal(at, group, goal)

    def schedule_merge(self, at: int, a: int, b: int) -> None:
        """A request to merge groups ``a`` and ``b`` with the monitor's decision on tick at-1."""
        self.inputs.merge(at, a, b)

    def step(self) -> None:
        sc = self.scenario
        state = self.world.state()
        k = state.tick
        frame = sense(state, self.controller.ids, sc.obstacles, sc.params)
        cmd, outbox = self.controller.step(
            frame, self.assignment, self.references, self.bus.deliver(k), exact_state=state
        )
        self.bus.send(outbox)
        self.inputs.apply_due(self.monitor, k)
        mon = self.monitor.step(state)
        self.events.extend(mon.events)
        refs, ev = serve_references(self.operators, state, self.assignment)
        self.events.extend(ev)
        if self.record:
            a = self.assignment
            self.recorder.add(
                sc.dt,
                state,
                cmd,
                group=a.group,
                pin=a.pin,
                minimal=a.minimal,
                metric=mon.metric,
                stranded=mon.stranded,
            )
        self.world.step(cmd.u)
        for agent, tick in sc.faults:
            if tick == k + 1:
                self.events.append(Event(k + 1, "fault_injected", {"agent": int(agent)}))
        self.assignment, self.references = mon.assignment, refs
        self.tick = k + 1

    def run(self, stop: Callable[[], bool] | None = None) -> RunResult:
        """Run to the end, or until ``stop()`` says so (checked between ticks)."""
        for _ in range(self.tick, self.scenario.n_ticks):
            if stop is not None and stop():
                break
            self.step()
            if self.on_tick is not None:
                self.on_tick(self.tick)
        return self.result()

    def result(self) -> RunResult:
        return make_result(
            self.scenario,
            self.recorder if self.record else None,
            self.events,
            self.world.state(),
            wiring="inprocess",
            summary=self.summary,
        )

    def write_record(self, doc: dict) -> Path:
        """Consolidate the streamed record into run.npz + run.json (``doc``: ``RunResult.document()``)."""
        return self.recorder.sink.finish(doc)


def make_result(
    scenario: Scenario,
    recorder: Recorder | None,
    events: list[Event],
    final: WorldState,
    *,
    wiring: str,
    summary: RunSummary | None = None,
) -> RunResult:
    """The run record of every wiring (events stably sorted by tick). A record in memory is summarised
    here; one streamed to disk (its ``summary`` fed chunk by chunk) leaves ``arrays`` empty."""
    ordered = [e.to_dict() for e in sorted(events, key=lambda e: e.tick)]
    arrays: dict[str, np.ndarray] = {}
    if recorder is not None and isinstance(recorder.sink, MemoryRows):
        arrays = recorder.sink.arrays()
        summary_doc = summarize(scenario, arrays, ordered, final) if arrays else {}
    elif recorder is not None and summary is not None:
        recorder.sink.flush()
        summary_doc = summary.finish(ordered, final)
    else:
        summary_doc = {}
    return RunResult(
        arrays=arrays,
        events=ordered,
        summary=summary_doc,
        scenario=scenario.to_dict(),
        final_q=final.q,
        final_p=final.p,
        wiring=wiring,
    )
