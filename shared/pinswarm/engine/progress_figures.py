"""How far a run got: per final group, the distance its centre has left to its goal, whether it has stalled,
and the goals the operators found no route to (run.json's summary; the CLI's closing lines).

* A final group is the set of live agents sharing a group id on the last recorded row. Its centre is
  their mean position (eq 13's centroid) and its goal the one in force for it: the scenario's goal, changed
  by ``goal`` events and inherited by the groups a ``split`` or ``regroup`` creates.
* It has arrived when its centre is within the arrival radius (:func:`pinswarm.arrival.arrival_radius`
  of its size) of its goal.
* It has stalled when it has not arrived and its centre has stayed within ``STALL_DISTANCE`` of where it
  ended for the last ``STALL_SECONDS`` or more (``stalled_for``: how long, in s). The thresholds are the
  operator's own for a stuck group (:mod:`pinswarm.components.operator`), measured here on the recorded
  positions, so that both models and both wirings are judged alike.
* A goal without a route is one an operator reported (event ``no_route``, or a ``plan`` event whose
  status is not ``ok``), once per group and goal.
"""

from __future__ import annotations

import numpy as np

from pinswarm.arrival import arrival_radius
from pinswarm.components.operator import STUCK_PROGRESS as STALL_DISTANCE
from pinswarm.components.operator import STUCK_SECONDS as STALL_SECONDS

__all__ = ["STALL_DISTANCE", "STALL_SECONDS", "goals_in_force", "no_route_goals", "progress_figures"]


def goals_in_force(events: list[dict], default_goal) -> dict[int, tuple[float, float]]:
    """The goal of every group id the events name, at the end of the run."""
    default = (float(default_goal[0]), float(default_goal[1]))
    goal: dict[int, tuple[float, float]] = {}
    for e in events:
        kind, g = e.get("kind"), e.get("group")
        if g is None:
            continue
        if kind == "group_created":
            goal.setdefault(int(g), default)
        elif kind == "goal" and e.get("goal") is not None:
            goal[int(g)] = (float(e["goal"][0]), float(e["goal"][1]))
        elif kind in ("split", "regroup") and e.get("new_group") is not None:
            goal[int(e["new_group"])] = goal.get(int(g), default)
    return goal


def no_route_goals(events: list[dict]) -> list[dict]:
    """``[{group, goal, tick, message}]``: the first report of each (group, goal) with no route."""
    out, seen = [], set()
    for e in events:
        failed_plan = e.get("kind") == "plan" and e.get("status") not in (None, "ok")
        if e.get("kind") != "no_route" and not failed_plan:
            continue
        goal = [float(v) for v in e.get("goal") or ()]
        key = (e.get("group"), tuple(goal))
        if key in seen:
            continue
        seen.add(key)
        out.append(
            {"group": e.get("group"), "goal": goal, "tick": int(e["tick"]), "message": e.get("message")}
        )
    return out


def progress_figures(
    t: np.ndarray, q: np.ndarray, group: np.ndarray, events: list[dict], default_goal, d: float
) -> dict:
    """``final_groups`` (one entry per final group), ``distance_left`` (m, the farthest group centre from
    its goal; None without live agents), ``stalled_groups``, ``no_route_goals``, ``stuck_events``."""
    goals = goals_in_force(events, default_goal)
    default = (float(default_goal[0]), float(default_goal[1]))
    final: list[dict] = []
    if len(t):
        last = group[-1]
        t_end = float(t[-1])
        for gid in np.unique(last[last >= 0]).tolist():
            members = np.flatnonzero(last == gid)
            centres = q[:, members, :].mean(axis=1)
            goal = np.asarray(goals.get(int(gid), default))
            left = float(np.linalg.norm(centres[-1] - goal))
            moved = np.linalg.norm(centres - centres[-1], axis=1) > STALL_DISTANCE
            since = float(t[np.flatnonzero(moved)[-1] + 1]) if moved.any() else float(t[0])
            arrived = left <= arrival_radius(len(members), d)
            final.append(
                {
                    "group": int(gid),
                    "agents": int(len(members)),
                    "centre": [float(centres[-1][0]), float(centres[-1][1])],
                    "goal": [float(goal[0]), float(goal[1])],
                    "distance_left": left,
                    "arrived": bool(arrived),
                    "stalled_for": round(t_end - since, 9),
                }
            )
    stalled = [
        {k: g[k] for k in ("group", "agents", "distance_left", "stalled_for")}
        for g in final
        if not g["arrived"] and g["stalled_for"] >= STALL_SECONDS
    ]
    return {
        "final_groups_detail": final,
        "distance_left": max((g["distance_left"] for g in final), default=None),
        "stalled_groups": stalled,
        "no_route_goals": no_route_goals(events),
        "stuck_events": sum(1 for e in events if e.get("kind") == "stuck"),
    }
