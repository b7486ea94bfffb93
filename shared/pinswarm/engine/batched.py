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

from pinswarm.components import Assignment, Reference, WorldState
from pinswarm.engine.build import build_controller, build_monitor, build_operators, build_world
from pinswarm.engine.inprocess import RunResult, make_result
from pinswarm.engine.kernel import TickKernel
from pinswarm.engine.roles import Decisions, MonitorRole, controller_command, decide, initial_decisions
from pinswarm.engine.transport import DelayLine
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


class BatchedTransport:
    """The batch's transport: one controller over the B·N stacked agents (tables over a
    :class:`DelayLine`), and each run's monitor and operators called on its own slice of the state."""

    def __init__(self, scenarios: list[Scenario]):
        first = scenarios[0]
        self.n = n = first.n_agents
        self.b = len(scenarios)
        self.params = first.params
        self.controller = build_controller(first, range(self.b * n), batch=self.b)
        self.bus = DelayLine(first.delay_ticks)
        # One obstacle set for the batch when the runs share it, else one per run (sense() splits).
        sets = tuple(sc.obstacles for sc in scenarios)
        self.obstacles = sets[0] if all(o == sets[0] for o in sets) else sets
        self.monitors = [MonitorRole(build_monitor(sc)) for sc in scenarios]
        self.operators = [build_operators(sc) for sc in scenarios]

    def initial(self, state: WorldState) -> list[Decisions]:
        return [
            initial_decisions(self.monitors[b], self.operators[b], s)
            for b, s in enumerate(self.run_states(state))
        ]

    def commands(self, state, assignments, references):
        assignment, refs = self._merged_assignment(assignments, references)
        cmd, outbox = controller_command(
            self.controller,
            state,
            self.obstacles,
            self.params,
            assignment,
            refs,
            self.bus.deliver(state.tick),
            swarm=self.n,
        )
        self.bus.send(outbox)
        return cmd

    def integrated(self, tick: int) -> None:
        pass

    def decisions(self, state, assignments) -> list[Decisions]:
        return [
            decide(self.monitors[b], self.operators[b], s, assignments[b])
            for b, s in enumerate(self.run_states(state))
        ]

    # ------------------------------------------------------------------ views of the batch
    def run_states(self, state: WorldState) -> list[WorldState]:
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

    def _merged_assignment(
        self, assignments: list[Assignment], references: list[dict[int, Reference]]
    ) -> tuple[Assignment, dict[int, Reference]]:
        """One assignment over the batch for the controller (group ids unique per run)."""
        n = self.n
        group = np.concatenate(
            [np.where(a.group >= 0, a.group + b * GID_STRIDE, -1) for b, a in enumerate(assignments)]
        )
        broken = [a.broken + b * n for b, a in enumerate(assignments) if len(a.broken)]
        merged = Assignment(
            tick=assignments[0].tick,
            group=group,
            pin=np.concatenate([a.pin for a in assignments]),
            minimal=np.concatenate([a.minimal for a in assignments]),
            broken=np.concatenate(broken).astype(np.int64) if broken else np.zeros((0, 2), dtype=np.int64),
            groups=(),
        )
        refs = {
            b * GID_STRIDE + gid: _shift_rejoin(r, b * n)
            for b, rs in enumerate(references)
            for gid, r in rs.items()
        }
        return merged, refs


class BatchedEngine:
    """Runs ``scenarios`` (B runs of N agents) in lockstep; ``run()`` returns one result per scenario."""

    def __init__(self, scenarios: list[Scenario], *, record: bool = True):
        check_batchable(scenarios)
        self.scenarios = list(scenarios)
        self.record = record
        first = self.scenarios[0]
        self.n = n = first.n_agents
        self.b = len(self.scenarios)
        self.world = build_world(self.scenarios, stacked=True)
        self.transport = BatchedTransport(self.scenarios)
        self.recorder = Recorder(self.b * n, first.record_every)  # one row over the whole batch
        self.kernel = TickKernel(
            self.scenarios, self.world, self.transport, self.recorder if record else None
        )
        self.kernel.start()

    @property
    def tick(self) -> int:
        return self.kernel.tick

    @property
    def events(self):
        return self.kernel.events

    def step(self) -> None:
        self.kernel.step()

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
        final = self.transport.run_states(self.world.state())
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
