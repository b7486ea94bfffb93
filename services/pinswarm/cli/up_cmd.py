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
from pinswarm.cli.export_cmd import add_mcap_argument, check_mcap_path, write_mcap_for_run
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
    p.add_argument(
        "--agents-per-process",
        type=int,
        default=None,
        metavar="K",
        help="agents per agent process (default: one agent process per core, K = ceil(N / cores); every K "
        "gives the same run)",
    )
    p.add_argument("--pace", default="fast", help="fast | realtime | realtime:FACTOR (default fast)")
    p.add_argument("--port", type=int, default=None, help="router port on 127.0.0.1 (default: a free one)")
    p.add_argument("--rerun", action="store_true", help="record the rerun timeline live to OUT/run.rrd")
    p.add_argument(
        "--foxglove-port",
        type=int,
        default=None,
        metavar="PORT",
        help="serve the run live on a Foxglove WebSocket server on 127.0.0.1:PORT (0: a free port; off by "
        "default), the channels of the MCAP export; use --pace realtime to watch (docs/foxglove.md)",
    )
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
    add_mcap_argument(p)
    add_deploy_arguments(p)  # multi-host: pinswarm.cli.up_deploy
    p.set_defaults(handler=run)


def run(args) -> int:
    if args.foxglove_port is not None:
        if not 0 <= args.foxglove_port <= 65535:
            raise UsageError(f"--foxglove-port must be in 0..65535 (got {args.foxglove_port})")
        if args.foxglove_port:
            from pinswarm.timeline.sinks import check_free

            try:
                check_free(args.foxglove_port)
            except RuntimeError as exc:
                raise UsageError(f"--foxglove-port: {exc}") from None
    if args.agents_per_process is not None and args.agents_per_process < 1:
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
        if args.mcap is not None:
            raise UsageError("--mcap: not with --deploy (export the world host's record: pinswarm export)")
        return run_host(args, scenario, pace)
    out = out_or_default(args.out, f"runs/{scenario.name}-up")
    args.mcap_path = check_mcap_path(args.mcap, args.force)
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


def _pace_line(pace: dict | None) -> str | None:
    """The closing line of a paced run: its achieved real-time factor, and each spell behind it."""
    if not pace or pace.get("achieved_real_time_factor") is None:
        return None
    asked, got = pace["asked_real_time_factor"], pace["achieved_real_time_factor"]
    line = f"  pace realtime x{asked:g}: achieved {got:.2f}x real time"
    spells = pace.get("behind_spells") or []
    if spells:
        where = ", ".join(
            f"ticks {s['from_tick']}-{s['to_tick']} (up to {s['max_lag_s']:.2f} s late)" for s in spells
        )
        line = f"warning: behind real time: {where};{line.removeprefix(' ')}"
    return line


def _announce_foxglove(launcher, timeout: float = 30.0) -> None:
    """Print the live Foxglove server's URL once the recorder has started it (``--foxglove-port``)."""
    if launcher.foxglove_port is None:
        return
    deadline = time.monotonic() + timeout
    info = launcher.foxglove()
    while info is None and time.monotonic() < deadline and launcher.child("recorder").proc.poll() is None:
        time.sleep(0.05)
        info = launcher.foxglove()
    if info is None:
        print(
            "pinswarm up: warning: the live Foxglove server did not start (see the recorder's log)",
            file=sys.stderr,
        )
        return
    print(
        f"pinswarm up: live Foxglove server on {info['url']} (127.0.0.1 only; in Foxglove: Open connection, "
        "Foxglove WebSocket; layout deploy/foxglove/pinswarm-layout.json)",
        file=sys.stderr,
        flush=True,
    )


class StartClock:
    """Start-up apart from the steady run: services up, the first tick, then the steady tick rate (and its
    real-time factor) over the ticks after the first, as the launcher sees the world's progress."""

    def __init__(self, started: float, dt: float):
        self.started, self.dt = started, dt
        self.up = self.first = None
        self._first_at = self._last_at = None
        self._first_done = self._last_done = 0

    def services_up(self) -> None:
        self.up = time.perf_counter() - self.started

    def tick(self, done: int) -> bool:
        """Note progress; True the first time a tick is done."""
        now = time.perf_counter()
        if done <= 0:
            return False
        if self._first_at is None:
            self._first_at, self._first_done = now, done
            self.first = now - self.started
            self._last_at, self._last_done = now, done
            return True
        if done > self._last_done:
            self._last_at, self._last_done = now, done
        return False

    def line(self) -> str | None:
        if self.first is None:
            return None
        text = f"first tick after {self.first:.2f} s"
        ticks, span = self._last_done - self._first_done, (self._last_at or 0) - (self._first_at or 0)
        if ticks > 0 and span > 0:
            rate = ticks / span
            text += f"; steady {rate:.0f} ticks/s ({rate * self.dt:.2f}x real time) over {ticks} ticks"
        return text


def _run(args, scenario, out: str, pace) -> int:
    from pinswarm.protocol.shards import default_agents_per_process
    from pinswarm.services.launcher import Launcher

    launcher = Launcher(
        scenario,
        out,
        agents_per_process=args.agents_per_process or default_agents_per_process(scenario.n_agents),
        pace_factor=pace,
        port=args.port,
        topology=args.topology,
        run_id=args.run_id,
        rerun=args.rerun,
        foxglove_port=args.foxglove_port,
        tick_timeout=args.tick_timeout,
        zygote=True,  # the services fork from one warm interpreter (pinswarm.services.zygote)
    )
    started = time.perf_counter()
    code, died = 1, []
    with Interrupt(launcher.stop_world) as interrupt:
        try:
            launcher.start_routers()
            launcher.start_services()
            launcher.write_manifest()
            _announce_foxglove(launcher)
            print(
                f"pinswarm up: run {launcher.run_id} on {launcher.endpoint(0)} with "
                f"{len(launcher.children)} service processes; loopback only, so no TLS (no link leaves this "
                "host); every session authenticated, writes held to the router ACL",
                file=sys.stderr,
            )
            clock = StartClock(started, scenario.dt)
            clock.services_up()
            started_line = f"{len(launcher.children)} services started after {clock.up:.2f} s"
            print(f"pinswarm up: {started_line}", file=sys.stderr)
            bar = None if args.quiet else progress_bar(scenario.n_ticks, unit="tick", desc=scenario.name)

            def on_progress(done: int) -> None:
                if clock.tick(done) and bar is None:
                    print(f"pinswarm up: first tick after {clock.first:.2f} s", file=sys.stderr)
                if bar is not None:
                    bar.update(max(0, done - bar.n))

            try:
                code, died = launcher.supervise(on_progress=on_progress)
            finally:
                if bar is not None:
                    bar.close()
            wall = time.perf_counter() - started
            if clock.line():
                print(f"pinswarm up: {clock.line()}", file=sys.stderr)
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
    write_mcap_for_run(out, args.mcap_path)
    _, doc = load_run(out)
    pace_line = _pace_line(doc.get("runtime", {}).get("pace"))
    if pace_line:
        print(pace_line, file=sys.stderr if "behind" in pace_line else sys.stdout)
    return report_run(doc["summary"], scenario.operators, doc["events"], require_arrival=args.require_arrival)
