"""``pinswarm up SCENARIO``: run a scenario with every component as its own process over zenoh."""

from __future__ import annotations

import signal
import sys
import time

from pinswarm.cli.errors import UsageError
from pinswarm.cli.run_report import report_run
from pinswarm.cli.scenario_args import add_scenario_arguments, scenario_from_args
from pinswarm.cli.up_deploy import add_deploy_arguments, run_host
from pinswarm.record import load_run
from pinswarm.services.pacing import parse_pace


def register(sub) -> None:
    p = sub.add_parser(
        "up",
        help="run a scenario distributed: router, world, monitor, operators, agent processes over zenoh",
        description="Start a zenoh router and every service as its own OS process on loopback, run SCENARIO "
        "in lockstep, write OUT/run.npz and OUT/run.json (as `pinswarm simulate`), then shut down.",
    )
    add_scenario_arguments(p)
    p.add_argument("--out", default=None, help="output folder (default: runs/<scenario>-up)")
    p.add_argument("--agents-per-process", type=int, default=1, metavar="K", help="agents per agent process")
    p.add_argument("--pace", default="fast", help="fast | realtime | realtime:FACTOR (default fast)")
    p.add_argument("--port", type=int, default=None, help="router port on 127.0.0.1 (default: a free one)")
    p.add_argument("--rerun", action="store_true", help="record the rerun timeline live to OUT/run.rrd")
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
    from pinswarm.services.launcher import Launcher

    if args.agents_per_process < 1:
        raise UsageError("--agents-per-process: must be >= 1")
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
    out = args.out or f"runs/{scenario.name}-up"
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

    def on_signal(signum, frame):
        launcher.stop_world()

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGTERM, signal.SIGINT)}
    started = time.perf_counter()
    try:
        launcher.start_routers()
        launcher.start_services()
        launcher.write_manifest()
        print(
            f"pinswarm up: run {launcher.run_id} on {launcher.endpoint(0)} with "
            f"{len(launcher.children)} service processes",
            file=sys.stderr,
        )
        code, died = launcher.supervise()
        wall = time.perf_counter() - started
        if args.keep_running and code == 0:
            print("pinswarm up: run done; router kept up (Ctrl-C to stop)", file=sys.stderr)
            while launcher.routers[0].proc.poll() is None:
                time.sleep(0.2)
    finally:
        launcher.shutdown()
        drops = launcher.merge_exit_reports()
        for s, h in previous.items():
            signal.signal(s, h)
    if code != 0:
        print(
            f"pinswarm up: run failed (world exit code {code}); died: {', '.join(died) or 'none'}",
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
        print(f"  dropped messages: {drops}")
    _, doc = load_run(out)
    return report_run(doc["summary"], scenario.operators, doc["events"])
