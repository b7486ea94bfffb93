"""Control commands of protocol v2, validated by the services that obey them exactly as the gateway does.

A control message (kind ``control`` on ``control/<target>``) reaches a service from whoever may publish
there, so every service checks every field before acting: integers are integers (never booleans), numbers
are finite and in range, and points are inside the map's bounds and more than r' (the planner's safe
distance, ``params.r_prime``) from every obstacle, the gateway's rule for goals and references. A command
that fails raises :class:`ProtocolError` naming the field; the bus drops, logs and counts it.

=========  ===========  ===================================================================
target     command      args
=========  ===========  ===================================================================
world      stop, pause, {}
           resume
world      step         {"ticks": 1..MAX_STEP_TICKS}
world      pace         {"factor": a finite number > 0, or nil (as fast as possible)}
monitor    goal         {"group": id >= 0 or nil (the swarm), "goal": [x, y] (a valid point),
                        "at": tick >= 0 or nil}
monitor    merge        {"groups": [a, b] (two distinct ids >= 0), "at": tick >= 0 or nil}
operator   claim        {"claimant": 1..MAX_CLAIMANT characters}
operator   release      {}
operator   reference    {"q_ref": [x, y] (a valid point)}
=========  ===========  ===================================================================
"""

from __future__ import annotations

import math
from typing import Any

from pinswarm.protocol.codec import ProtocolError
from pinswarm.protocol.messages import control_from

MAX_STEP_TICKS = 100_000
MAX_TICK = 2**62
MAX_GROUP_ID = 2**31
MAX_CLAIMANT = 64
WORLD_COMMANDS = {"stop", "pause", "resume", "step", "pace"}
MONITOR_COMMANDS = {"goal", "merge"}
OPERATOR_COMMANDS = {"claim", "release", "reference"}


def point_problem(sc, x: float, y: float, what: str = "goal") -> str | None:
    """Why (x, y) is not a valid goal or reference on scenario ``sc``'s map, or None if it is.

    Valid: finite, inside the bounds, and more than r' from every obstacle surface (a point the planner
    could never reach is refused)."""
    if not (math.isfinite(x) and math.isfinite(y)):
        return f"{what}: coordinates must be finite numbers"
    b = sc.bounds
    if not b.contains(x, y):
        return (
            f"{what}: ({x:g}, {y:g}) is outside the map bounds x in [{b.xmin:g}, {b.xmax:g}], "
            f"y in [{b.ymin:g}, {b.ymax:g}]"
        )
    if sc.obstacles.n_circles or sc.obstacles.n_walls:
        clearance = float(sc.obstacles.clearance([[x, y]])[0])
        r_prime = float(sc.params.r_prime)
        if clearance <= 0:
            return f"{what}: ({x:g}, {y:g}) is inside an obstacle"
        if clearance <= r_prime:
            return (
                f"{what}: ({x:g}, {y:g}) is {clearance:.2f} m from an obstacle; keep more than "
                f"r' = {r_prime:g} m (the planner's safe distance)"
            )
    return None


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _int_arg(args: dict, name: str, lo: int, hi: int, *, optional: bool = False) -> int | None:
    v = args.get(name)
    if v is None and optional:
        return None
    if not _is_int(v) or not lo <= v <= hi:
        nil = " or nil" if optional else ""
        raise ProtocolError(f"control.args.{name}: expected an integer in [{lo}, {hi}]{nil}")
    return v


def _point_arg(args: dict, name: str, sc) -> tuple[float, float]:
    v = args.get(name)
    if not (isinstance(v, list) and len(v) == 2 and all(_is_number(c) for c in v)):
        raise ProtocolError(f"control.args.{name}: expected [x, y], two numbers")
    x, y = float(v[0]), float(v[1])
    problem = point_problem(sc, x, y, f"control.args.{name}")
    if problem is not None:
        raise ProtocolError(problem)
    return x, y


def _command(msg: dict, allowed: set[str]) -> tuple[str, dict]:
    command, args = control_from(msg)
    if command not in allowed:
        raise ProtocolError(f"control.command: {command[:40]!r} is not one of {sorted(allowed)}")
    return command, args


def world_control(msg: dict) -> tuple[str, dict]:
    """(command, checked args) of a ``control/world`` message."""
    command, args = _command(msg, WORLD_COMMANDS)
    if command == "step":
        ticks = args.get("ticks", 1)
        return command, {"ticks": _int_arg({"ticks": ticks}, "ticks", 1, MAX_STEP_TICKS)}
    if command == "pace":
        f = args.get("factor")
        if f is not None and not (_is_number(f) and math.isfinite(f) and f > 0):
            raise ProtocolError("control.args.factor: expected a finite number > 0 or nil")
        return command, {"factor": None if f is None else float(f)}
    return command, {}


def monitor_control(msg: dict, sc) -> tuple[str, dict]:
    """(command, checked args) of a ``control/monitor`` message on scenario ``sc``'s map."""
    command, args = _command(msg, MONITOR_COMMANDS)
    at = _int_arg(args, "at", 0, MAX_TICK, optional=True)
    if command == "goal":
        group = _int_arg(args, "group", 0, MAX_GROUP_ID, optional=True)
        return command, {"group": group, "goal": _point_arg(args, "goal", sc), "at": at}
    groups = args.get("groups")
    if not (
        isinstance(groups, list)
        and len(groups) == 2
        and all(_is_int(g) and 0 <= g <= MAX_GROUP_ID for g in groups)
        and groups[0] != groups[1]
    ):
        raise ProtocolError("control.args.groups: expected [a, b], two distinct group ids")
    return command, {"groups": (groups[0], groups[1]), "at": at}


def operator_control(msg: dict, sc) -> tuple[str, dict]:
    """(command, checked args) of a ``control/operator-<o>`` message on scenario ``sc``'s map."""
    command, args = _command(msg, OPERATOR_COMMANDS)
    if command == "claim":
        who = args.get("claimant", "external")
        if not (isinstance(who, str) and 1 <= len(who) <= MAX_CLAIMANT and who.isprintable()):
            raise ProtocolError(f"control.args.claimant: expected 1-{MAX_CLAIMANT} printable characters")
        return command, {"claimant": who}
    if command == "reference":
        return command, {"q_ref": _point_arg(args, "q_ref", sc)}
    return command, {}
