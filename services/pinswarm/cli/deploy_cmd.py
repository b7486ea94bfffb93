"""``pinswarm deploy certs``: the TLS certificates and router secrets of a multi-host deployment.

::

    pinswarm deploy certs --deploy deploy/lab.toml            # writes the file's certs folder
    pinswarm deploy certs DIR --deploy deploy/lab.toml        # or DIR (then set certs = "DIR" in the file)

Writes a CA and, per host, its router's certificate (CN ``router-<host>``, the address of its endpoint
as SubjectAltName), key, router password and generated zenoh router config
(:mod:`pinswarm.services.certs`). Copy ``DIR/<host>/`` to host ``<host>`` (deploy/README.md). Run again
after adding a host: the CA is kept, every host gets new certificates and passwords (copy them all).

Exit codes: 0 written; 2 bad input (the deployment file, a folder that cannot be written).
"""

from __future__ import annotations

from pathlib import Path

from pinswarm.cli.errors import UsageError


def register(sub) -> None:
    p = sub.add_parser(
        "deploy",
        help="prepare a multi-host deployment: TLS certificates and router configs (deploy/README.md)",
        description="Prepare the hosts of a deployment file (pinswarm up --deploy FILE --host NAME).",
    )
    cmds = p.add_subparsers(dest="deploy_command", metavar="COMMAND", required=True, parser_class=type(p))
    c = cmds.add_parser(
        "certs",
        help="make a CA and per-host router certificates, passwords and zenoh configs",
        description="Make the deployment's CA (DIR/ca.pem, DIR/ca.key: keep ca.key off the hosts) and, for "
        "every host of the file, DIR/HOST/ with the CA certificate, the router's certificate (CN "
        "router-HOST; the endpoint's address as SubjectAltName; for serving and as a client: mutual TLS) "
        "and key (0600), the router's password (router-secret.json, 0600) and the zenoh router config "
        "generated from the file (router.json5). Copy DIR/HOST/ to host HOST only. An existing CA in DIR "
        "is reused.",
    )
    c.add_argument(
        "dir",
        nargs="?",
        default=None,
        metavar="DIR",
        help="output folder (default: the file's certs field, 'certs' beside the file)",
    )
    c.add_argument("--deploy", required=True, metavar="FILE", help="the deployment file (TOML)")
    c.add_argument("--days", type=int, default=825, help="validity of the host certificates (default 825)")
    c.set_defaults(handler=certs)


def certs(args) -> int:
    from pinswarm.services.certs import write_bundle
    from pinswarm.services.deployment import DeploymentError, load_deployment

    try:
        dep = load_deployment(args.deploy)
    except DeploymentError as exc:
        where = exc.field if exc.field.startswith("--") else f"--deploy {args.deploy}: {exc.field}"
        raise UsageError(f"{where}: {str(exc).split(': ', 1)[1]}") from exc
    if not 1 <= args.days <= 3650:
        raise UsageError(f"--days: must be 1..3650, got {args.days}")
    out = Path(args.dir).resolve() if args.dir else dep.certs
    try:
        folders = write_bundle(dep, out, days=args.days)
    except OSError as exc:
        raise UsageError(f"DIR: cannot write {out}: {exc.strerror or exc}") from exc
    print(f"wrote the CA {out}/ca.pem (its key {out}/ca.key: keep it off the hosts) and:")
    for name, folder in folders.items():
        print(f"  host {name} ({dep.hosts[name].router}): {folder}/ -> copy to host {name}")
    if dep.hosts[dep.world_host].protocol == "tcp":
        print("  (the endpoints are tcp/ on loopback: no TLS is used; the passwords are)")
    if out != dep.certs:
        print(f'  the deployment file reads {dep.certs}: set certs = "{out}" in {args.deploy}')
    return 0
