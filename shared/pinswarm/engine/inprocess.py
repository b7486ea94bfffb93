"""In-process engine: the four components wired over an in-memory bus with the distributed latencies.

The order of a tick, the event log and recording are the tick kernel's (:mod:`pinswarm.engine.kernel`);
this module is the in-process transport: the controller, the monitor and the operators are called
directly, and agent-to-agent tables travel over a :class:`DelayLine` (sent at k, merged at k + c).
All agents sit in one vectorised shard. Determinism: every random draw comes from the scenario seed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pinswarm.components import Event, WorldState
from pinswarm.engine.build import (
    build_controller,
    build_monitor,
    build_operators,
    build_world,
)
from pinswarm.engine.kernel import TickKernel
from pinswarm.engine.roles import (
    Decisions,
    MonitorRole,
    controller_command,
    decide,
    initial_decisions,
)
from pinswarm.engine.summary import RunSummary, summarize
from pinswarm.engine.transport import DelayLine
from pinswarm.record import ChunkWriter, MemoryRows, Recorder
from pinswarm.scenario import Scenario

EXTRA_TERMS: tuple[str, ...] = ()  # terms beyond eq 17 (none: u_nominal is exactly eq 17)


def build_components(scenario: Scenario):
    """World, monitor and operators for ``scenario``."""
    return build_world([scenario]), build_monitor(scenario), build_operators(scenario)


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


class InProcessTransport:
    """The in-process transport: direct calls, tables over a :class:`DelayLine`."""

    def __init__(self, scenario: Scenario, controller, monitor: MonitorRole, operators):
        self.scenario = scenario
        self.controller = controller
        self.monitor = monitor
        self.operators = operators
        self.bus = DelayLine(scenario.delay_ticks)

    def initial(self, state: WorldState) -> list[Decisions]:
        return [initial_decisions(self.monitor, self.operators, state)]

    def commands(self, state, assignments, references):
        sc = self.scenario
        cmd, outbox = controller_command(
            self.controller,
            state,
            sc.obstacles,
            sc.params,
            assignments[0],
            references[0],
            self.bus.deliver(state.tick),
        )
        self.bus.send(outbox)
        return cmd

    def integrated(self, tick: int) -> None:
        pass

    def decisions(self, state, assignments) -> list[Decisions]:
        return [decide(self.monitor, self.operators, state, assignments[0])]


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
        self.world, monitor, self.operators = build_components(scenario)
        self.monitor_role = MonitorRole(monitor)
        self.controller = build_controller(scenario, range(scenario.n_agents))
        self.transport = InProcessTransport(scenario, self.controller, self.monitor_role, self.operators)
        self.kernel = TickKernel([scenario], self.world, self.transport)
        self.kernel.start()
        self.summary: RunSummary | None = None
        if out is not None:  # last: a scenario refused above leaves no chunks behind
            self.recorder, self.summary = disk_recorder(
                scenario, out, run_id, "inprocess", lambda: self.events
            )
        else:
            self.recorder = Recorder(scenario.n_agents, scenario.record_every)
        if record:
            self.kernel.recorder = self.recorder

    @property
    def monitor(self):
        return self.monitor_role.monitor

    @property
    def bus(self) -> DelayLine:
        return self.transport.bus

    @property
    def inputs(self):
        return self.monitor_role.inputs

    @property
    def events(self):
        return self.kernel.events[0]

    @property
    def assignment(self):
        return self.kernel.assignments[0]

    @property
    def references(self):
        return self.kernel.references[0]

    @property
    def tick(self) -> int:
        return self.kernel.tick

    def schedule_goal(self, at: int, group: int | None, goal: tuple[float, float]) -> None:
        """A goal for ``group`` (None: all) in force from tick ``at`` (the decision of tick at-1)."""
        self.inputs.goal(at, group, goal)

    def schedule_merge(self, at: int, a: int, b: int) -> None:
        """A request to merge groups ``a`` and ``b`` with the monitor's decision on tick at-1."""
        self.inputs.merge(at, a, b)

    def step(self) -> None:
        self.kernel.step()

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
