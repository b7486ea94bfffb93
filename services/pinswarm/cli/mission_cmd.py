"""``pinswarm mission ...``: drive missions of a running gateway (``pinswarm serve``) over REST.

::

    pinswarm mission start paper-navigation --duration 60        # prints the mission id
    pinswarm mission list
    pinswarm mission state ID [--json]
    pinswarm mission goal ID X Y [--group G]                     # whole swarm without --group
    pinswarm mission merge ID A B                                # merge groups A and B
    pinswarm mission claim ID G | release ID G | reference ID G X Y
    pinswarm mission pause ID | resume ID | step ID [--ticks N]
    pinswarm mission stop ID

The gateway is ``--url`` (default ``$PINSWARM_URL`` or http://127.0.0.1:8000); the token is read from
``--token-file FILE`` (``-`` for stdin), else ``$PINSWARM_TOKEN``, then ``$PINSWARM_ADMIN_TOKEN``;
``--token`` still works but puts the token where ``ps`` shows it to every user. Exit codes: 0 done, 1 the
API refused (its detail is printed), 2 bad input.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from pinswarm.cli.errors import UsageError


def read_token(args) -> str | None:
    """The bearer token: --token-file (``-`` = stdin), --token, $PINSWARM_TOKEN, $PINSWARM_ADMIN_TOKEN."""
    if args.token_file:
        try:
            text = sys.stdin.readline() if args.token_file == "-" else Path(args.token_file).read_text()
        except OSError as exc:
            raise UsageError(f"--token-file: {exc}") from None
        token = text.strip().split("\n", 1)[0].strip()
        if not token:
            raise UsageError(f"--token-file: {args.token_file} holds no token")
        return token
    if args.token:
        print(
            "pinswarm: warning: --token is visible to every user in `ps`; use --token-file", file=sys.stderr
        )
        return args.token
    return os.environ.get("PINSWARM_TOKEN") or os.environ.get("PINSWARM_ADMIN_TOKEN")


def register(sub) -> None:
    p = sub.add_parser(
        "mission",
        help="drive missions of a running gateway (start, list, state, goal, claim, release, stop)",
        description="Talk to a mission-control gateway (`pinswarm serve`) over its REST API.",
    )
    p.add_argument("--url", default=None, help="gateway URL (default $PINSWARM_URL or http://127.0.0.1:8000)")
    p.add_argument(
        "--token-file",
        default=None,
        metavar="FILE",
        help="file holding the bearer token (default: $PINSWARM_TOKEN, then $PINSWARM_ADMIN_TOKEN)",
    )
    p.add_argument(
        "--token",
        default=None,
        help="bearer token on the command line: visible to every user in `ps`; prefer --token-file",
    )
    p.add_argument("--json", action="store_true", help="print the API's JSON answer")
    p.add_argument("--timeout", type=float, default=30.0, help="seconds per request (default 30)")
    ms = p.add_subparsers(dest="mission_command", required=True, parser_class=type(p))

    s = ms.add_parser("start", help="start a mission from a bundled scenario")
    s.add_argument("scenario", help="bundled scenario name (see `pinswarm scenarios`)")
    s.add_argument("--pace", default="realtime", help="fast | realtime | realtime:FACTOR (default realtime)")
    s.add_argument("--duration", type=float, default=None, help="override the duration (s)")
    s.add_argument("--seed", type=int, default=None)
    s.add_argument("--agents-per-process", type=int, default=1, metavar="K")
    s.add_argument("--id", default=None, help="mission id (default: generated)")
    s.add_argument("--no-wait", action="store_true", help="return at once, not when its first state is in")

    ms.add_parser("list", help="list the gateway's missions")
    for name, helptext in (
        ("show", "show one mission"),
        ("state", "the latest consistent state"),
        ("metrics", "connectivity, tracking error, pin effort"),
        ("stop", "stop a mission (its record is kept)"),
        ("pause", "pause the world"),
        ("resume", "resume the world"),
    ):
        q = ms.add_parser(name, help=helptext)
        q.add_argument("id")
    q = ms.add_parser("step", help="advance a paused mission")
    q.add_argument("id")
    q.add_argument("--ticks", type=int, default=1)

    g = ms.add_parser("goal", help="set a goal (metres) for a group, or for the whole swarm")
    g.add_argument("id")
    g.add_argument("x", type=float)
    g.add_argument("y", type=float)
    g.add_argument("--group", type=int, default=None, help="group id (default: the whole swarm)")
    mg = ms.add_parser("merge", help="merge two groups into one (the lower id keeps its operator)")
    mg.add_argument("id")
    mg.add_argument("a", type=int)
    mg.add_argument("b", type=int)
    for name, helptext in (("claim", "take a group over from its RRT operator"), ("release", "hand it back")):
        c = ms.add_parser(name, help=helptext)
        c.add_argument("id")
        c.add_argument("group", type=int)
    r = ms.add_parser("reference", help="send the reference of a group you hold")
    r.add_argument("id")
    r.add_argument("group", type=int)
    r.add_argument("x", type=float)
    r.add_argument("y", type=float)
    p.set_defaults(handler=run)


def _client(args):
    from pinswarm.client import PinswarmClient

    url = args.url or os.environ.get("PINSWARM_URL") or "http://127.0.0.1:8000"
    token = read_token(args)
    return PinswarmClient(url, token=token, timeout=args.timeout)


def _print_state(st) -> None:
    print(
        f"mission {st.mission}  {st.status}{' (paused)' if st.paused else ''}  "
        f"tick {st.tick}  t = {st.time:.2f} s"
    )
    for g in st.groups:
        wp = f"({g.waypoint[0]:.2f}, {g.waypoint[1]:.2f})" if g.waypoint else "-"
        held = f"  held by {g.claimed_by}" if g.claimed_by else ""
        print(
            f"  group {g.id}: {len(g.members)} agents, pin {g.pin}, operator {g.operator}, "
            f"goal ({g.goal[0]:.2f}, {g.goal[1]:.2f}), waypoint {wp} [{g.status}]{held}"
        )


def run(args) -> int:
    from pinswarm.client import ApiError

    cmd = args.mission_command
    if cmd == "start" and args.agents_per_process < 1:
        raise UsageError("--agents-per-process: must be >= 1")
    with _client(args) as c:
        try:
            if cmd == "start":
                out = c.start_mission(
                    args.scenario,
                    pace=args.pace,
                    duration=args.duration,
                    seed=args.seed,
                    agents_per_process=args.agents_per_process,
                    id=args.id,
                    wait=None if args.no_wait else max(60.0, args.timeout),
                )
                text = f"{out.id}"
            elif cmd == "list":
                out = c.missions()
                if args.json:
                    print(json.dumps([m.model_dump(mode="json") for m in out], indent=1))
                    return 0
                for m in out:
                    tick = "-" if m.tick is None else f"{m.tick}/{m.n_ticks}"
                    print(f"{m.id:<24} {m.scenario:<22} {m.status:<9} tick {tick:<12} {m.pace}")
                return 0
            elif cmd == "show":
                out = c.mission(args.id)
                text = (
                    f"{out.id}: {out.scenario}, {out.status}, tick {out.tick}/{out.n_ticks}, "
                    f"record {out.record}"
                )
            elif cmd == "state":
                out = c.state(args.id)
                if not args.json:
                    _print_state(out)
                    return 0
            elif cmd == "metrics":
                out = c.metrics(args.id)
                text = out.model_dump_json(indent=1)
            elif cmd == "stop":
                out = c.stop_mission(args.id)
                text = f"{out.id}: {out.status}; record in {out.record}"
            elif cmd in ("pause", "resume"):
                out = getattr(c, cmd)(args.id)
                text = f"{out.mission}: {cmd} sent at tick {out.tick}"
            elif cmd == "step":
                out = c.step(args.id, args.ticks)
                text = f"{out.mission}: step {args.ticks} sent at tick {out.tick}"
            elif cmd == "goal":
                out = c.set_goal(args.id, args.x, args.y, group=args.group)
                who = "the whole swarm" if out.group is None else f"group {out.group}"
                text = f"goal ({out.goal[0]:g}, {out.goal[1]:g}) for {who} from tick {out.effective_tick}"
            elif cmd == "merge":
                out = c.merge(args.id, args.a, args.b)
                a, b = out.groups
                text = f"merge of groups {a} and {b} decided for tick {out.effective_tick}"
            elif cmd == "claim":
                out = c.claim(args.id, args.group)
                text = (
                    f"group {out.group} (operator {out.operator}) held by {out.claimant} "
                    f"since tick {out.since_tick}"
                )
            elif cmd == "release":
                out = c.release(args.id, args.group)
                text = f"group {out.group} handed back to operator {out.operator}"
            elif cmd == "reference":
                out = c.reference(args.id, args.group, args.x, args.y)
                text = f"reference ({out.reference[0]:g}, {out.reference[1]:g}) for group {out.group}"
            else:  # pragma: no cover - argparse restricts the choices
                raise UsageError(f"unknown mission command {cmd!r}")
        except ApiError as exc:
            print(f"pinswarm mission {cmd}: {exc.detail} (HTTP {exc.status})", file=sys.stderr)
            return 1
    print(out.model_dump_json(indent=1) if args.json else text)
    return 0
