"""Run-wide safety figures from a recorded run: closest approach, obstacle clearance, penetrations.

Every figure spans the whole recorded run, not its last tick:

* separation: the distance between two agents (failed agents included: a failed robot is still a body);
  the minimum with its tick and pair, and the agent-ticks whose nearest other agent is closer than
  ``d_safe``;
* clearance: the signed distance of a live agent to the nearest obstacle surface (negative inside a
  circle); the minimum with its tick, agent and obstacle, the agent-ticks inside an obstacle and the
  deepest penetration;
* wall crossings: a wall is a zero-thickness segment, so an agent that passes through it between two
  recorded ticks is found from the motion segment, not from the clearance.

A run is ``unsafe`` when an agent enters an obstacle or crosses a wall, or when two agents come closer
than ``d_safe`` (1e-6 m tolerance), except that a run that *starts* closer than ``d_safe`` is judged on
whether it ever got closer than its start.
"""

from __future__ import annotations

import numpy as np

from pinswarm.geometry import ObstacleSet, segment_distance

__all__ = [
    "TOLERANCE",
    "RunningSafety",
    "SafetyFigures",
    "clearance_by_obstacle",
    "nearest_neighbour",
    "safety_figures",
    "wall_crossings",
]

TOLERANCE = 1e-6  # m: a separation within this of d_safe counts as kept
_DENSE_MAX_AGENTS = 128
_CHUNK_ELEMENTS = 1 << 22


def nearest_neighbour(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per tick and agent of ``q`` (T, N, 2): the distance to the nearest other agent and its index."""
    t, n, _ = q.shape
    if n < 2:
        return np.full((t, n), np.inf), np.full((t, n), -1, dtype=np.int64)
    if n <= _DENSE_MAX_AGENTS:
        dist = np.empty((t, n))
        idx = np.empty((t, n), dtype=np.int64)
        step = max(1, _CHUNK_ELEMENTS // (n * n))
        eye = np.eye(n, dtype=bool)
        for a in range(0, t, step):
            diff = q[a : a + step, :, None, :] - q[a : a + step, None, :, :]
            d = np.sqrt(diff[..., 0] ** 2 + diff[..., 1] ** 2)
            d[:, eye] = np.inf
            idx[a : a + step] = d.argmin(axis=2)
            dist[a : a + step] = np.take_along_axis(d, idx[a : a + step, :, None], axis=2)[..., 0]
        return dist, idx
    from scipy.spatial import cKDTree

    dist = np.empty((t, n))
    idx = np.empty((t, n), dtype=np.int64)
    for k in range(t):
        d, j = cKDTree(q[k]).query(q[k], k=2)
        dist[k], idx[k] = d[:, 1], j[:, 1]
    return dist, idx


def clearance_by_obstacle(points: np.ndarray, obstacles: ObstacleSet) -> tuple[np.ndarray, np.ndarray]:
    """For points (P, 2): the signed clearance to the nearest obstacle and that obstacle's column
    (circles first, then walls); ``inf`` and -1 without obstacles. Negative inside a circle or an area
    (a filled shape, whose nearest wall is then its column)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    best = np.full(len(pts), np.inf)
    which = np.full(len(pts), -1, dtype=np.int64)
    m = obstacles.n_circles + obstacles.n_walls
    if m == 0 or len(pts) == 0:
        return best, which
    step = max(1, _CHUNK_ELEMENTS // m)
    for a in range(0, len(pts), step):
        chunk = pts[a : a + step]
        cols = []
        if obstacles.n_circles:
            diff = chunk[:, None, :] - obstacles.circle_centers[None, :, :]
            cols.append(np.sqrt(diff[..., 0] ** 2 + diff[..., 1] ** 2) - obstacles.circle_radii[None, :])
        if obstacles.n_walls:
            cols.append(segment_distance(chunk, obstacles.wall_starts, obstacles.wall_ends))
        c = np.concatenate(cols, axis=1)
        which[a : a + step] = c.argmin(axis=1)
        best[a : a + step] = c[np.arange(len(chunk)), which[a : a + step]]
        if obstacles.n_areas:  # inside a filled shape: negative, as in ObstacleSet.clearance
            inside = obstacles.inside_area(chunk).any(axis=1)
            best[a : a + step] = np.where(inside, -np.abs(best[a : a + step]), best[a : a + step])
    return best, which


def obstacle_name(obstacles: ObstacleSet, column: int) -> str | None:
    if column < 0:
        return None
    if column < obstacles.n_circles:
        return f"circle[{column}]"
    return f"wall[{column - obstacles.n_circles}]"


def wall_crossings(q: np.ndarray, live: np.ndarray, obstacles: ObstacleSet) -> np.ndarray:
    """(T-1, N) bool: the motion of a live agent from tick k to k+1 crosses a wall segment."""
    t, n, _ = q.shape
    out = np.zeros((max(t - 1, 0), n), dtype=bool)
    if obstacles.n_walls == 0 or t < 2:
        return out
    a = q[:-1].reshape(-1, 2)
    b = q[1:].reshape(-1, 2)
    moving = live[1:].reshape(-1) & live[:-1].reshape(-1)
    c, d = obstacles.wall_starts, obstacles.wall_ends

    def orient(p, r, s):  # sign of the turn p -> r -> s, (P, W)
        return np.sign(
            (r[..., 0] - p[..., 0]) * (s[..., 1] - p[..., 1])
            - (r[..., 1] - p[..., 1]) * (s[..., 0] - p[..., 0])
        )

    step = max(1, _CHUNK_ELEMENTS // max(1, obstacles.n_walls))
    flat = out.reshape(-1)
    for s in range(0, len(a), step):
        pa, pb = a[s : s + step, None, :], b[s : s + step, None, :]
        cc, dd = c[None, :, :], d[None, :, :]
        o1, o2 = orient(pa, pb, cc), orient(pa, pb, dd)
        o3, o4 = orient(cc, dd, pa), orient(cc, dd, pb)
        # A proper crossing: the wall's ends on opposite sides of the motion and the motion's ends on
        # opposite sides of the wall (touching without crossing is caught by the clearance instead).
        flat[s : s + step] = ((o1 * o2 < 0) & (o3 * o4 < 0)).any(axis=1)
    flat &= moving
    return out


def _first_min(best: tuple | None, value: float, where: tuple) -> tuple:
    """The running minimum in row-major order: the first occurrence wins, as in ``np.argmin`` over all
    rows at once (a NaN, once met, stays the minimum)."""
    if best is None or np.argmin([best[0], value]) == 1:
        return (value, where)
    return best


class SafetyFigures:
    """The run-wide safety figures of recorded rows fed in order, one chunk of rows at a time.

    The figures equal those of all rows at once (:func:`safety_figures`): minima keep their first
    occurrence, counts add up, and the motion from a chunk's last row to the next chunk's first row is
    checked for wall crossings.
    """

    def __init__(self, obstacles: ObstacleSet, d_safe: float, clearance: float):
        self.obstacles = obstacles
        self.d_safe = float(d_safe)
        self.clearance = float(clearance)
        self.sep: tuple | None = None  # (value, (tick, i, j))
        self.sep_finite = False
        self.start_sep: float | None = None
        self.below = 0
        self.cl: tuple | None = None  # (value, (tick, agent, column))
        self.cl_finite = False
        self.inside = 0
        self.deepest: float | None = None  # lowest clearance inside an obstacle
        self.below_clearance = 0
        self.crossings = 0
        self.filtered = 0
        self.infeasible = 0
        self.prev: tuple[np.ndarray, np.ndarray] | None = None  # last row's (q, live)

    def add(self, q: np.ndarray, group: np.ndarray, tick: np.ndarray, safety_modes=None) -> None:
        t, n, _ = q.shape
        if t == 0:
            return
        live = group >= 0
        sep, partner = nearest_neighbour(q)
        # A failed agent's nearest neighbour is counted from the live agent's side only.
        sep_live = np.where(live, sep, np.inf)
        if self.start_sep is None:
            self.start_sep = float(sep_live[0].min())
        if np.isfinite(sep_live).any():
            self.sep_finite = True
        k, i = np.unravel_index(int(np.argmin(sep_live)), sep_live.shape)
        self.sep = _first_min(self.sep, sep_live[k, i], (int(tick[k]), int(i), int(partner[k, i])))
        self.below += int((sep_live < self.d_safe - TOLERANCE).sum())

        cl, col = clearance_by_obstacle(q.reshape(-1, 2), self.obstacles)
        cl = np.where(live.reshape(-1), cl, np.inf)
        if np.isfinite(cl).any():
            self.cl_finite = True
        flat = int(np.argmin(cl))
        k, i = divmod(flat, n)
        self.cl = _first_min(self.cl, cl[flat], (int(tick[k]), int(i), int(col[flat])))
        inside = cl < 0.0
        self.inside += int(inside.sum())
        if inside.any():
            low = float(cl[inside].min())
            self.deepest = low if self.deepest is None else min(self.deepest, low)
        self.below_clearance += int((cl < self.clearance - TOLERANCE).sum())
        if self.prev is not None:
            q, live = np.concatenate([self.prev[0][None], q]), np.concatenate([self.prev[1][None], live])
        self.crossings += int(wall_crossings(q, live, self.obstacles).sum())
        self.prev = (q[-1].copy(), live[-1].copy())
        if safety_modes is not None and safety_modes.size:
            live_modes = np.where(group >= 0, safety_modes, 0)
            self.filtered += int((live_modes >= 2).sum())
            self.infeasible += int((live_modes == 3).sum())

    def figures(self) -> dict:
        out: dict = {"d_safe": self.d_safe, "clearance_margin": self.clearance}
        if self.sep_finite:
            value, (tick, i, j) = self.sep
            out.update(
                min_separation=float(value), min_separation_tick=tick, min_separation_pair=sorted([i, j])
            )
            start_sep = self.start_sep
        else:
            out.update(min_separation=None, min_separation_tick=None, min_separation_pair=None)
            start_sep = np.inf
        out["agent_ticks_below_d_safe"] = self.below
        out["start_min_separation"] = float(start_sep) if np.isfinite(start_sep) else None
        if self.cl_finite:
            value, (tick, i, column) = self.cl
            out.update(
                min_obstacle_clearance=float(value),
                min_clearance_tick=tick,
                min_clearance_agent=i,
                min_clearance_obstacle=obstacle_name(self.obstacles, column),
            )
        else:
            out.update(
                min_obstacle_clearance=None,
                min_clearance_tick=None,
                min_clearance_agent=None,
                min_clearance_obstacle=None,
            )
        out["obstacle_penetrations"] = self.inside
        out["max_penetration_depth"] = float(max(0.0, -self.deepest)) if self.deepest is not None else 0.0
        out["agent_ticks_below_clearance"] = self.below_clearance
        out["wall_crossings"] = self.crossings
        out["safety_filter_agent_ticks"] = self.filtered
        out["safety_infeasible_agent_ticks"] = self.infeasible
        closer_than_start = (
            out["min_separation"] is not None
            and out["min_separation"] < min(self.d_safe, start_sep) - TOLERANCE
        )
        out["collision"] = bool(closer_than_start)
        out["unsafe"] = bool(closer_than_start or out["obstacle_penetrations"] or out["wall_crossings"])
        return out


def safety_figures(
    q: np.ndarray,
    group: np.ndarray,
    tick: np.ndarray,
    obstacles: ObstacleSet,
    d_safe: float,
    clearance: float,
    safety_modes: np.ndarray | None = None,
) -> dict:
    """The run-wide safety figures of recorded positions ``q`` (T, N, 2); ``group`` (T, N) is -1 for a
    failed agent, ``tick`` (T,) the recorded tick of each row."""
    acc = SafetyFigures(obstacles, d_safe, clearance)
    acc.add(q, group, tick, safety_modes)
    return acc.figures()


class RunningSafety:
    """The run-wide safety figures kept up to date one observed state at a time (live missions).

    The same definitions as :func:`safety_figures` for the ticks seen so far: closest approach with its
    tick and pair, lowest clearance with its tick, agent and obstacle, agent-ticks below d_safe and
    inside obstacles.
    """

    def __init__(self, obstacles: ObstacleSet, d_safe: float):
        self.obstacles = obstacles
        self.d_safe = float(d_safe)
        self.min_separation: float | None = None
        self.min_separation_tick: int | None = None
        self.min_separation_pair: list[int] | None = None
        self.min_clearance: float | None = None
        self.min_clearance_tick: int | None = None
        self.min_clearance_agent: int | None = None
        self.min_clearance_obstacle: str | None = None
        self.agent_ticks_below_d_safe = 0
        self.obstacle_penetrations = 0
        self.max_penetration_depth = 0.0

    def update(self, tick: int, q: np.ndarray, failed: np.ndarray) -> None:
        q = np.asarray(q, dtype=float)
        live = ~np.asarray(failed, dtype=bool)
        sep, partner = nearest_neighbour(q[None])
        sep = np.where(live, sep[0], np.inf)
        if np.isfinite(sep).any():
            i = int(np.argmin(sep))
            if self.min_separation is None or sep[i] < self.min_separation:
                self.min_separation = float(sep[i])
                self.min_separation_tick = int(tick)
                self.min_separation_pair = sorted([i, int(partner[0, i])])
        self.agent_ticks_below_d_safe += int((sep < self.d_safe - TOLERANCE).sum())
        cl, col = clearance_by_obstacle(q, self.obstacles)
        cl = np.where(live, cl, np.inf)
        if np.isfinite(cl).any():
            i = int(np.argmin(cl))
            if self.min_clearance is None or cl[i] < self.min_clearance:
                self.min_clearance = float(cl[i])
                self.min_clearance_tick = int(tick)
                self.min_clearance_agent = i
                self.min_clearance_obstacle = obstacle_name(self.obstacles, int(col[i]))
        inside = cl < 0.0
        self.obstacle_penetrations += int(inside.sum())
        if inside.any():
            self.max_penetration_depth = max(self.max_penetration_depth, float(-cl[inside].min()))
