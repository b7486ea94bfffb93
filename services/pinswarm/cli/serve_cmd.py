"""``pinswarm serve``: start a zenoh router and the mission-control gateway (FastAPI on uvicorn).

Missions are then created through the API (``POST /api/v1/missions``, ``pinswarm mission start``, or the
web page at ``/``). The gateway binds to 127.0.0.1 unless ``--host`` says otherwise; ``--router`` uses a
running router instead of starting one; ``--allowed-host`` adds a Host name it answers besides loopback
and ``--host`` (others get 400: docs/security-web.md). Tokens: ``--tokens FILE``, ``PINSWARM_ADMIN_TOKEN``,
``PINSWARM_OPERATOR_TOKENS``; without an admin token one is generated and printed.

Also runnable as ``python -m pinswarm.cli.serve_cmd [options]``.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import subprocess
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
    p.add_argument("--max-missions", type=int, default=4, help="live missions at once (default 4)")
    p.add_argument("--max-processes", type=int, default=64, help="service processes per mission (default 64)")
    p.add_argument(
        "--log-level", default="warning", choices=("critical", "error", "warning", "info", "debug")
    )
    p.set_defaults(handler=run)


def run(args) -> int:
    import uvicorn

    from pinswarm.gateway.app import create_app
    from pinswarm.gateway.auth import TokenError, TokenStore
    from pinswarm.gateway.missions import GatewayConfig
    from pinswarm.gateway.web_security import allowed_hosts, check_host_name
    from pinswarm.services.launcher import DEPLOY, _die_with_parent, free_port, wait_port

    if not (0 < args.port < 65536):
        raise UsageError("--port: expected 1-65535")
    if args.max_missions < 1 or args.max_processes < 4:
        raise UsageError("--max-missions must be >= 1 and --max-processes >= 4")
    try:
        hosts = allowed_hosts(args.host, [check_host_name(h) for h in args.allowed_host])
    except ValueError as exc:
        raise UsageError(str(exc)) from exc
    try:
        tokens = TokenStore.from_sources(args.tokens)
    except TokenError as exc:
        raise UsageError(str(exc)) from exc
    data_dir = Path(args.data_dir)
    data_dir.mkdir(parents=True, exist_ok=True)
    router_proc = None
    try:
        if args.router:
            endpoint = args.router
        else:
            port = args.router_port or free_port()
            endpoint = f"tcp/127.0.0.1:{port}"
            argv = [sys.executable, "-m", "pinswarm.services.router", "--listen", endpoint]
            if (DEPLOY / "router.json5").exists():
                argv += ["--zenoh-config", str(DEPLOY / "router.json5")]
            with open(data_dir / "router.log", "wb") as fh:
                router_proc = subprocess.Popen(
                    argv,
                    stdout=fh,
                    stderr=subprocess.STDOUT,
                    stdin=subprocess.DEVNULL,
                    preexec_fn=_die_with_parent,
                )
            wait_port(port)
        config = GatewayConfig(
            router=endpoint,
            data_dir=data_dir,
            tokens=tokens,
            max_missions=args.max_missions,
            max_processes=args.max_processes,
            router_proc=router_proc,
        )
        app = create_app(config, allowed_hosts=hosts)
        url = f"http://{args.host if ':' not in args.host else f'[{args.host}]'}:{args.port}/"
        print(
            f"pinswarm serve: mission control on {url} (router {endpoint}, records in {data_dir})", flush=True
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
        uvicorn.run(
            app,
            host=args.host,
            port=args.port,
            log_level=args.log_level,
            timeout_graceful_shutdown=3,
            access_log=args.log_level in ("info", "debug"),
        )
    finally:
        if router_proc is not None and router_proc.poll() is None:
            router_proc.terminate()
            try:
                router_proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                router_proc.kill()
                router_proc.wait(timeout=5)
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
