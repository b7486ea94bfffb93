"""``pinswarm up SCENARIO --deploy FILE --host NAME``: start one host's share of a multi-host run.

The deployment file (:mod:`pinswarm.services.deployment`) names the hosts, their router endpoints and
what runs where; this command starts this host's router and services
(:class:`~pinswarm.services.host_launch.HostLauncher`). The host running the world coordinates the
start (a bounded wait for every other host's services) and reports the whole run, as ``pinswarm up``
does; the other hosts wait (bounded) for the world, run their share and exit when the world leaves.

Exit codes: 0 run complete, 1 run failed (a host missing or late, the world failed), 2 bad input (the
deployment file, the host name, the shards not matching the scenario).
"""

from __future__ import annotations

import signal
import sys
import time

from pinswarm.cli.errors import UsageError
from pinswarm.cli.run_folder import out_or_default


def add_deploy_arguments(p) -> None:
    p.add_argument(
        "--deploy",
        default=None,
        metavar="FILE",
        help="deployment file (TOML: hosts, routers, what runs where; deploy/README.md): start only the "
        "share of --host",
    )
    p.add_argument("--host", default=None, metavar="NAME", help="this host's name in the --deploy file")


def link_security(launcher) -> str:
    """One line on how this host's links are secured (printed at start)."""
    if launcher.tls:
        return (
            f"links between hosts: mutual TLS on {launcher.host.router} (certificates of "
            f"{launcher.bundle.folder}); this host's services on loopback {launcher.endpoint()}; every "
            "session authenticated, writes held to the router ACL"
        )
    return (
        f"links on loopback only ({launcher.host.router}): no TLS (no link leaves this machine); every "
        "session authenticated, writes held to the router ACL"
    )


def run_host(args, scenario, pace) -> int:
    from pinswarm.cli.run_report import report_run
    from pinswarm.record import load_run
    from pinswarm.services.deployment import DeploymentError, load_deployment
    from pinswarm.services.host_launch import HostLauncher

    if args.host is None:
        raise UsageError("--host: required with --deploy (which host of the file this is)")
    for flag, value, default in (
        ("--topology", args.topology, "single"),
        ("--port", args.port, None),
        ("--run-id", args.run_id, None),
        ("--agents-per-process", args.agents_per_process, None),
        ("--keep-running", args.keep_running, False),
    ):
        if value != default:
            raise UsageError(f"{flag}: the --deploy file sets it; leave it out")
    try:
        dep = load_deployment(args.deploy)
        launcher = HostLauncher(
            scenario,
            out_or_default(args.out, f"runs/{scenario.name}-{args.host}"),
            pace_factor=pace,
            tick_timeout=args.tick_timeout,
            deployment=dep,
            host_name=args.host,
        )
    except DeploymentError as exc:
        where = exc.field if exc.field.startswith("--") else f"--deploy {args.deploy}: {exc.field}"
        raise UsageError(f"{where}: {str(exc).split(': ', 1)[1]}") from exc
    out = launcher.out

    def on_signal(signum, frame):
        if launcher.is_world_host:
            launcher.stop_world()
        else:
            launcher.stopping = True

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGTERM, signal.SIGINT)}
    started = time.perf_counter()
    code, died, error = 1, [], None
    try:
        try:
            launcher.start_routers()
        except TimeoutError as exc:
            error = f"{exc}: is {launcher.host.router} an address of this host, and the port free?"
        if error is None:
            launcher.start_services()
            launcher.write_manifest()
            mine = launcher.shards_by_host[args.host]
            print(
                f"pinswarm up: host {args.host} of run {dep.run_id} on {launcher.host.router}: "
                f"{', '.join(launcher.host.services) or 'no services'}; "
                f"shards {mine if mine else 'none'}; {len(launcher.children)} processes",
                file=sys.stderr,
            )
            print(f"pinswarm up: {link_security(launcher)}", file=sys.stderr)
            try:
                launcher.open_watch()
            except Exception as exc:  # zenoh.ZError: this host's router is not there
                error = f"cannot reach this host's router {launcher.endpoint()}: {exc}"
            else:
                error = launcher.wait_for_hosts(launcher.watch)
        if error is None and launcher.is_world_host:
            code, died = launcher.supervise()
        elif error is None:
            died = launcher.supervise_share(grace=max(30.0, 3 * args.tick_timeout))
            code = 0
    finally:
        if launcher.watch is not None:
            launcher.watch.close()
        if error is not None and launcher.is_world_host and launcher.children:
            launcher.stop_world()
        launcher.shutdown()
        drops = launcher.merge_exit_reports()
        for s, h in previous.items():
            signal.signal(s, h)
    wall = time.perf_counter() - started
    if error is not None:
        print(f"pinswarm up: host {args.host}: {error}", file=sys.stderr)
        return 1
    if not launcher.is_world_host:
        print(
            f"host {args.host}: share of run {dep.run_id} ended after {wall:.1f} s"
            + (f"; processes that died: {', '.join(died)}" if died else "")
        )
        return 0
    if code != 0:
        print(
            f"pinswarm up: run failed (world exit code {code}); died: {', '.join(died) or 'none'}",
            file=sys.stderr,
        )
        return 1
    hosts = ", ".join(f"{h} {launcher.shards_by_host[h]}" for h in dep.hosts)
    print(
        f"{scenario.name}: {scenario.n_ticks} ticks over {len(dep.hosts)} hosts (shards: {hosts}) in "
        f"{wall:.2f} s ({scenario.n_ticks / wall:.0f} ticks/s incl. start-up); wrote {out}/run.npz and "
        f"{out}/run.json"
    )
    if died:
        print(f"  processes that died during the run: {', '.join(died)}")
    if sum(drops.values()):
        print(f"  dropped messages on this host: {drops}")
    _, doc = load_run(out)
    events = doc.get("runtime", {}).get("process_events", [])
    lost = sorted(
        (e for e in events if e.get("kind") == "process_died"), key=lambda e: (e["tick"], e["service"])
    )
    if lost:
        where = {f"agent-{s}": h for h, shards in launcher.shards_by_host.items() for s in shards}
        print(
            "  failed over: "
            + ", ".join(
                f"{e['service']} (host {where.get(e['service'], '?')}, tick {e['tick']})" for e in lost
            )
        )
    return report_run(doc["summary"], scenario.operators, doc["events"])
