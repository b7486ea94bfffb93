"""``pinswarm mission ...``: drive missions of a running gateway (``pinswarm serve``) over REST.

::

    pinswarm mission start paper-navigation --duration 60        # prints the mission id
    pinswarm mission start my.toml --seed 3                      # a scenario file (uploaded)
    pinswarm mission list                                        # a table; --json for machines
    pinswarm mission state ID [--json]
    pinswarm mission goal ID X Y [--group G]                     # whole swarm without --group
    pinswarm mission merge ID A B                                # merge groups A and B
    pinswarm mission claim ID G | release ID G | reference ID G X Y
    pinswarm mission pause ID | resume ID | step ID [--ticks N]
    pinswarm mission stop ID

The gateway is ``--url`` (default ``$PINSWARM_URL`` or http://127.0.0.1:8000); the token is read from
``--token-file FILE`` (``-`` for stdin), else ``$PINSWARM_TOKEN``, then ``$PINSWARM_ADMIN_TOKEN``;
``--token`` still works but puts the token where ``ps`` shows it to every user. ``--json`` (before or
after the sub-command) prints the API's JSON answer instead of the human-readable lines.

Exit codes: 0 done; 2 bad input: a flag or argument the CLI or the gateway rejects (HTTP 400, 404 unknown
mission or group, 422 with the field names of its details, 401/403 a missing, unknown or foreign token);
1 the action failed: the gateway could not be reached, or refused a valid request (409 conflict, 503
services not ready, 5xx).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tomllib
from pathlib import Path

from pinswarm.cli.errors import UsageError
from pinswarm.cli.fmt import metres, quantity, table
from pinswarm.cli.parser import did_you_mean

EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
BAD_INPUT_STATUSES = (400, 401, 403, 404, 422)


def _connection_flags(p, *, defaults: bool) -> None:
    """--url, --token-file, --token, --json, --timeout; on the sub-commands too (``mission list --json``),
    where they default to "not given" so that the group's value stands."""

    def dflt(value):
        return value if defaults else argparse.SUPPRESS

    p.add_argument(
        "--url", default=dflt(None), help="gateway URL (default $PINSWARM_URL or http://127.0.0.1:8000)"
    )
    p.add_argument(
        "--token-file",
        default=dflt(None),
        metavar="FILE",
        help="file holding the bearer token, - for stdin (default $PINSWARM_TOKEN, $PINSWARM_ADMIN_TOKEN)",
    )
    p.add_argument(
        "--token",
        default=dflt(None),
        help="bearer token on the command line: visible to every user in `ps`; prefer --token-file",
    )
    p.add_argument("--json", action="store_true", default=dflt(False), help="print the API's JSON answer")
    p.add_argument("--timeout", type=float, default=dflt(30.0), help="seconds per request (default 30)")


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
        epilog="Exit codes: 0 done, 1 the action failed (gateway unreachable, 409, 503, 5xx), "
        "2 bad input (a rejected flag or argument: 400, 401, 403, 404, 422).",
    )
    _connection_flags(p, defaults=True)
    ms = p.add_subparsers(dest="mission_command", metavar="SUBCOMMAND", required=True, parser_class=type(p))
    common = argparse.ArgumentParser(add_help=False)
    _connection_flags(common, defaults=False)

    def add(name: str, helptext: str):
        return ms.add_parser(name, help=helptext, description=helptext, parents=[common])

    s = add("start", "start a mission from a bundled scenario or a scenario file")
    s.add_argument("scenario", help="bundled scenario name (see `pinswarm scenarios`) or a TOML file")
    s.add_argument("--pace", default="realtime", help="fast | realtime | realtime:FACTOR (default realtime)")
    s.add_argument("--duration", type=float, default=None, help="override the duration (s)")
    s.add_argument("--seed", type=int, default=None, help="override the scenario seed (integer >= 0)")
    s.add_argument(
        "--agents-per-process",
        type=int,
        default=None,
        metavar="K",
        help="default 1 (a gateway of serve --deploy: its deployment's K)",
    )
    s.add_argument("--id", default=None, help="mission id (default: generated)")
    s.add_argument(
        "--foxglove",
        action="store_true",
        help="also serve it live on a Foxglove WebSocket server on 127.0.0.1 (URL in `mission state --json`)",
    )
    s.add_argument("--no-wait", action="store_true", help="return at once, not when its first state is in")

    add("list", "list the gateway's missions")
    for name, helptext in (
        ("show", "show one mission"),
        ("state", "the latest consistent state"),
        ("metrics", "connectivity, tracking error, pin effort, safety"),
        ("stop", "stop a mission (its record is kept)"),
        ("pause", "pause the world"),
        ("resume", "resume the world"),
    ):
        add(name, helptext).add_argument("id")
    q = add("step", "advance a paused mission")
    q.add_argument("id")
    q.add_argument("--ticks", type=int, default=1, help="ticks to advance (default 1)")

    g = add("goal", "set a goal (metres) for a group, or for the whole swarm")
    g.add_argument("id")
    g.add_argument("x", type=float, help="x of the goal (m)")
    g.add_argument("y", type=float, help="y of the goal (m)")
    g.add_argument("--group", type=int, default=None, help="group id (default: the whole swarm)")
    mg = add("merge", "merge two groups into one (the lower id keeps its operator)")
    mg.add_argument("id")
    mg.add_argument("a", type=int)
    mg.add_argument("b", type=int)
    for name, helptext in (("claim", "take a group over from its RRT operator"), ("release", "hand it back")):
        c = add(name, helptext)
        c.add_argument("id")
        c.add_argument("group", type=int)
    r = add("reference", "send the reference of a group you hold")
    r.add_argument("id")
    r.add_argument("group", type=int)
    r.add_argument("x", type=float, help="x of the reference (m)")
    r.add_argument("y", type=float, help="y of the reference (m)")
    p.set_defaults(handler=run)


def _client(args):
    from pinswarm.client import PinswarmClient

    url = args.url or os.environ.get("PINSWARM_URL") or "http://127.0.0.1:8000"
    token = read_token(args)
    return PinswarmClient(url, token=token, timeout=args.timeout)


def scenario_argument(text: str):
    """A bundled name as is, or a scenario file (TOML, or JSON of the same structure) read into the mapping
    the API takes, checked here first so that its errors name the file's fields and exit 2 before anything
    is sent."""
    from pinswarm.cli.scenario_args import load_for_cli, scenario_error
    from pinswarm.scenario import ScenarioError, bundled_names, parse_scenario
    from pinswarm.scenario.text_limits import check_json_text

    path = Path(text)
    if text in bundled_names() and not path.is_file():
        return text
    if path.suffix != ".json" or not path.is_file():
        load_for_cli(text)  # UsageError (exit 2) naming the field, or a "did you mean" for a bundled name
        mapping = tomllib.loads(path.read_text(encoding="utf-8"))
    else:
        try:
            raw = path.read_text(encoding="utf-8")
            check_json_text(raw, text)  # nesting and key length before the parse
            mapping = json.loads(raw)
            parse_scenario(mapping, source=text)
        except (ValueError, OSError) as exc:
            if isinstance(exc, ScenarioError):
                raise scenario_error(exc, text) from exc
            raise UsageError(f"{text}: not a JSON scenario ({exc})") from exc
    if not isinstance(mapping, dict):
        raise UsageError(f"{text}: a scenario is a table (mapping), not {type(mapping).__name__}")
    mapping.setdefault("scenario", {}).setdefault("name", path.stem)
    return mapping


def _check_start(args) -> None:
    if args.agents_per_process is not None and args.agents_per_process < 1:
        raise UsageError(f"--agents-per-process must be >= 1 (got {args.agents_per_process})")
    if args.seed is not None and args.seed < 0:
        raise UsageError(f"--seed must be >= 0 (got {args.seed})")
    if args.duration is not None and not args.duration > 0:
        raise UsageError(f"--duration must be a number of seconds > 0 (got {args.duration:g})")
    from pinswarm.services.pacing import parse_pace

    try:
        parse_pace(args.pace)
    except ValueError as exc:
        raise UsageError(f"--{exc}") from exc


def _field_names(exc) -> list[str]:
    """The 422's invalid fields as the user knows them (``x``, ``scenario``; no ``body.`` prefix)."""
    out = []
    for f in exc.fields:
        for prefix in ("body.", "path.", "query."):
            if f.startswith(prefix):
                f = f[len(prefix) :]
        if f and f not in out:
            out.append(f)
    return out


def _error_line(cmd: str, exc, client, args) -> str:
    if exc.status == 0:
        return f"pinswarm mission {cmd}: {exc.detail}"
    detail = exc.detail
    if exc.status == 422 and cmd == "start" and "unknown bundled scenario" in detail:
        try:
            detail += did_you_mean(args.scenario, [s.name for s in client.scenarios().scenarios])
        except Exception:  # noqa: BLE001 - a hint only
            pass
    fields = _field_names(exc)
    where = f"; invalid: {', '.join(fields)}" if fields else ""
    return f"pinswarm mission {cmd}: {detail} (HTTP {exc.status}{where})"


def exit_code_of(status: int) -> int:
    """2 for a request the gateway rejected as wrong (bad input), 1 for an action that failed."""
    return EXIT_BAD_INPUT if status in BAD_INPUT_STATUSES else EXIT_FAILED


def _print_state(st) -> None:
    print(
        f"mission {st.mission}  {st.status}{' (paused)' if st.paused else ''}  "
        f"tick {st.tick}  t = {st.time:.2f} s  {len(st.agents)} agents"
    )
    rows = []
    for g in st.groups:
        wp = f"({g.waypoint[0]:.2f}, {g.waypoint[1]:.2f})" if g.waypoint else "-"
        rows.append(
            [
                g.id,
                len(g.members),
                g.pin if g.pin >= 0 else "-",
                g.operator,
                f"({g.goal[0]:.2f}, {g.goal[1]:.2f})",
                wp,
                g.status or "-",
                g.claimed_by or "-",
            ]
        )
    print(
        table(["GROUP", "AGENTS", "PIN", "OPERATOR", "GOAL [m]", "WAYPOINT [m]", "STATUS", "HELD BY"], rows)
    )


def _print_metrics(m) -> None:
    c, s = m.connectivity, m.safety
    print(
        f"mission {m.mission}  tick {m.tick}  t = {m.time:.2f} s  {m.group_count} group(s)  "
        f"tick rate {m.tick_rate:.1f} ticks/s  dropped messages {m.dropped_messages}"
    )
    print(
        f"connectivity m_i (eq 11): max {quantity(c.max, digits=3)}, mean {quantity(c.mean, digits=3)} "
        f"(split threshold {c.threshold:g})"
    )
    print(
        f"lead group: tracking error {metres(m.tracking_error, 2)}, "
        f"pin effort {quantity(m.pin_effort, 'm/s²', 2)}"
    )
    sep = f" (agents {s.min_separation_pair[0]} and {s.min_separation_pair[1]}, tick {s.min_separation_tick})"
    clear = f" (agent {s.min_clearance_agent} at {s.min_clearance_obstacle}, tick {s.min_clearance_tick})"
    print(
        f"safety: min separation {metres(s.min_separation)}{sep if s.min_separation_pair else ''}, "
        f"{s.agent_ticks_below_d_safe} agent-ticks below d_safe = {metres(s.d_safe, 2)}"
    )
    print(
        f"        min obstacle clearance {metres(s.min_clearance)}{clear if s.min_clearance_obstacle else ''}"
        f", penetrations {s.obstacle_penetrations} agent-ticks (deepest {metres(s.max_penetration_depth)})"
    )
    rows = [
        [
            g.id,
            g.size,
            quantity(g.connectivity_max, digits=3),
            metres(g.tracking_error, 2),
            quantity(g.pin_effort, "m/s²", 2),
        ]
        for g in m.groups
    ]
    print(table(["GROUP", "AGENTS", "CONNECTIVITY MAX", "TRACKING ERROR", "PIN EFFORT"], rows))


def _print_list(missions) -> None:
    rows = []
    for m in missions:
        tick = "-" if m.tick is None else f"{m.tick}/{m.n_ticks}"
        t = "-" if m.time is None else f"{m.time:.1f}/{m.duration:g}"
        status = m.status + (" (paused)" if m.paused else "")
        rows.append([m.id, m.scenario, status, m.n_agents, tick, t, m.pace])
    if not rows:
        print("no missions (start one with `pinswarm mission start SCENARIO`)")
        return
    print(table(["ID", "SCENARIO", "STATUS", "AGENTS", "TICK", "TIME [s]", "PACE"], rows))


def _dump(out) -> str:
    if isinstance(out, list):
        return json.dumps([m.model_dump(mode="json") for m in out], indent=1)
    return out.model_dump_json(indent=1)


def run(args) -> int:
    from pinswarm.client import ApiError

    cmd = args.mission_command
    scenario = None
    for name in ("x", "y"):
        value = getattr(args, name, None)
        if value is not None and not math.isfinite(value):
            raise UsageError(f"{name.upper()} must be a finite number of metres (got {value:g})")
    if cmd == "start":
        _check_start(args)
        scenario = scenario_argument(args.scenario)
    with _client(args) as c:
        try:
            out, text = _call(c, cmd, args, scenario)
        except ApiError as exc:
            print(_error_line(cmd, exc, c, args), file=sys.stderr)
            return exit_code_of(exc.status)
    if args.json:
        print(_dump(out))
    elif callable(text):
        text(out)
    else:
        print(text)
    return 0


def _call(c, cmd: str, args, scenario):
    """(the API's answer, its human-readable text or a function that prints it)."""
    if cmd == "start":
        out = c.start_mission(
            scenario,
            pace=args.pace,
            duration=args.duration,
            seed=args.seed,
            agents_per_process=args.agents_per_process,
            id=args.id,
            wait=None if args.no_wait else max(60.0, args.timeout),
            foxglove=args.foxglove,
        )
        return out, f"{out.id}"
    if cmd == "list":
        return c.missions(), _print_list
    if cmd == "show":
        out = c.mission(args.id)
        tick = "-" if out.tick is None else out.tick
        return out, (
            f"{out.id}: {out.scenario}, {out.status}, {out.n_agents} agents, tick {tick}/{out.n_ticks} "
            f"({out.duration:g} s at dt = {out.dt:g} s), pace {out.pace}, record {out.record}"
        )
    if cmd == "state":
        return c.state(args.id), _print_state
    if cmd == "metrics":
        return c.metrics(args.id), _print_metrics
    if cmd == "stop":
        out = c.stop_mission(args.id)
        return out, f"{out.id}: {out.status}; record in {out.record}"
    if cmd in ("pause", "resume"):
        out = getattr(c, cmd)(args.id)
        return out, f"{out.mission}: {cmd} sent at tick {out.tick}"
    if cmd == "step":
        if args.ticks < 1:
            raise UsageError(f"--ticks must be >= 1 (got {args.ticks})")
        out = c.step(args.id, args.ticks)
        return out, f"{out.mission}: step {args.ticks} sent at tick {out.tick}"
    if cmd == "goal":
        out = c.set_goal(args.id, args.x, args.y, group=args.group)
        who = "the whole swarm" if out.group is None else f"group {out.group}"
        return out, f"goal ({out.goal[0]:g}, {out.goal[1]:g}) m for {who} from tick {out.effective_tick}"
    if cmd == "merge":
        out = c.merge(args.id, args.a, args.b)
        a, b = out.groups
        return out, f"merge of groups {a} and {b} decided for tick {out.effective_tick}"
    if cmd == "claim":
        out = c.claim(args.id, args.group)
        return out, (
            f"group {out.group} (operator {out.operator}) held by {out.claimant} since tick {out.since_tick}"
        )
    if cmd == "release":
        out = c.release(args.id, args.group)
        return out, f"group {out.group} handed back to operator {out.operator}"
    if cmd == "reference":
        out = c.reference(args.id, args.group, args.x, args.y)
        return out, f"reference ({out.reference[0]:g}, {out.reference[1]:g}) m for group {out.group}"
    raise UsageError(f"unknown mission command {cmd!r}")  # pragma: no cover - argparse restricts them
