"""Summary of a run, computed from the recorded arrays and events (no wall-clock content)."""

from __future__ import annotations

import numpy as np

from pinswarm.arrival import arrival_radius
from pinswarm.components import WorldState
from pinswarm.engine.progress_figures import progress_figures
from pinswarm.engine.safety_figures import safety_figures
from pinswarm.scenario import Scenario


def group_sizes(group_row: np.ndarray) -> np.ndarray:
    live = group_row[group_row >= 0]
    if len(live) == 0:
        return np.zeros(0, dtype=np.int64)
    _, counts = np.unique(live, return_counts=True)
    return counts


def _group_counts(group: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per recorded row: the number of groups and the smallest group's size (0 without live agents);
    the values of :func:`group_sizes` on every row, computed for all rows at once."""
    if group.size == 0:
        return np.zeros(len(group), dtype=np.int64), np.zeros(len(group), dtype=np.int64)
    t, n = group.shape
    ordered = np.sort(group, axis=1)
    starts = np.ones((t, n), dtype=bool)
    starts[:, 1:] = ordered[:, 1:] != ordered[:, :-1]
    starts &= ordered >= 0  # the run of -1 (failed agents) is not a group
    n_groups = starts.sum(axis=1)
    # Size of each run: distance to the next run start (or the row end).
    idx = np.where(starts, np.arange(n)[None, :], n)
    next_start = np.minimum.accumulate(idx[:, ::-1], axis=1)[:, ::-1]
    nxt = np.concatenate([next_start[:, 1:], np.full((t, 1), n)], axis=1)
    sizes = np.where(starts, nxt - np.arange(n)[None, :], n + 1)
    min_sizes = np.where(n_groups > 0, sizes.min(axis=1), 0)
    return n_groups, min_sizes


def summarize(
    scenario: Scenario, arrays: dict[str, np.ndarray], events: list[dict], final: WorldState
) -> dict:
    goal = np.asarray(scenario.goal, dtype=float)
    group = arrays["group"]
    n_groups, min_sizes = _group_counts(group)
    min_size = int(min_sizes[min_sizes > 0].min()) if (min_sizes > 0).any() else 0
    q = arrays["q"]
    live = group >= 0
    params = scenario.params
    safety = safety_figures(
        q, group, arrays["tick"], scenario.obstacles, params.d_safe, params.clearance, arrays.get("safety")
    )
    final_dist = np.linalg.norm(final.q - goal, axis=1)
    dist = np.linalg.norm(q - goal, axis=2)
    radius = arrival_radius(scenario.n_agents, params.d)
    arrived_rows = np.flatnonzero(np.all((dist <= radius) | ~live, axis=1))
    arrival = float(arrays["t"][arrived_rows[0]]) if len(arrived_rows) else None
    min_pair = _min_pair_distance(q[-1][~final.failed]) if len(q) else None
    return {
        "ticks": int(scenario.n_ticks),
        "splits": sum(1 for e in events if e["kind"] == "split"),
        "merges": sum(1 for e in events if e["kind"] == "merge"),
        "final_groups": int(n_groups[-1]) if len(n_groups) else 0,
        "pin_changes": sum(1 for e in events if e["kind"] == "pin_change"),
        "faults": sum(1 for e in events if e["kind"] == "fault"),
        "max_groups": int(n_groups.max()) if len(n_groups) else 0,
        "min_group_size": min_size,
        "n_min": int(scenario.n_agents // scenario.operators),
        "model": params.model,
        **safety,
        "final_distance_to_goal": final_dist.tolist(),
        "max_final_distance_to_goal": float(final_dist[~final.failed].max())
        if (~final.failed).any()
        else None,
        "arrival_radius": radius,
        "arrival_time": arrival,
        "arrived": arrival is not None,
        **progress_figures(arrays["t"], q, group, events, scenario.goal, params.d),
        "max_stranded": int(arrays["stranded"].sum(axis=1).max()) if len(q) else 0,
        "final_min_inter_agent_distance": min_pair,
    }


def _min_pair_distance(q: np.ndarray) -> float | None:
    if len(q) < 2:
        return None
    from scipy.spatial import cKDTree

    d, _ = cKDTree(q).query(q, k=2)
    return float(d[:, 1].min())
