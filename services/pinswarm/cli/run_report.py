"""The closing lines of a run (``simulate`` and ``up``): groups, safety over the whole run, arrival.

A run that does not arrive says so (a warning on stderr and the ``did NOT arrive`` line, with the
distance its group centres have left), as do goals without a route and stalled groups (summary fields
``no_route_goals``, ``stalled_groups``, ``distance_left``); it still exits 0, since a run cut short on
purpose (``--duration``) is not a failed run, unless ``--require-arrival`` asks for one (exit 1).

A run whose safety figures say it was unsafe (``summary["unsafe"]``: an agent entered an obstacle or
crossed a wall, or two agents came closer than d_safe) ends with an ``UNSAFE`` line on stderr and exit
code 1, so that a script sees it without reading run.json.
"""

from __future__ import annotations

import sys

from pinswarm.cli.fmt import count, seconds
from pinswarm.cli.fmt import metres as _m

EXIT_UNSAFE = 1
EXIT_NOT_ARRIVED = 1


def summary_lines(s: dict, operators: int) -> list[str]:
    """The human-readable lines of a run summary (pinswarm.engine.summary)."""
    sep_at = (
        f" (agents {s['min_separation_pair'][0]} and {s['min_separation_pair'][1]}, tick "
        f"{s['min_separation_tick']})"
        if s.get("min_separation_pair")
        else ""
    )
    clear_at = (
        f" (agent {s['min_clearance_agent']} at {s['min_clearance_obstacle']}, "
        f"tick {s['min_clearance_tick']})"
        if s.get("min_clearance_obstacle")
        else ""
    )
    filtered = s.get("safety_filter_agent_ticks", 0)
    infeasible = s.get("safety_infeasible_agent_ticks", 0)
    off_map = (
        [
            f"  off the map: {s['off_map_agent_rows']} agent-rows outside world.bounds "
            f"(farthest {_m(s.get('max_off_map_distance'), 2)} outside)"
        ]
        if s.get("off_map_agent_rows")
        else []
    )
    return [
        f"  splits {s['splits']}, regroups {s.get('regroups', 0)}, merges {s.get('merges', 0)}, "
        f"max groups {s['max_groups']} (operators {operators}), final groups {s.get('final_groups', '?')}, "
        f"min group size {s['min_group_size']} agents (N_min {s['n_min']})",
        f"  pin changes {s.get('pin_changes', 0)}, faults {s.get('faults', 0)}",
        f"  model {s.get('model')}: min separation {_m(s.get('min_separation'))}{sep_at}, "
        f"{s.get('agent_ticks_below_d_safe', 0)} agent-ticks below d_safe = {_m(s.get('d_safe'), 2)}",
        f"  min obstacle clearance {_m(s.get('min_obstacle_clearance'))}{clear_at}, penetrations "
        f"{s['obstacle_penetrations']} agent-ticks (deepest {_m(s.get('max_penetration_depth'))}), "
        f"wall crossings {s.get('wall_crossings', 0)}",
        f"  safety filter bound {filtered} agent-ticks ({infeasible} infeasible)",
        *off_map,
        "  " + arrival_line(s),
    ]


def arrival_line(s: dict) -> str:
    """``arrived at 58.94 s ...`` or ``did NOT arrive: 18.2 m left ...``."""
    radius = _m(s.get("arrival_radius"), 1)
    farthest = _m(s.get("max_final_distance_to_goal"), 2)
    if s.get("arrival_time") is not None:
        return (
            f"arrived at {seconds(s['arrival_time'])}: every live agent within {radius} of the goal "
            f"(farthest at the end {farthest})"
        )
    return (
        f"did NOT arrive: distance left {_m(s.get('distance_left'), 2)} (group centre to goal), "
        f"farthest agent {farthest} from it (arrival radius {radius})"
    )


def unsafe_reasons(s: dict) -> list[str]:
    """Why a run was unsafe, one phrase each (empty for a safe run)."""
    if not s.get("unsafe"):
        return []
    reasons = []
    if s.get("collision"):
        reasons.append(
            f"agents {s['min_separation_pair'][0]} and {s['min_separation_pair'][1]} came "
            f"{_m(s['min_separation'])} apart at tick {s['min_separation_tick']} "
            f"(d_safe {_m(s['d_safe'], 2)})"
        )
    if s.get("obstacle_penetrations"):
        reasons.append(
            f"{s['obstacle_penetrations']} agent-ticks inside obstacles, "
            f"deepest {_m(s['max_penetration_depth'])}"
        )
    if s.get("wall_crossings"):
        reasons.append(f"{s['wall_crossings']} wall crossings")
    return reasons


def _point(p) -> str:
    return "(" + ", ".join(f"{float(v):.2f}" for v in p) + ") m" if p else "?"


def warnings_of(s: dict, events: list[dict]) -> list[str]:
    """What a user should hear about a run that is safe but did not go well: goals without a route,
    stalled groups, replanning of stuck groups, and a swarm that did not arrive."""
    from pinswarm.engine.progress_figures import STALL_DISTANCE

    out = []
    for e in s.get("no_route_goals", []):
        why = f": {e['message']}" if e.get("message") else ""
        out.append(f"no route for group {e.get('group')} to {_point(e.get('goal'))} (tick {e['tick']}){why}")
    for g in s.get("stalled_groups", []):
        out.append(
            f"group {g['group']} ({count(g['agents'], 'agent')}) stalled: its centre moved less than "
            f"{STALL_DISTANCE:g} m in the last {seconds(g['stalled_for'], 1)}, "
            f"{_m(g['distance_left'], 2)} from its goal"
        )
    stuck = s.get("stuck_events", sum(1 for e in events if e.get("kind") == "stuck"))
    if stuck:
        out.append(
            f"{count(stuck, 'time')} a group made no progress along its path and was replanned "
            "(event 'stuck')"
        )
    if s.get("arrival_time") is None and s.get("ticks"):
        far = [g for g in s.get("final_groups_detail", []) if not g.get("arrived")]
        where = "; ".join(
            f"group {g['group']} ({count(g['agents'], 'agent')}) {_m(g['distance_left'], 2)} from "
            f"{_point(g['goal'])}"
            for g in far
        )
        out.append(
            f"the swarm did not arrive: distance left {_m(s.get('distance_left'), 2)} (group centre to goal)"
            + (f": {where}" if where else "")
        )
    return out


def report_run(
    summary: dict, operators: int, events: list[dict] | None = None, *, require_arrival: bool = False
) -> int:
    """Print the closing lines (warnings on stderr); return the exit code the run deserves: 1 when
    unsafe, or with ``require_arrival`` (``--require-arrival``) when the swarm did not arrive; else 0."""
    for line in summary_lines(summary, operators):
        print(line)
    for w in warnings_of(summary, events or []):
        print(f"warning: {w}", file=sys.stderr)
    reasons = unsafe_reasons(summary)
    if reasons:
        print(f"UNSAFE run: {'; '.join(reasons)}", file=sys.stderr)
        return EXIT_UNSAFE
    if require_arrival and summary.get("arrival_time") is None:
        print("NOT ARRIVED: --require-arrival makes that a failed run", file=sys.stderr)
        return EXIT_NOT_ARRIVED
    return 0


def add_arrival_argument(p) -> None:
    p.add_argument(
        "--require-arrival",
        action="store_true",
        help="exit 1 when the swarm does not arrive (default: a warning, exit 0)",
    )
