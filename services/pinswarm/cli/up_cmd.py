"""``pinswarm up SCENARIO``: run a scenario with every component as its own process over zenoh.

The world streams the record to OUT/chunks/ as the run goes, so a killed world keeps it up to the last
flushed tick. SIGTERM / SIGINT stop the world, which writes the record so far (flagged ``interrupted``);
the exit code is then 128 + the signal's number.
"""

from __future__ import annotations

import signal
import sys
import time

from pinswarm.cli.errors import UsageError
from pinswarm.cli.interrupt import Interrupt
from pinswarm.cli.run_folder import add_out_arguments, claim, out_or_default
from pinswarm.cli.run_report import add_arrival_argument, report_run
from pinswarm.cli.scenario_args import add_scenario_arguments, scenario_from_args
from pinswarm.cli.up_deploy import add_deploy_arguments, run_host
from pinswarm.progress import progress_bar
from pinswarm.record import RecordError, load_run
from pinswarm.services.pacing import parse_pace


def register(sub) -> None:
    p = sub.add_parser(
        "up",
        help="run a scenario distributed: router, world, monitor, operators, agent processes over zenoh",
        description="Start a zenoh router and every service as its own OS process on loopback, run SCENARIO "
        "in lockstep, write OUT/run.npz and OUT/run.json (as `pinswarm simulate`), then shut down. The "
        "router listens on loopback only, without TLS (no link leaves the host), and admits only the run's "
        "services, each authenticated and held to its keys by the router's ACL (docs/threat-model.md). With "
        "--deploy "
        "FILE --host NAME: one host's share of a run across hosts, the links between hosts mutual TLS "
        "(pinswarm deploy certs; deploy/README.md).",
    )
    add_scenario_arguments(p)
    add_arrival_argument(p)
    add_out_arguments(p, "runs/<scenario>-up")
    p.add_argument("--agents-per-process", type=int, default=1, metavar="K", help="agents per agent process")
    p.add_argument("--pace", default="fast", help="fast | realtime | realtime:FACTOR (default fast)")
    p.add_argument("--port", type=int, default=None, help="router port on 127.0.0.1 (default: a free one)")
    p.add_argument("--rerun", action="store_true", help="record the rerun timeline live to OUT/run.rrd")
    p.add_argument(
        "--quiet",
        action="store_true",
        help="no progress bar (one shows on a terminal when the run lasts more than 2 s)",
    )
    p.add_argument(
        "--topology",
        choices=("single", "two-hosts"),
        default="single",
        help="one router, or two linked routers (agents on A; world, monitor, operators on B)",
    )
    p.add_argument(
        "--run-id", default=None, help="run id namespacing every key (default: <scenario>-<random>)"
    )
    p.add_argument(
        "--keep-running", action="store_true", help="keep the router up after the run (Ctrl-C ends)"
    )
    p.add_argument(
        "--tick-timeout",
        type=float,
        default=10.0,
        help="seconds the world waits for a shard before it is a failed shard",
    )
    add_deploy_arguments(p)  # multi-host: pinswarm.cli.up_deploy
    p.set_defaults(handler=run)


def run(args) -> int:
    if args.agents_per_process < 1:
        raise UsageError(f"--agents-per-process must be >= 1 (got {args.agents_per_process})")
    try:
        pace = parse_pace(args.pace)
    except ValueError as exc:
        raise UsageError(f"--{exc}") from exc
    if args.run_id is not None:
        from pinswarm.protocol import check_run_id

        try:
            check_run_id(args.run_id)
        except ValueError as exc:
            raise UsageError(f"--run-id: {exc}") from exc
    scenario = scenario_from_args(args)
    if args.deploy is not None or args.host is not None:
        if args.deploy is None:
            raise UsageError("--host: only with --deploy FILE")
        return run_host(args, scenario, pace)
    out = out_or_default(args.out, f"runs/{scenario.name}-up")
    with claim(out, args.force):
        return _run(args, scenario, out, pace)


def _record_state(out: str) -> tuple[str, dict | None]:
    """What the folder holds after a run: a phrase for the closing line, and run.json's document."""
    try:
        _, doc = load_run(out)
    except (RecordError, OSError) as exc:
        return f"no record was kept ({exc})", None
    if doc.get("partial"):
        return f"the record is kept up to tick {doc.get('last_tick')} (partial, in {out}/chunks/)", doc
    done = doc.get("runtime", {}).get("completed_ticks")
    return f"the record of {done} ticks is in {out}", doc


def _run(args, scenario, out: str, pace) -> int:
    from pinswarm.services.launcher import Launcher

    launcher = Launcher(
        scenario,
        out,
        agents_per_process=args.agents_per_process,
        pace_factor=pace,
        port=args.port,
        topology=args.topology,
        run_id=args.run_id,
        rerun=args.rerun,
        tick_timeout=args.tick_timeout,
    )
    started = time.perf_counter()
    code, died = 1, []
    with Interrupt(launcher.stop_world) as interrupt:
        try:
            launcher.start_routers()
            launcher.start_services()
            launcher.write_manifest()
            print(
                f"pinswarm up: run {launcher.run_id} on {launcher.endpoint(0)} with "
                f"{len(launcher.children)} service processes; loopback only, so no TLS (no link leaves this "
                "host); every session authenticated, writes held to the router ACL",
                file=sys.stderr,
            )
            bar = None if args.quiet else progress_bar(scenario.n_ticks, unit="tick", desc=scenario.name)
            try:
                code, died = launcher.supervise(
                    on_progress=None if bar is None else (lambda done: bar.update(max(0, done - bar.n)))
                )
            finally:
                if bar is not None:
                    bar.close()
            wall = time.perf_counter() - started
            if args.keep_running and code == 0 and not interrupt.caught:
                print("pinswarm up: run done; router kept up (Ctrl-C to stop)", file=sys.stderr)
                while launcher.routers[0].proc.poll() is None and not interrupt.caught:
                    time.sleep(0.2)
        except TimeoutError as exc:  # the router never listened (a loaded or broken machine)
            print(f"pinswarm up: run failed: {exc}", file=sys.stderr)
            return 1
        finally:
            launcher.shutdown()
            drops = launcher.merge_exit_reports()
    if interrupt.caught and not (args.keep_running and code == 0):
        state, _ = _record_state(out)
        print(f"pinswarm up: interrupted by {interrupt.name}; {state} (flagged interrupted)", file=sys.stderr)
        return interrupt.exit_code
    if code != 0:
        state, _ = _record_state(out)
        if launcher.router_died:
            reason = f"the zenoh router died ({', '.join(launcher.router_died)})"
            print(f"pinswarm up: run failed: {reason}; {state}", file=sys.stderr)
            return 1
        if code is not None and code < 0:
            died = [f"world (killed by {signal.Signals(-code).name})", *died]
        print(
            f"pinswarm up: run failed (world exit code {code}); died: {', '.join(died) or 'none'}; {state}",
            file=sys.stderr,
        )
        return 1
    print(
        f"{scenario.name}: {scenario.n_ticks} ticks distributed over {len(launcher.children)} processes in "
        f"{wall:.2f} s ({scenario.n_ticks / wall:.0f} ticks/s incl. start-up); wrote {out}/run.npz and "
        f"{out}/run.json"
    )
    if died:
        print(f"  processes that died during the run: {', '.join(died)}")
    if sum(drops.values()):
        per = ", ".join(f"{name} {n}" for name, n in sorted(drops.items()) if n)
        print(f"  dropped messages: {sum(drops.values())} ({per})")
    _, doc = load_run(out)
    return report_run(doc["summary"], scenario.operators, doc["events"], require_arrival=args.require_arrival)
