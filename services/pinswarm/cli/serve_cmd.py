"""``pinswarm serve``: start a zenoh router and the mission-control gateway (FastAPI on uvicorn).

Missions are then created through the API (``POST /api/v1/missions``, ``pinswarm mission start``, or the
web page at ``/``). The gateway binds to 127.0.0.1 unless ``--host`` says otherwise; ``--router`` uses a
running router instead of starting one. The router started accepts only the gateway's and its missions'
authenticated sessions (``pinswarm.services.credentials``; docs/threat-model.md). With ``--deploy FILE``
the missions run across the hosts of a deployment file: this command on the world host starts the
gateway and that host's router (mutual TLS to the other hosts), and ``--deploy FILE --deploy-host NAME``
on every other host runs its shards of each mission (``pinswarm.services.shard_host``; deploy/README.md).
``--allowed-host`` adds a Host name it answers besides loopback and ``--host`` (others get 400:
docs/security-web.md). Tokens: ``--tokens FILE``, ``PINSWARM_ADMIN_TOKEN``, ``PINSWARM_OPERATOR_TOKENS``;
without an admin token one is generated and printed.

Also runnable as ``python -m pinswarm.cli.serve_cmd [options]``.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from pathlib import Path

from pinswarm.cli.errors import UsageError


def register(sub) -> None:
    p = sub.add_parser(
        "serve",
        help="start the mission-control gateway (REST API, web page) and a zenoh router",
        description="Start a zenoh router on loopback and the mission-control gateway. Missions are created "
        "through the API; open the printed URL for the web page, /docs or /redoc for the API reference "
        "(both work offline). Only the Host names loopback, --host and --allowed-host are answered.",
    )
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8000, help="HTTP port (default 8000)")
    p.add_argument(
        "--allowed-host",
        action="append",
        default=[],
        metavar="NAME",
        help="a Host name the gateway answers besides localhost, 127.0.0.1, ::1 and --host (repeatable; "
        "other Host headers get 400, against DNS rebinding; '*' allows any)",
    )
    p.add_argument("--router", default=None, help="use this running zenoh router, e.g. tcp/127.0.0.1:7447")
    p.add_argument("--router-port", type=int, default=None, help="port of the router started (default: free)")
    p.add_argument(
        "--tokens", default=None, metavar="FILE", help="JSON or TOML file: admin and operator tokens"
    )
    p.add_argument(
        "--data-dir", default="runs/missions", help="where mission records go (default runs/missions)"
    )
    p.add_argument(
        "--max-missions", type=int, default=None, help="live missions at once (default: 2 per core)"
    )
    p.add_argument(
        "--max-processes",
        type=int,
        default=None,
        help="service processes per mission (default: what fits the memory, at most 64)",
    )
    p.add_argument(
        "--max-total-processes",
        type=int,
        default=None,
        help="service processes of all live missions (default: half the available memory at 100 MB each)",
    )
    p.add_argument(
        "--max-body-bytes", type=int, default=1024 * 1024, help="largest request body (default 1 MiB)"
    )
    p.add_argument(
        "--max-streams", type=int, default=None, help="event streams open at once (default: 32 per core)"
    )
    p.add_argument(
        "--max-streams-per-token", type=int, default=16, help="event streams per token (default 16)"
    )
    p.add_argument(
        "--header-timeout",
        type=float,
        default=10.0,
        help="seconds a client has to send a request's headers (default 10)",
    )
    p.add_argument(
        "--request-timeout",
        type=float,
        default=20.0,
        help="seconds a client has to send a whole request, body included; later: 408 (default 20)",
    )
    p.add_argument(
        "--max-connections",
        type=int,
        default=1024,
        help="open HTTP connections in all (default 1024; kept below the file limit); past it, and past "
        "--max-connections-per-client, only GET /healthz is served",
    )
    p.add_argument(
        "--max-connections-per-client",
        type=int,
        default=64,
        help="open HTTP connections from one client address (default 64; raise it behind a proxy)",
    )
    p.add_argument(
        "--log-level", default="warning", choices=("critical", "error", "warning", "info", "debug")
    )
    p.add_argument(
        "--deploy",
        default=None,
        metavar="FILE",
        help="run missions across the hosts of a deployment file (deploy/README.md): on the world host the "
        "gateway and the world host's router (mutual TLS to the others); with --deploy-host NAME, on "
        "another host, that host's router and its agent shards of every mission (no HTTP)",
    )
    p.add_argument(
        "--deploy-host",
        default=None,
        metavar="NAME",
        help="this host's name in the --deploy file (default: the world host)",
    )
    p.set_defaults(handler=run)


def _deployment(args):
    from pinswarm.services.deployment import DeploymentError, load_deployment
    from pinswarm.services.shard_host import deployment_shards

    if args.deploy is None:
        if args.deploy_host is not None:
            raise UsageError("--deploy-host: only with --deploy FILE")
        return None
    if args.router or args.router_port:
        raise UsageError("--router, --router-port: the --deploy file sets the router; leave them out")
    try:
        dep = load_deployment(args.deploy)
        dep.host(args.deploy_host or dep.world_host)
        deployment_shards(dep)
    except DeploymentError as exc:
        where = exc.field if exc.field.startswith("--") else f"--deploy {args.deploy}: {exc.field}"
        raise UsageError(f"{where}: {str(exc).split(': ', 1)[1]}") from exc
    return dep


def _serve_shard_host(args, dep) -> int:
    from pinswarm.services.common import Stop
    from pinswarm.services.deployment import DeploymentError
    from pinswarm.services.shard_host import ShardHost

    try:
        host = ShardHost(dep, args.deploy_host, Path(args.data_dir) / args.deploy_host)
    except DeploymentError as exc:
        raise UsageError(f"--deploy {args.deploy}: {exc}") from exc
    return host.serve(Stop())


def _data_dir(value: str) -> Path:
    """``--data-dir`` as a folder that exists (made if need be) and can be written; else bad input."""
    if not value.strip():
        raise UsageError("--data-dir: empty; give a folder (default runs/missions)")
    d = Path(value)
    if d.exists() and not d.is_dir():
        raise UsageError(f"--data-dir {d}: is an existing file, not a folder")
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--data-dir {d}: cannot create the folder ({exc.strerror})") from exc
    if not os.access(d, os.W_OK | os.X_OK):
        raise UsageError(f"--data-dir {d}: the folder is not writable")
    return d


def run(args) -> int:
    """``serve`` until SIGTERM or SIGINT, which end it like a run (exit 128 + N) after the router, the
    missions and the identity folder are gone (:class:`~pinswarm.cli.interrupt.ExitOnSignal`)."""
    from pinswarm.cli.interrupt import ExitOnSignal, Stopped

    try:
        with ExitOnSignal():
            return _run(args)
    except Stopped as stop:
        print(f"pinswarm serve: stopped by {stop.name}", file=sys.stderr, flush=True)
        return stop.exit_code


def _run(args) -> int:
    import uvicorn

    from pinswarm.gateway.app import create_app
    from pinswarm.gateway.auth import TokenError, TokenStore
    from pinswarm.gateway.http_server import install_redaction, raise_file_limit, uvicorn_options
    from pinswarm.gateway.limits import machine_limits
    from pinswarm.gateway.missions import GatewayConfig
    from pinswarm.gateway.web_security import allowed_hosts, check_host_name
    from pinswarm.services.credentials import ZenohCredentials, run_principals
    from pinswarm.services.launcher import DEPLOY, end_process, free_port, start_router_process, wait_port

    if not (0 < args.port < 65536):
        raise UsageError("--port: expected 1-65535")
    machine = machine_limits()
    for name, default in (
        ("max_missions", machine.missions),
        ("max_processes", machine.processes_per_mission),
        ("max_total_processes", machine.processes_total),
        ("max_streams", machine.streams_total),
    ):
        if getattr(args, name) is None:
            setattr(args, name, default)
    if args.max_missions < 1 or args.max_processes < 4 or args.max_total_processes < args.max_processes:
        raise UsageError(
            "--max-missions must be >= 1, --max-processes >= 4 and --max-total-processes >= --max-processes"
        )
    if args.max_body_bytes < 1024 or args.max_streams < 1 or args.max_streams_per_token < 1:
        raise UsageError("--max-body-bytes must be >= 1024, --max-streams and --max-streams-per-token >= 1")
    timeouts = (("--header-timeout", args.header_timeout), ("--request-timeout", args.request_timeout))
    for flag, value in timeouts:
        if not (0 < value <= 3600):
            raise UsageError(f"{flag}: expected seconds in (0, 3600] (got {value:g})")
    if args.max_connections < 1 or args.max_connections_per_client < 1:
        raise UsageError("--max-connections and --max-connections-per-client must be >= 1")
    try:
        hosts = allowed_hosts(args.host, [check_host_name(h) for h in args.allowed_host])
    except ValueError as exc:
        raise UsageError(str(exc)) from exc
    try:
        tokens = TokenStore.from_sources(args.tokens)
    except TokenError as exc:
        raise UsageError(str(exc)) from exc
    dep = _deployment(args)
    data_dir = _data_dir(args.data_dir)
    if dep is not None and (args.deploy_host or dep.world_host) != dep.world_host:
        return _serve_shard_host(args, dep)
    router_proc = None
    credentials = None
    try:
        if dep is not None:
            from pinswarm.services.deployment import DeploymentError
            from pinswarm.services.host_router import HostRouter
            from pinswarm.services.shard_host import serve_principals

            try:
                hub = HostRouter(dep, dep.world_host, serve_principals(dep), "*")
            except DeploymentError as exc:
                raise UsageError(f"--deploy {args.deploy}: {exc}") from exc
            router_proc = start_router_process(hub.argv(), data_dir / "router.log")
            credentials, endpoint = hub.credentials, hub.endpoint
            hub.wait_listening(alive=lambda: router_proc.poll() is None)
            links = "mutual TLS" if hub.tls else "loopback tcp, no TLS"
            print(
                f"pinswarm serve: missions across the hosts of {dep.source} (router "
                f"{dep.hosts[dep.world_host].router}, {links}); start the others with `pinswarm serve "
                f"--deploy {args.deploy} --deploy-host NAME`",
                flush=True,
            )
        elif args.router:
            endpoint = args.router
            print(
                "pinswarm serve: warning: --router: the gateway does not know that router's credentials; "
                "its sessions and the missions' connect without authentication",
                flush=True,
            )
        else:
            port = args.router_port or free_port()
            endpoint = f"tcp/127.0.0.1:{port}"
            # One principal per service a mission may have: the ACL is fixed when the router starts.
            credentials = ZenohCredentials(
                run_principals(args.max_processes, args.max_processes, recorder=True, gateway=True)
            )
            argv = ["pinswarm.services.router", "--listen", endpoint]
            if (DEPLOY / "router.json5").exists():
                argv += ["--zenoh-config", str(DEPLOY / "router.json5")]
            argv += ["--zenoh-identity", str(credentials.router_identity())]
            router_proc = start_router_process(argv, data_dir / "router.log")
            wait_port(port)
        config = GatewayConfig(
            router=endpoint,
            data_dir=data_dir,
            tokens=tokens,
            max_missions=args.max_missions,
            max_processes=args.max_processes,
            router_proc=router_proc,
            credentials=credentials,
            deployment=dep,
            max_total_processes=args.max_total_processes,
            max_body_bytes=args.max_body_bytes,
            max_streams=args.max_streams,
            max_streams_per_token=args.max_streams_per_token,
        )
        app = create_app(config, allowed_hosts=hosts)
        url = f"http://{args.host if ':' not in args.host else f'[{args.host}]'}:{args.port}/"
        print(
            f"pinswarm serve: mission control on {url} (router {endpoint}, records in {data_dir}; "
            f"at most {args.max_missions} missions, {args.max_processes} processes each, "
            f"{args.max_total_processes} in all)",
            flush=True,
        )
        if args.host not in ("127.0.0.1", "localhost", "::1"):
            print(
                "pinswarm serve: warning: bound beyond loopback; anyone who can reach it can read", flush=True
            )
            print(
                f"pinswarm serve: Host names answered: {', '.join(sorted(hosts))} (--allowed-host adds one)"
            )
        if tokens.generated:
            print(
                "pinswarm serve: generated admin token (set PINSWARM_ADMIN_TOKEN to choose one): "
                f"{tokens.admin}"
            )
            print(f"    {url}#token={tokens.admin}", flush=True)  # a fragment never reaches a server log
        file_limit = raise_file_limit()
        install_redaction()
        uvicorn.run(
            app,
            host=args.host,
            port=args.port,
            log_level=args.log_level,
            timeout_graceful_shutdown=3,
            access_log=args.log_level in ("info", "debug"),
            **uvicorn_options(
                header_timeout=args.header_timeout,
                request_timeout=args.request_timeout,
                max_connections=max(args.max_connections, args.max_streams + 64),
                per_client=args.max_connections_per_client,
                file_limit=file_limit,
            ),
        )
    finally:
        if router_proc is not None:
            end_process(router_proc)
        if credentials is not None:
            credentials.remove()
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="pinswarm")
    sub = parser.add_subparsers(dest="command", required=True)
    register(sub)
    args = parser.parse_args(["serve", *(sys.argv[1:] if argv is None else argv)])
    try:
        return int(args.handler(args) or 0)
    except UsageError as exc:
        print(f"pinswarm: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    with contextlib.suppress(KeyboardInterrupt):
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
        sys.exit(main())
