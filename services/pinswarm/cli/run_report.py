"""The closing lines of a run (``simulate`` and ``up``): groups, safety over the whole run, arrival.

A run whose safety figures say it was unsafe (``summary["unsafe"]``: an agent entered an obstacle or
crossed a wall, or two agents came closer than d_safe) ends with an ``UNSAFE`` line on stderr and exit
code 1, so that a script sees it without reading run.json.
"""

from __future__ import annotations

import sys

EXIT_UNSAFE = 1


def _m(value, digits: int = 3) -> str:
    return "n/a" if value is None else f"{value:.{digits}f} m"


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
    arrival = "not reached" if s.get("arrival_time") is None else f"{s['arrival_time']:.2f} s"
    filtered = s.get("safety_filter_agent_ticks", 0)
    infeasible = s.get("safety_infeasible_agent_ticks", 0)
    return [
        f"  splits {s['splits']}, max groups {s['max_groups']} (operators {operators}), "
        f"min group size {s['min_group_size']} (N_min {s['n_min']})",
        f"  model {s.get('model')}: min separation {_m(s.get('min_separation'))}{sep_at}, "
        f"{s.get('agent_ticks_below_d_safe', 0)} agent-ticks below d_safe = {_m(s.get('d_safe'), 2)}",
        f"  min obstacle clearance {_m(s.get('min_obstacle_clearance'))}{clear_at}, penetrations "
        f"{s['obstacle_penetrations']} agent-ticks (deepest {_m(s.get('max_penetration_depth'))}), "
        f"wall crossings {s.get('wall_crossings', 0)}",
        f"  safety filter bound {filtered} agent-ticks ({infeasible} infeasible)",
        f"  max final distance to goal {_m(s.get('max_final_distance_to_goal'))}, arrival "
        f"(all live agents within {_m(s.get('arrival_radius'), 1)}) {arrival}",
    ]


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


def warnings_of(s: dict, events: list[dict]) -> list[str]:
    """What a user should hear about a run that is safe but did not go well."""
    out = []
    no_route = [e for e in events if e.get("kind") == "no_route"]
    for e in no_route:
        out.append(
            f"no route for group {e.get('group')} to {e.get('goal')} (tick {e['tick']}): {e.get('message')}"
        )
    stuck = sum(1 for e in events if e.get("kind") == "stuck")
    if stuck:
        out.append(f"{stuck} times a group made no progress along its path and was replanned (event 'stuck')")
    if s.get("arrival_time") is None:
        out.append(
            "the swarm did not arrive: the farthest live agent ended "
            f"{_m(s.get('max_final_distance_to_goal'))} from the goal "
            f"(arrival radius {_m(s.get('arrival_radius'), 1)})"
        )
    return out


def report_run(summary: dict, operators: int, events: list[dict] | None = None) -> int:
    """Print the closing lines (warnings on stderr); return the exit code the run deserves (0, or 1 when
    unsafe)."""
    for line in summary_lines(summary, operators):
        print(line)
    for w in warnings_of(summary, events or []):
        print(f"warning: {w}", file=sys.stderr)
    reasons = unsafe_reasons(summary)
    if reasons:
        print(f"UNSAFE run: {'; '.join(reasons)}", file=sys.stderr)
        return EXIT_UNSAFE
    return 0
