"""Batched in-process engine: many independent runs of one scenario family in lockstep (VMAS-style).

A Monte Carlo study runs the same scenario hundreds of times with different seeds (start, pin
selection, planner). Small swarms cost mostly the fixed per-tick overhead of numpy calls, so
:class:`BatchedEngine` stacks B runs of N agents into one :class:`~pinswarm.components.World` and one
:class:`~pinswarm.components.AgentController` over B·N agents (agent ``b·N + i`` is agent i of run b),
and keeps one :class:`~pinswarm.components.NetworkMonitor` and one operator set per run:

* the world senses within each run only (:func:`~pinswarm.network.block_proximity_edges`);
* the controller's tables span one run (``block = N``), and group ids are made unique per run
  (``b·GID_STRIDE + gid``) only inside the controller's merged assignment;
* each monitor and operator sees exactly its own run's :class:`~pinswarm.components.WorldState`.

Every run is bit-identical to ``Engine(scenario).run()`` (tests/engine/test_batched.py): each value is
computed by the same elementwise operations, per-agent sums run over the same pairs in the same order,
and every reduction spans the same contiguous values. The runs must share what the stacked
components share: agent count, ticks, dt, parameters, delay, informed flag and recording
stride; each run may have its own obstacles (sensed per run). Same seeds, same numbers, whatever the
batch they run in.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pinswarm.components import (
    Assignment,
    Event,
    Reference,
    World,
    WorldState,
    sense,
)
from pinswarm.engine.inprocess import (
    DelayLine,
    RunResult,
    build_controller,
    build_monitor,
    build_operators,
    make_result,
    serve_references,
)
from pinswarm.record import MemoryRows, Recorder
from pinswarm.scenario import Scenario

GID_STRIDE = 1 << 20  # group ids of run b become b * GID_STRIDE + gid inside the controller
SHARED_FIELDS = ("n_agents", "n_ticks", "dt", "params", "delay_ticks", "informed", "record_every")


def check_batchable(scenarios: list[Scenario]) -> None:
    """Raise ``ValueError`` naming the first field in which a scenario differs from the first one."""
    if not scenarios:
        raise ValueError("a batch needs at least one scenario")
    first = scenarios[0]
    for b, sc in enumerate(scenarios[1:], start=1):
        for name in SHARED_FIELDS:
            if getattr(sc, name) != getattr(first, name):
                raise ValueError(f"scenario {b} differs from scenario 0 in {name}: a batch shares it")


class _RunArrays(MemoryRows):
    """One run's rows cut out of the batch's record, as the sink ``make_result`` reads."""

    def __init__(self, arrays: dict[str, np.ndarray]):
        super().__init__()
        self._arrays = arrays

    def arrays(self) -> dict[str, np.ndarray]:
        return self._arrays


class BatchedEngine:
    """Runs ``scenarios`` (B runs of N agents) in lockstep; ``run()`` returns one result per scenario."""

    def __init__(self, scenarios: list[Scenario], *, record: bool = True):
        check_batchable(scenarios)
        self.scenarios = list(scenarios)
        self.record = record
        first = self.scenarios[0]
        self.n = n = first.n_agents
        self.b = len(self.scenarios)
        faults = tuple((b * n + a, t) for b, sc in enumerate(self.scenarios) for a, t in sc.faults)
        self.world = World(
            np.concatenate([np.asarray(sc.initial_q, dtype=float) for sc in self.scenarios]),
            np.concatenate([np.asarray(sc.initial_p, dtype=float) for sc in self.scenarios]),
            first.obstacles,
            first.params,
            first.dt,
            faults=faults,
            block=n,
        )
        self.controller = build_controller(first, range(self.b * n), batch=self.b)
        self.bus = DelayLine(first.delay_ticks)
        # One obstacle set for the batch when the runs share it, else one per run (sense() splits).
        sets = tuple(sc.obstacles for sc in self.scenarios)
        self.obstacles = sets[0] if all(o == sets[0] for o in sets) else sets
        self.monitors = [build_monitor(sc) for sc in self.scenarios]
        self.operators = [build_operators(sc) for sc in self.scenarios]
        self.events: list[list[Event]] = [[] for _ in self.scenarios]
        self.recorder = Recorder(self.b * n, first.record_every)  # one row over the whole batch
        states = self._run_states(self.world.state())
        self.assignments: list[Assignment] = []
        self.references: list[dict[int, Reference]] = []
        for b, state in enumerate(states):
            a, ev = self.monitors[b].initial(state)
            self.events[b].extend(ev)
            refs, ev = serve_references(self.operators[b], state, a, tick=0)
            self.events[b].extend(ev)
            self.assignments.append(a)
            self.references.append(refs)
            for agent, tick in self.scenarios[b].faults:
                if tick == 0:
                    self.events[b].append(Event(0, "fault_injected", {"agent": int(agent)}))
        self.tick = 0

    # ------------------------------------------------------------------ views of the batch
    def _run_states(self, state: WorldState) -> list[WorldState]:
        """Each run's own state: slices of the batch state and its edges, renumbered from 0."""
        n = self.n
        e = state.edges
        bounds = np.searchsorted(e[:, 0], np.arange(self.b + 1) * n) if len(e) else np.zeros(self.b + 1, int)
        out = []
        for b in range(self.b):
            lo, hi = b * n, (b + 1) * n
            out.append(
                WorldState(
                    tick=state.tick,
                    q=state.q[lo:hi],
                    p=state.p[lo:hi],
                    failed=state.failed[lo:hi],
                    edges=e[bounds[b] : bounds[b + 1]] - lo,
                )
            )
        return out

    def _merged_assignment(self) -> tuple[Assignment, dict[int, Reference]]:
        """One assignment over the batch for the controller (group ids unique per run)."""
        n = self.n
        group = np.concatenate(
            [np.where(a.group >= 0, a.group + b * GID_STRIDE, -1) for b, a in enumerate(self.assignments)]
        )
        broken = [a.broken + b * n for b, a in enumerate(self.assignments) if len(a.broken)]
        merged = Assignment(
            tick=self.assignments[0].tick,
            group=group,
            pin=np.concatenate([a.pin for a in self.assignments]),
            minimal=np.concatenate([a.minimal for a in self.assignments]),
            broken=np.concatenate(broken).astype(np.int64) if broken else np.zeros((0, 2), dtype=np.int64),
            groups=(),
        )
        refs = {
            b * GID_STRIDE + gid: _shift_rejoin(r, b * n)
            for b, rs in enumerate(self.references)
            for gid, r in rs.items()
        }
        return merged, refs

    # ------------------------------------------------------------------ one tick
    def step(self) -> None:
        first = self.scenarios[0]
        state = self.world.state()
        k = state.tick
        assignment, refs = self._merged_assignment()
        frame = sense(state, self.controller.ids, self.obstacles, first.params, swarm=self.n)
        cmd, outbox = self.controller.step(frame, assignment, refs, self.bus.deliver(k), exact_state=state)
        self.bus.send(outbox)
        states = self._run_states(state)
        outputs = []
        for b, run_state in enumerate(states):
            mon = self.monitors[b].step(run_state)
            self.events[b].extend(mon.events)
            new_refs, ev = serve_references(self.operators[b], run_state, self.assignments[b])
            self.events[b].extend(ev)
            outputs.append((mon, new_refs))
        if self.record and self.recorder.due(k):
            self.recorder.add(
                first.dt,
                state,
                cmd,
                group=np.concatenate([a.group for a in self.assignments]),
                pin=np.concatenate([a.pin for a in self.assignments]),
                minimal=np.concatenate([a.minimal for a in self.assignments]),
                metric=np.concatenate([mon.metric for mon, _ in outputs]),
                stranded=np.concatenate([mon.stranded for mon, _ in outputs]),
            )
        self.world.step(cmd.u)
        for b, sc in enumerate(self.scenarios):
            for agent, tick in sc.faults:
                if tick == k + 1:
                    self.events[b].append(Event(k + 1, "fault_injected", {"agent": int(agent)}))
        self.assignments = [mon.assignment for mon, _ in outputs]
        self.references = [refs for _, refs in outputs]
        self.tick = k + 1

    # ------------------------------------------------------------------ results
    def run(self) -> list[RunResult]:
        for _ in range(self.tick, self.scenarios[0].n_ticks):
            self.step()
        return self.results()

    def _run_arrays(self) -> list[dict[str, np.ndarray]]:
        out: list[dict[str, np.ndarray]] = [{} for _ in range(self.b)]
        for name, arr in self.recorder.sink.arrays().items():
            if name in ("t", "tick"):
                for d in out:
                    d[name] = arr.copy()
                continue
            per_run = arr.reshape(arr.shape[0], self.b, self.n, *arr.shape[2:])
            for b, d in enumerate(out):
                d[name] = np.ascontiguousarray(per_run[:, b])
        return out

    def results(self) -> list[RunResult]:
        final = self._run_states(self.world.state())
        arrays = self._run_arrays() if self.record else [None] * self.b
        return [
            make_result(
                sc,
                Recorder(self.n, sc.record_every, _RunArrays(arrays[b])) if arrays[b] is not None else None,
                self.events[b],
                final[b],
                wiring="inprocess",
            )
            for b, sc in enumerate(self.scenarios)
        ]


def _shift_rejoin(ref: Reference | None, base: int) -> Reference | None:
    """The reference with its rejoin agents renumbered into the batch (run b's agents start at base)."""
    if ref is None or not ref.rejoin:
        return ref
    return dataclasses.replace(ref, rejoin=tuple((a + base, x, y) for a, x, y in ref.rejoin))
