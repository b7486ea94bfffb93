"""The timing harness of ``pinswarm bench --only scenarios``: one engine workload, timed, in this process.

Run by each tree's own venv python, the current tree's and the ``--baseline`` tree's, as a script:

    python -P harness.py SPEC.json OUT.json

so that both trees run the very same measurement (this file, from the current tree) on the very same
scenario mapping (SPEC's ``mapping``, built once by :mod:`pinswarm.bench.workloads`). It therefore
imports from ``pinswarm`` only what every tree since 0a2b0aa has: ``pinswarm.scenario.parse_scenario``,
``pinswarm.engine.inprocess.Engine`` (``Engine(scenario, record=...)``, ``.step()``) and the phase
targets of :data:`PHASES`, each skipped (and named in the output) where a tree lacks it. Nothing from
``pinswarm.bench`` is imported: an older tree need not have this module.

A run (:func:`run_spec`) builds the engine, steps ``warmup`` ticks untimed, then times ``ticks`` ticks
with no instrumentation (the totals). With ``phases`` it then builds a fresh engine, wraps the phase
functions with timers (:class:`PhaseClock`: each phase counts its own time, less the time of the phases
nested in it, so the phases never add up to more than the whole) and times the same ticks again; the
wrappers cost a little, so the totals come from the first, un-instrumented run and the phase split from
the second, with its own total beside it.
"""

from __future__ import annotations

import functools
import importlib
import inspect
import json
import sys
import time
from collections.abc import Callable

# (phase, module whose attribute is looked up at call time, attribute path). A function is wrapped
# where its callers look it up (``roles.sense``, ``controller.safety_filter``); a method on its class.
PHASES: tuple[tuple[str, str, str], ...] = (
    ("sense", "pinswarm.engine.roles", "sense"),
    ("controller", "pinswarm.components.controller", "AgentController.step"),
    ("safety", "pinswarm.components.controller", "safety_filter"),
    ("world", "pinswarm.components.world", "World.step"),
    ("monitor", "pinswarm.components.monitor", "NetworkMonitor.step"),
    ("operator", "pinswarm.components.operator", "Operator.step"),
    ("record", "pinswarm.record", "Recorder.add"),
)
PHASE_NAMES = tuple(p for p, _, _ in PHASES)
PHASE_NOTES = {
    "sense": "world sense frame of the controller's agents (neighbours, beta-agents, static hazards)",
    "controller": "AgentController.step less the safety filter: tables, references, eq 17",
    "safety": "the safe model's per-agent QP filter (absent under the paper model)",
    "world": "World.step: integration and the next state's proximity graph",
    "monitor": "NetworkMonitor.step: eq 11, splits, groups, pins",
    "operator": "Operator.step of every operator: planning, waypoints, rejoin",
    "record": "Recorder.add: the recorded row (in memory)",
    "other": "the rest of the tick: kernel, bus, event log, decisions (and the timers' own cost)",
}


class PhaseClock:
    """Exclusive time per phase: a phase's calls count their own time less that of the phases nested
    in them, so the phases of a tick never add up to more than the tick."""

    def __init__(self, clock: Callable[[], float] = time.perf_counter):
        self.clock = clock
        self.seconds: dict[str, float] = {}
        self.calls: dict[str, int] = {}
        self._stack: list[list[float]] = []  # per open call: the time of the phases nested in it

    def wrap(self, phase: str, fn: Callable) -> Callable:
        self.seconds.setdefault(phase, 0.0)
        self.calls.setdefault(phase, 0)

        @functools.wraps(fn)
        def timed(*args, **kwargs):
            self._stack.append([0.0])
            t0 = self.clock()
            try:
                return fn(*args, **kwargs)
            finally:
                elapsed = self.clock() - t0
                nested = self._stack.pop()[0]
                self.seconds[phase] += elapsed - nested
                self.calls[phase] += 1
                if self._stack:
                    self._stack[-1][0] += elapsed

        return timed

    def reset(self) -> None:
        for phase in self.seconds:
            self.seconds[phase] = 0.0
            self.calls[phase] = 0


def _resolve(module: str, path: str):
    """(owner, attribute name, raw attribute) of ``module:path``; raises when any part is missing."""
    owner = importlib.import_module(module)
    parts = path.split(".")
    for part in parts[:-1]:
        owner = getattr(owner, part)
    name = parts[-1]
    raw = inspect.getattr_static(owner, name)
    return owner, name, raw


def install(clock: PhaseClock, phases=PHASES) -> tuple[Callable[[], None], dict[str, str]]:
    """Wrap every phase target that exists; returns (undo, {phase: why it was skipped})."""
    undo: list[tuple[object, str, object]] = []
    missing: dict[str, str] = {}
    for phase, module, path in phases:
        try:
            owner, name, raw = _resolve(module, path)
        except (ImportError, AttributeError) as exc:
            missing[phase] = f"{module}:{path} not found ({type(exc).__name__}: {exc})"
            continue
        if isinstance(raw, staticmethod):
            wrapped = staticmethod(clock.wrap(phase, raw.__func__))
        elif isinstance(raw, classmethod):
            wrapped = classmethod(clock.wrap(phase, raw.__func__))
        elif callable(raw):
            wrapped = clock.wrap(phase, raw)
        else:
            missing[phase] = f"{module}:{path} is not callable"
            continue
        setattr(owner, name, wrapped)
        undo.append((owner, name, raw))

    def restore() -> None:
        for owner, name, raw in reversed(undo):
            setattr(owner, name, raw)

    return restore, missing


def phase_split(seconds: dict[str, float], total: float, ticks: int) -> dict:
    """Milliseconds per tick of each phase and of ``other`` (the total less the phases, >= 0)."""
    accounted = sum(seconds.values())
    ms = {p: 1e3 * s / ticks for p, s in seconds.items()}
    ms["other"] = 1e3 * max(0.0, total - accounted) / ticks
    return {"ms_per_tick": ms, "total_ms_per_tick": 1e3 * total / ticks, "accounted_s": accounted}


def _engine(spec: dict):
    from pinswarm.engine.inprocess import Engine
    from pinswarm.scenario import parse_scenario

    scenario = parse_scenario(spec["mapping"], source=f"<bench:{spec['name']}>")
    need = int(spec["warmup"]) + int(spec["ticks"])
    if scenario.n_ticks < need:
        raise ValueError(f"{spec['name']}: {scenario.n_ticks} ticks in the scenario, {need} needed")
    t0 = time.perf_counter()
    engine = Engine(scenario, record=bool(spec.get("record", True)))
    return scenario, engine, time.perf_counter() - t0


def _timed_ticks(engine, warmup: int, ticks: int) -> float:
    for _ in range(warmup):
        engine.step()
    t0 = time.perf_counter()
    for _ in range(ticks):
        engine.step()
    return time.perf_counter() - t0


def run_spec(spec: dict) -> dict:
    """Time ``spec`` (name, mapping, ticks, warmup, record, phases) in this process; a JSON-ready dict."""
    import pinswarm.engine

    ticks, warmup = int(spec["ticks"]), int(spec["warmup"])
    scenario, engine, build_s = _engine(spec)
    seconds = _timed_ticks(engine, warmup, ticks)
    out = {
        "name": spec["name"],
        "n_agents": int(scenario.n_agents),
        "dt": float(scenario.dt),
        "delay_ticks": int(scenario.delay_ticks),
        "ticks": ticks,
        "warmup": warmup,
        "build_s": build_s,
        "seconds": seconds,
        "engine_source": str(pinswarm.engine.__file__),
        "python": sys.version.split()[0],
    }
    del engine
    if spec.get("phases"):
        clock = PhaseClock()
        restore, missing = install(clock)
        try:
            _, engine, _ = _engine(spec)
            for _ in range(warmup):
                engine.step()
            clock.reset()
            t0 = time.perf_counter()
            for _ in range(ticks):
                engine.step()
            total = time.perf_counter() - t0
        finally:
            restore()
        out["phases"] = {
            **phase_split(dict(clock.seconds), total, ticks),
            "calls_per_tick": {p: c / ticks for p, c in clock.calls.items()},
            "missing": missing,
        }
    return out


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: python -P harness.py SPEC.json OUT.json", file=sys.stderr)
        return 2
    with open(argv[0]) as fh:
        spec = json.load(fh)
    result = run_spec(spec)
    with open(argv[1], "w") as fh:
        json.dump(result, fh)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
