"""Summary of a run, computed from the recorded arrays and events (no wall-clock content)."""

from __future__ import annotations

import numpy as np

from pinswarm.arrival import arrival_radius
from pinswarm.components import WorldState
from pinswarm.engine.progress_figures import progress_figures
from pinswarm.engine.safety_figures import SafetyFigures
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


THIN_BUDGET = 4_000_000  # agent-rows the progress figures keep (memory bound of a long run)
THIN_MIN_ROWS = 200


class ThinnedRows:
    """Every ``stride``-th recorded row (by its index in the run, so any chunking keeps the same rows)
    plus the last one, the stride doubling whenever more than ``budget`` rows are kept: the rows
    :func:`pinswarm.engine.progress_figures.progress_figures` needs, in bounded memory (its stall time is
    then resolved to the stride)."""

    def __init__(self, budget: int):
        self.budget = max(2, int(budget))
        self.stride = 1
        self.index: list[int] = []
        self.t: list[float] = []
        self.q: list[np.ndarray] = []
        self.last: tuple[int, float, np.ndarray, np.ndarray] | None = None

    def add(self, first: int, t: np.ndarray, q: np.ndarray, group: np.ndarray) -> None:
        for j in range(len(t)):
            i = first + j
            if i % self.stride == 0:
                self.index.append(i)
                self.t.append(float(t[j]))
                self.q.append(q[j].copy())
                if len(self.index) > self.budget:
                    self.stride *= 2
                    keep = [k for k, idx in enumerate(self.index) if idx % self.stride == 0]
                    self.index = [self.index[k] for k in keep]
                    self.t = [self.t[k] for k in keep]
                    self.q = [self.q[k] for k in keep]
        if len(t):
            self.last = (first + len(t) - 1, float(t[-1]), q[-1].copy(), group[-1].copy())

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t, q, group): the kept rows and the last one; ``group`` holds the last row's ids (the final
        groups, which is all progress_figures reads of it)."""
        if self.last is None:
            return np.zeros(0), np.zeros((0, 0, 2)), np.zeros((0, 0), dtype=np.int64)
        i, t_last, q_last, g_last = self.last
        t, q = list(self.t), list(self.q)
        if not self.index or self.index[-1] != i:
            t.append(t_last)
            q.append(q_last)
        group = np.broadcast_to(g_last, (len(t), len(g_last)))
        return np.asarray(t), np.stack(q), group


class RunSummary:
    """The summary of a run from its recorded rows, fed in order one chunk at a time (a record streamed
    to disk keeps no whole arrays), plus its events and final state; equal to :func:`summarize` of all
    rows at once."""

    def __init__(self, scenario: Scenario):
        self.scenario = scenario
        params = scenario.params
        self.goal = np.asarray(scenario.goal, dtype=float)
        self.radius = arrival_radius(scenario.n_agents, params.d)
        self.safety = SafetyFigures(scenario.obstacles, params.d_safe, params.clearance)
        self.rows = 0
        self.max_groups = 0
        self.final_groups = 0
        self.min_size: int | None = None
        self.arrival: float | None = None
        self.max_stranded = 0
        self.off_map_rows = 0  # agent-rows of live agents outside world.bounds
        self.off_map_max = 0.0  # m: the farthest any live agent got outside them
        self.last_q: np.ndarray | None = None
        self.trail = ThinnedRows(max(THIN_MIN_ROWS, THIN_BUDGET // max(1, scenario.n_agents)))

    def add(self, arrays: dict[str, np.ndarray]) -> None:
        group, q = arrays["group"], arrays["q"]
        if len(q) == 0:
            return
        n_groups, min_sizes = _group_counts(group)
        self.max_groups = max(self.max_groups, int(n_groups.max()))
        self.final_groups = int(n_groups[-1])
        if (min_sizes > 0).any():
            low = int(min_sizes[min_sizes > 0].min())
            self.min_size = low if self.min_size is None else min(self.min_size, low)
        self.safety.add(q, group, arrays["tick"], arrays.get("safety"))
        if self.arrival is None:
            dist = np.linalg.norm(q - self.goal, axis=2)
            arrived_rows = np.flatnonzero(np.all((dist <= self.radius) | (group < 0), axis=1))
            if len(arrived_rows):
                self.arrival = float(arrays["t"][arrived_rows[0]])
        self.max_stranded = max(self.max_stranded, int(arrays["stranded"].sum(axis=1).max()))
        b = self.scenario.bounds
        outside = np.maximum.reduce(
            [
                b.xmin - q[..., 0],
                q[..., 0] - b.xmax,
                b.ymin - q[..., 1],
                q[..., 1] - b.ymax,
                np.zeros(q.shape[:2]),
            ]
        )
        outside[group < 0] = 0.0
        self.off_map_rows += int(np.count_nonzero(outside > 0.0))
        self.off_map_max = max(self.off_map_max, float(outside.max()))
        self.last_q = q[-1].copy()
        self.trail.add(self.rows, arrays["t"], q, group)
        self.rows += len(q)

    def finish(self, events: list[dict], final: WorldState) -> dict:
        if self.rows == 0:
            return {}
        sc = self.scenario
        final_dist = np.linalg.norm(final.q - self.goal, axis=1)
        return {
            "ticks": int(sc.n_ticks),
            "splits": sum(1 for e in events if e["kind"] == "split"),
            "merges": sum(1 for e in events if e["kind"] == "merge"),
            "regroups": sum(1 for e in events if e["kind"] == "regroup"),
            "final_groups": self.final_groups,
            "pin_changes": sum(1 for e in events if e["kind"] == "pin_change"),
            # every injected fault, also one at tick 0 (its agent never joins a group: no "fault" event)
            "faults": sum(1 for e in events if e["kind"] == "fault_injected"),
            "max_groups": self.max_groups,
            "min_group_size": self.min_size or 0,
            "n_min": int(sc.n_agents // sc.operators),
            "model": sc.params.model,
            **self.safety.figures(),
            "final_distance_to_goal": final_dist.tolist(),
            "max_final_distance_to_goal": float(final_dist[~final.failed].max())
            if (~final.failed).any()
            else None,
            "arrival_radius": self.radius,
            "arrival_time": self.arrival,
            "arrived": self.arrival is not None,
            **progress_figures(*self.trail.arrays(), events, sc.goal, sc.params.d),
            "max_stranded": self.max_stranded,
            "off_map_agent_rows": self.off_map_rows,
            "max_off_map_distance": self.off_map_max,
            "final_min_inter_agent_distance": _min_pair_distance(self.last_q[~final.failed]),
        }


def summarize(
    scenario: Scenario, arrays: dict[str, np.ndarray], events: list[dict], final: WorldState
) -> dict:
    """The summary of a run from all its recorded rows at once."""
    acc = RunSummary(scenario)
    acc.add(arrays)
    return acc.finish(events, final)


_DENSE_PAIRS_MAX = 64  # up to this many agents, all pairs at once (no scipy.spatial to load)


def _min_pair_distance(q: np.ndarray) -> float | None:
    if len(q) < 2:
        return None
    if len(q) <= _DENSE_PAIRS_MAX:
        # sqrt(dx² + dy²) in the k-d tree's own order of operations: bit for bit its distances
        i, j = np.triu_indices(len(q), k=1)
        d = q[j] - q[i]
        return float(np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2).min())
    from scipy.spatial import cKDTree

    d, _ = cKDTree(q).query(q, k=2)
    return float(d[:, 1].min())
