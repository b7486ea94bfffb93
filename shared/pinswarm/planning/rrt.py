"""Our own RRT (Algorithm 1 of the paper), RRT-Connect and RRT*, numpy-vectorised and fully deterministic.

Algorithm 1, as implemented by :func:`rrt`:

1. the tree is initialised at ``q_init`` (the start);
2. each iteration draws ``q_rand``: the goal with probability ``goal_bias``, else uniform in the bounds;
3. ``q_near`` is the nearest vertex (vectorised over the tree, lowest index on ties);
4. ``q_new`` is ``q_near`` moved by at most ``step`` (Δq) towards ``q_rand``;
5. if the motion ``q_near -> q_new`` is collision-free (exact segment test, :mod:`.collision`),
   ``q_new`` is added with the edge ``(q_near, q_new)``;
6. the search stops as soon as a new vertex within ``connect_radius`` of the goal can connect to the
   goal by a straight collision-free segment (with ``connect_radius = step`` this is the paper's
   "leaf gets close to the goal"; the default ``inf`` tries the straight connection from every new
   vertex), and the branch root -> vertex -> goal is returned.

Termination is by iteration count only (``max_iterations`` samples); a wall-clock ``time_limit`` is an
optional safety net that, when hit, reports ``status="timeout"`` and *no* path, never a different one.
Every random number comes from :class:`.sampling.UniformStream` over ``PCG64(seed)`` (three uniforms per
iteration, whatever the variant), and the arithmetic is elementwise IEEE (no transcendental functions),
so the same inputs and seed give the same path bit for bit on any machine.

Iterations are counted as samples drawn. Each function first tries the straight segment start -> goal
(0 iterations when it is free).

:func:`rrt` optionally continues after step 6 (``refine > 0``, what :func:`.planner.plan` uses by
default): the informed refinement of :mod:`.refine` replaces the first branch by the shortest route
through a visibility graph over the tree and extra obstacle-boundary samples, drawn from the same
stream. It is bounded, vectorised work after the loop, so the search itself is still Algorithm 1.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .collision import CollisionChecker
from .path import path_length, shortcut_indices
from .refine import boundary_samples, graph_nodes, shortest_visible_path
from .sampling import UniformStream, make_generator
from .tree import Tree

__all__ = ["SearchResult", "rrt", "rrt_connect", "rrt_star"]

_CHECK_CLOCK_EVERY = 64


@dataclass(frozen=True, eq=False)
class SearchResult:
    """Outcome of one tree search.

    ``path`` is (L, 2) from exactly the start to exactly the goal (every consecutive segment exactly
    collision-free), or ``None``. ``status`` is ``"found"``, ``"exhausted"`` (iteration budget used up)
    or ``"timeout"`` (wall-clock safety net hit). ``iterations`` counts samples drawn; ``tree_size``
    the vertices of all trees.
    """

    path: np.ndarray | None
    iterations: int
    tree_size: int
    status: str


class _Clock:
    """Optional wall-clock safety net, polled every few iterations."""

    def __init__(self, time_limit: float | None):
        self._deadline = None if time_limit is None else time.monotonic() + float(time_limit)

    def expired(self, iteration: int) -> bool:
        if self._deadline is None or iteration % _CHECK_CLOCK_EVERY:
            return False
        return time.monotonic() > self._deadline


def _finish(branch: np.ndarray, goal: tuple[float, float]) -> np.ndarray:
    """Append the goal to a branch unless its last vertex already is the goal."""
    g = np.array([goal], dtype=float)
    if branch[-1, 0] == g[0, 0] and branch[-1, 1] == g[0, 1]:
        return branch.copy()
    return np.vstack([branch, g])


def _sample(row: np.ndarray, checker: CollisionChecker, goal, goal_bias: float) -> tuple[float, float]:
    """``q_rand`` from one row of three uniforms: (bias coin, x, y)."""
    if row[0] < goal_bias:
        return goal
    b = checker.bounds
    return (b.xmin + float(row[1]) * (b.xmax - b.xmin), b.ymin + float(row[2]) * (b.ymax - b.ymin))


def _steer(nx: float, ny: float, sx: float, sy: float, d2: float, step: float) -> tuple[float, float]:
    """Move from (nx, ny) towards (sx, sy) by at most ``step``."""
    if d2 <= step * step:
        return sx, sy
    scale = step / math.sqrt(d2)
    return nx + (sx - nx) * scale, ny + (sy - ny) * scale


def _seg_ok(checker: CollisionChecker, ax: float, ay: float, bx: float, by: float) -> bool:
    return checker.segment_valid((ax, ay), (bx, by))


def _validate(step: float, goal_bias: float, max_iterations: int) -> None:
    if not (step > 0.0 and math.isfinite(step)):
        raise ValueError(f"step must be a positive finite number, got {step!r}")
    if not 0.0 <= goal_bias <= 1.0:
        raise ValueError(f"goal_bias must lie in [0, 1], got {goal_bias!r}")
    if max_iterations < 0:
        raise ValueError(f"max_iterations must be >= 0, got {max_iterations!r}")


def rrt(
    start,
    goal,
    checker: CollisionChecker,
    *,
    seed: int,
    step: float = 0.5,
    goal_bias: float = 0.05,
    max_iterations: int = 20000,
    connect_radius: float = math.inf,
    refine: float = 0.0,
    time_limit: float | None = None,
) -> SearchResult:
    """Algorithm 1 (see the module docstring). ``start`` and ``goal`` must be valid points.

    ``refine`` (>= 0): after the first solution, found after ``k`` samples, run the informed
    refinement of :mod:`.refine` with ``ceil(refine * k)`` pairs of extra draws (within
    ``max_iterations`` samples in all) and return its path, never longer than the shortcut first
    solution. ``0`` (the default here) returns the first solution, exactly as Algorithm 1 does.
    """
    _validate(step, goal_bias, max_iterations)
    if not (refine >= 0.0 and math.isfinite(refine)):
        raise ValueError(f"refine must be a finite number >= 0, got {refine!r}")
    start = (float(start[0]), float(start[1]))
    goal = (float(goal[0]), float(goal[1]))
    gx, gy = goal
    r2 = connect_radius * connect_radius if math.isfinite(connect_radius) else math.inf
    tree = Tree(start, min(max_iterations, 4096) + 1)

    def near_goal(x: float, y: float) -> bool:
        return (x - gx) * (x - gx) + (y - gy) * (y - gy) <= r2

    if near_goal(*start) and _seg_ok(checker, *start, gx, gy):
        return SearchResult(_finish(tree.branch(0), goal), 0, 1, "found")
    stream = UniformStream(make_generator(seed), 3)
    clock = _Clock(time_limit)
    for it in range(1, max_iterations + 1):
        if clock.expired(it):
            return SearchResult(None, it - 1, tree.size, "timeout")
        sx, sy = _sample(stream.next_row(), checker, goal, goal_bias)
        i_near, d2 = tree.nearest(sx, sy)
        if d2 == 0.0:
            continue
        nx, ny = tree.point(i_near)
        qx, qy = _steer(nx, ny, sx, sy, d2, step)
        if not _seg_ok(checker, nx, ny, qx, qy):
            continue
        i_new = tree.add(qx, qy, i_near)
        if near_goal(qx, qy) and _seg_ok(checker, qx, qy, gx, gy):
            if refine > 0.0:
                extra = math.ceil(refine * it)
                return _refine(tree, i_new, it, extra, max_iterations, goal, checker, stream)
            return SearchResult(_finish(tree.branch(i_new), goal), it, tree.size, "found")
    return SearchResult(None, max_iterations, tree.size, "exhausted")


def _refine(
    tree: Tree,
    leaf: int,
    it: int,
    extra: int,
    max_iterations: int,
    goal: tuple[float, float],
    checker: CollisionChecker,
    stream: UniformStream,
) -> SearchResult:
    """The informed refinement of :mod:`.refine` after Algorithm 1's first solution at ``leaf``."""
    first = _finish(tree.branch(leaf), goal)
    keep = shortcut_indices(first, checker)
    if len(keep) <= 2:
        return SearchResult(first[keep], it, tree.size, "found")  # already the straight segment
    branch = tree.branch_indices(leaf)
    route = [branch[k] for k in keep[:-1]]  # tree vertices of the shortcut solution (goal excluded)
    bound = path_length(first[keep])
    pairs = min(extra, (max_iterations - it) // 2)
    samples = boundary_samples(stream.next_rows(2 * pairs), checker)
    nodes, path_route = graph_nodes(tree.points(), samples, route, tree.point(0), goal, bound)
    path = shortest_visible_path(nodes, checker, bound, path_route)
    return SearchResult(path, it + 2 * pairs, tree.size, "found")


def _extend_toward(tree: Tree, j: int, tx: float, ty: float, step: float, checker: CollisionChecker) -> bool:
    """RRT-Connect's CONNECT from vertex ``j`` to (tx, ty): True if the straight segment is free.

    Otherwise add the collision-free prefix of step-``step`` vertices along the (blocked) line and
    return False. The sub-segments are checked in one vectorised call.
    """
    jx, jy = tree.point(j)
    if _seg_ok(checker, jx, jy, tx, ty):
        return True
    dist = math.sqrt((tx - jx) * (tx - jx) + (ty - jy) * (ty - jy))
    n = math.ceil(dist / step)
    if n <= 1:
        return False
    frac = np.arange(1, n, dtype=float) * (step / dist)
    px = np.concatenate([[jx], jx + (tx - jx) * frac])
    py = np.concatenate([[jy], jy + (ty - jy) * frac])
    a = np.column_stack([px[:-1], py[:-1]])
    b = np.column_stack([px[1:], py[1:]])
    ok = checker.segments_valid(a, b)
    n_ok = int(np.argmin(ok)) if not ok.all() else ok.shape[0]
    parent = j
    for k in range(n_ok):
        parent = tree.add(float(b[k, 0]), float(b[k, 1]), parent)
    return False


def rrt_connect(
    start,
    goal,
    checker: CollisionChecker,
    *,
    seed: int,
    step: float = 0.5,
    goal_bias: float = 0.05,
    max_iterations: int = 20000,
    time_limit: float | None = None,
) -> SearchResult:
    """Bidirectional RRT-Connect (Kuffner & LaValle 2000) with exact segment checks.

    Two trees grow from the start and from the goal. Each iteration EXTENDs the active tree one step
    towards a uniform sample, then tries to CONNECT the other tree to the new vertex: the straight
    segment from its nearest vertex is checked exactly; if it is blocked, the free prefix of that line
    is added in ``step`` increments. The trees then swap roles. ``goal_bias`` is accepted for a uniform
    signature but unused (the goal tree already biases the search).
    """
    del goal_bias
    _validate(step, 0.0, max_iterations)
    start = (float(start[0]), float(start[1]))
    goal = (float(goal[0]), float(goal[1]))
    cap = min(max_iterations, 4096) + 1
    t_start, t_goal = Tree(start, cap), Tree(goal, cap)
    if _seg_ok(checker, *start, *goal):
        return SearchResult(_finish(t_start.branch(0), goal), 0, 2, "found")
    stream = UniformStream(make_generator(seed), 3)
    clock = _Clock(time_limit)
    ta, tb = t_start, t_goal
    for it in range(1, max_iterations + 1):
        if clock.expired(it):
            return SearchResult(None, it - 1, t_start.size + t_goal.size, "timeout")
        sx, sy = _sample(stream.next_row(), checker, goal, 0.0)
        i_near, d2 = ta.nearest(sx, sy)
        if d2 > 0.0:
            nx, ny = ta.point(i_near)
            qx, qy = _steer(nx, ny, sx, sy, d2, step)
            if _seg_ok(checker, nx, ny, qx, qy):
                i_new = ta.add(qx, qy, i_near)
                j, _ = tb.nearest(qx, qy)
                if _extend_toward(tb, j, qx, qy, step, checker):
                    if ta is t_start:
                        path = np.vstack([ta.branch(i_new), tb.branch(j)[::-1]])
                    else:
                        path = np.vstack([tb.branch(j), ta.branch(i_new)[::-1]])
                    return SearchResult(_dedupe(path), it, t_start.size + t_goal.size, "found")
        ta, tb = tb, ta
    return SearchResult(None, max_iterations, t_start.size + t_goal.size, "exhausted")


def _dedupe(path: np.ndarray) -> np.ndarray:
    """Drop consecutive duplicate vertices (bit-identical ones), keeping the first of each run."""
    keep = np.ones(path.shape[0], dtype=bool)
    keep[1:] = np.any(path[1:] != path[:-1], axis=1)
    return path[keep]


def rrt_star(
    start,
    goal,
    checker: CollisionChecker,
    *,
    seed: int,
    step: float = 0.5,
    goal_bias: float = 0.05,
    max_iterations: int = 20000,
    rewire_radius: float | None = None,
    refine_iterations: int = 1000,
    connect_radius: float = math.inf,
    time_limit: float | None = None,
) -> SearchResult:
    """RRT* (Karaman & Frazzoli 2011) with a fixed rewiring radius and exact segment checks.

    As :func:`rrt`, but the new vertex takes the collision-free parent among the vertices within
    ``rewire_radius`` (default ``3 * step``) that minimises cost-to-come, and those neighbours are
    rewired through it when that is shorter. The radius is fixed (not ``γ (log n / n)^{1/2}``) to keep
    ``log`` out of the arithmetic. Every new vertex with a free straight segment to the goal is a goal
    candidate; the search stops ``refine_iterations`` iterations after the first candidate (or at
    ``max_iterations``) and returns the cheapest candidate's branch plus the goal.
    """
    _validate(step, goal_bias, max_iterations)
    radius = 3.0 * step if rewire_radius is None else float(rewire_radius)
    if not radius >= step:
        raise ValueError(f"rewire_radius must be >= step, got {rewire_radius!r}")
    start = (float(start[0]), float(start[1]))
    goal = (float(goal[0]), float(goal[1]))
    gx, gy = goal
    r2 = connect_radius * connect_radius if math.isfinite(connect_radius) else math.inf
    sgx, sgy = start[0] - gx, start[1] - gy
    if sgx * sgx + sgy * sgy <= r2 and _seg_ok(checker, *start, gx, gy):
        return SearchResult(_finish(np.array([start]), goal), 0, 1, "found")
    cap = max_iterations + 1
    tree = Tree(start, cap)
    cost = np.zeros(cap)
    edge = np.zeros(cap)
    children: list[list[int]] = [[]]
    goal_nodes: list[int] = []
    first_found = -1
    stream = UniformStream(make_generator(seed), 3)
    clock = _Clock(time_limit)
    rad2 = radius * radius
    it = 0
    for it in range(1, max_iterations + 1):
        if clock.expired(it):
            return SearchResult(None, it - 1, tree.size, "timeout")
        if first_found >= 0 and it - first_found > refine_iterations:
            it -= 1
            break
        sx, sy = _sample(stream.next_row(), checker, goal, goal_bias)
        i_near, d2 = tree.nearest(sx, sy)
        if d2 == 0.0:
            continue
        nx, ny = tree.point(i_near)
        qx, qy = _steer(nx, ny, sx, sy, d2, step)
        if not _seg_ok(checker, nx, ny, qx, qy):
            continue
        d2all = tree.distances2(qx, qy)
        near_mask = d2all <= rad2
        near_mask[i_near] = True
        near = np.flatnonzero(near_mask)
        dn = np.sqrt(d2all[near])
        pts = np.column_stack([tree.x[near], tree.y[near]])
        q = np.broadcast_to(np.array([qx, qy]), pts.shape)
        free = checker.segments_valid(pts, q)
        free[near == i_near] = True
        cand = np.where(free, cost[near] + dn, np.inf)
        k = int(np.argmin(cand))
        parent = int(near[k])
        c_new = float(cand[k])
        i_new = tree.add(qx, qy, parent)
        cost[i_new] = c_new
        edge[i_new] = dn[k]
        children[parent].append(i_new)
        children.append([])
        # Rewire neighbours through q_new, in index order, re-reading costs as they change.
        for j, dj in zip(near[free].tolist(), dn[free].tolist(), strict=True):
            if j == parent or not c_new + dj < cost[j]:
                continue
            old = int(tree.parent[j])
            children[old].remove(j)
            tree.parent[j] = i_new
            children[i_new].append(j)
            edge[j] = dj
            cost[j] = c_new + dj
            stack = list(children[j])
            while stack:
                m = stack.pop()
                cost[m] = cost[tree.parent[m]] + edge[m]
                stack.extend(children[m])
        if (qx - gx) * (qx - gx) + (qy - gy) * (qy - gy) <= r2 and _seg_ok(checker, qx, qy, gx, gy):
            goal_nodes.append(i_new)
            if first_found < 0:
                first_found = it
    if not goal_nodes:
        return SearchResult(None, it, tree.size, "exhausted")
    g = np.array(goal_nodes)
    ex = tree.x[g] - gx
    ey = tree.y[g] - gy
    total = cost[g] + np.sqrt(ex * ex + ey * ey)
    best = int(g[int(np.argmin(total))])
    return SearchResult(_finish(tree.branch(best), goal), it, tree.size, "found")
