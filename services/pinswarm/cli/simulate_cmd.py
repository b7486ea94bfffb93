"""``pinswarm simulate SCENARIO``: run a scenario in-process and write OUT/run.npz and OUT/run.json."""

from __future__ import annotations

import time

from pinswarm.cli.errors import UsageError
from pinswarm.cli.run_report import add_arrival_argument, report_run
from pinswarm.cli.scenario_args import add_scenario_arguments, scenario_from_args
from pinswarm.engine import Engine
from pinswarm.progress import progress_bar
from pinswarm.record import write_run
from pinswarm.timeline.sinks import add_rerun_arguments, write_rerun_for_run


def register(sub) -> None:
    p = sub.add_parser(
        "simulate",
        help="run a scenario in one process and write its run record",
        description="Run SCENARIO (a bundled name or a TOML path) with the in-process engine and write "
        "OUT/run.npz and OUT/run.json.",
    )
    add_scenario_arguments(p)
    add_arrival_argument(p)
    p.add_argument("--out", default=None, help="output folder (default: runs/<scenario name>)")
    p.add_argument(
        "--quiet",
        action="store_true",
        help="no progress bar (one shows on a terminal when the run lasts more than 2 s)",
    )
    add_rerun_arguments(p)
    p.set_defaults(handler=run)


def run(args) -> int:
    scenario = scenario_from_args(args)
    out = args.out or f"runs/{scenario.name}"
    progress = None if args.quiet else progress_bar(scenario.n_ticks, unit="tick", desc=scenario.name)
    started = time.perf_counter()
    try:
        engine = Engine(scenario, on_tick=(lambda _k: progress.update(1)) if progress else None)
    except ValueError as exc:  # e.g. an initial graph with more components than operators
        raise UsageError(str(exc)) from exc
    result = engine.run()
    wall = time.perf_counter() - started
    if progress:
        progress.close()
    write_run(out, result.arrays, result.document())
    s = result.summary
    print(
        f"{scenario.name}: {scenario.n_agents} agents, {scenario.n_ticks} ticks "
        f"({scenario.duration:g} s simulated) in {wall:.2f} s wall time "
        f"({scenario.n_agents * scenario.n_ticks / wall:,.0f} agent-steps/s)"
    )
    code = report_run(s, scenario.operators, result.events, require_arrival=args.require_arrival)
    print(f"  wrote {out}/run.npz and {out}/run.json")
    write_rerun_for_run(out, result.arrays, result.document(), args)
    return code
