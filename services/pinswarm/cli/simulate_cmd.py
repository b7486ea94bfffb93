"""``pinswarm simulate SCENARIO``: run a scenario in-process and write OUT/run.npz and OUT/run.json.

The record streams to OUT/chunks/ as the run goes (a kill keeps it up to the last flushed tick) and is
consolidated into run.npz + run.json at the end. SIGTERM / SIGINT stop the run between ticks: the record
so far is written, flagged ``interrupted``, and the exit code is 128 + the signal's number.
"""

from __future__ import annotations

import sys
import time

from pinswarm.cli.errors import UsageError
from pinswarm.cli.export_cmd import add_mcap_argument, check_mcap_path, write_mcap_for_run
from pinswarm.cli.interrupt import Interrupt
from pinswarm.cli.run_folder import add_out_arguments, claim, out_or_default
from pinswarm.cli.run_report import add_arrival_argument, report_run
from pinswarm.cli.scenario_args import add_scenario_arguments, scenario_from_args
from pinswarm.progress import progress_bar
from pinswarm.timeline.sinks import add_rerun_arguments, rerun_requested, write_rerun_for_run


def register(sub) -> None:
    p = sub.add_parser(
        "simulate",
        help="run a scenario in one process and write its run record",
        description="Run SCENARIO (a bundled name or a TOML path) with the in-process engine and write "
        "OUT/run.npz and OUT/run.json (streamed to OUT/chunks/ while it runs). An OUT that already holds "
        "a record is refused unless --force. SIGTERM/SIGINT stop the run and keep the record so far "
        "(exit 128 + signal number).",
    )
    add_scenario_arguments(p)
    add_arrival_argument(p)
    add_out_arguments(p, "runs/<scenario name>")
    p.add_argument(
        "--quiet",
        action="store_true",
        help="no progress bar (one shows on a terminal when the run lasts more than 2 s)",
    )
    add_rerun_arguments(p)
    add_mcap_argument(p)
    p.set_defaults(handler=run)


def run(args) -> int:
    scenario = scenario_from_args(args)
    out = out_or_default(args.out, f"runs/{scenario.name}")
    args.mcap_path = check_mcap_path(args.mcap, args.force)
    with claim(out, args.force):
        return _run(args, scenario, out)


def _run(args, scenario, out: str) -> int:
    from pinswarm.engine import Engine
    from pinswarm.record import content_run_id, load_run

    progress = None if args.quiet else progress_bar(scenario.n_ticks, unit="tick", desc=scenario.name)
    started = time.perf_counter()
    try:
        engine = Engine(
            scenario,
            on_tick=(lambda _k: progress.update(1)) if progress else None,
            out=out,
            run_id=content_run_id(scenario.to_dict()),
        )
    except ValueError as exc:  # e.g. an initial graph with more components than operators
        raise UsageError(str(exc)) from exc
    with Interrupt() as interrupt:
        try:
            result = engine.run(stop=lambda: interrupt.caught)
            doc = result.document()
            if interrupt.caught:
                doc["interrupted"] = {"by": interrupt.name, "completed_ticks": engine.tick}
            engine.write_record(doc)
        except OSError as exc:
            print(
                f"pinswarm simulate: run failed: cannot write the record to {out}: {exc}; "
                f"the chunks flushed so far stay in {out}/chunks/",
                file=sys.stderr,
            )
            return 1
    wall = time.perf_counter() - started
    if progress:
        progress.close()
    s = result.summary
    print(
        f"{scenario.name}: {scenario.n_agents} agents, {engine.tick} ticks "
        f"({engine.tick * scenario.dt:g} s simulated) in {wall:.2f} s wall time "
        f"({scenario.n_agents * engine.tick / max(wall, 1e-9):,.0f} agent-steps/s)"
    )
    code = report_run(s, scenario.operators, result.events, require_arrival=args.require_arrival) if s else 0
    print(f"  wrote {out}/run.npz and {out}/run.json")
    if interrupt.caught:
        print(
            f"pinswarm simulate: interrupted by {interrupt.name} after {engine.tick} of {scenario.n_ticks} "
            f"ticks; the record so far is in {out} (flagged interrupted)",
            file=sys.stderr,
        )
        return interrupt.exit_code
    write_mcap_for_run(out, args.mcap_path)
    if rerun_requested(args):
        arrays, doc = load_run(out)
        write_rerun_for_run(out, arrays, doc, args)
    return code
