"""Informed refinement of a first RRT solution (used by :func:`.rrt.rrt` when ``refine > 0``).

Algorithm 1 stops at its first solution, whose route around the obstacles is whatever the tree
happened to reach first (on the benchmark maps often a detour around a whole cluster of circles). The
refinement looks for a shorter route with a bounded, vectorised amount of extra work:

1. ``c`` is the length of the first solution after the greedy shortcut (:func:`.path.shortcut`);
   every shorter path lies inside the ellipse ``|x - start| + |x - goal| < c`` (the *informed set*
   of Gammell et al., 2014).
2. :func:`boundary_samples`: ``ceil(refine * k)`` pairs of draws (``k`` = Algorithm 1's samples),
   each a uniform point ``p`` in the bounds and ``q = p + u`` with ``u`` uniform in the square of
   half-width ``BOUNDARY_OFFSET``; when exactly one of ``p``, ``q`` is valid it is kept. This is the
   obstacle-boundary sampling of Boor, Overmars and van der Stappen (1999) with a uniform instead of a
   Gaussian offset (no transcendental functions): it puts points next to the inflated obstacles,
   where shortest paths bend, and into narrow gaps, which uniform samples rarely hit.
3. :func:`graph_nodes`: the shortcut solution's vertices, the tree's vertices and the kept samples
   that lie inside the ellipse (at most ``MAX_NODES`` in all), start and goal.
4. :func:`shortest_visible_path`: the visibility graph over those nodes (edge = straight segment
   accepted by the exact checker, weight = its length; only pairs with
   ``|start - a| + |a - b| + |b - goal| <= c`` are tested, as no other edge can lie on a path shorter
   than ``c``), searched by A* (heuristic: straight-line distance to the goal). The shortcut first
   solution is a path of this graph, so the result is never longer than it.

Every draw comes from the planner's ``UniformStream`` (two rows per pair, counted as samples).
Determinism: elementwise IEEE ``+ - * / sqrt``, ``argmin`` with lowest-index ties, index-order
strides; no sorting of floats.
"""

from __future__ import annotations

import numpy as np

from .collision import CollisionChecker

__all__ = [
    "BOUNDARY_OFFSET",
    "MAX_NODES",
    "boundary_samples",
    "focal_sum",
    "graph_nodes",
    "shortest_visible_path",
]

MAX_NODES = 200
"""Upper bound on the visibility graph's vertex count (keeps the pair test at <= 19900 segments)."""

BOUNDARY_OFFSET = 3.0
"""Half-width (m) of the offset square of :func:`boundary_samples`: about the inflated radius of the
paper's obstacles, so a pair often straddles an obstacle boundary or a gap between two obstacles."""


def focal_sum(points, start, goal) -> np.ndarray:
    """``|p - start| + |p - goal|`` (n,) for points (n, 2): the ellipse's defining sum."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    ax = p[:, 0] - start[0]
    ay = p[:, 1] - start[1]
    bx = p[:, 0] - goal[0]
    by = p[:, 1] - goal[1]
    return np.sqrt(ax * ax + ay * ay) + np.sqrt(bx * bx + by * by)


def boundary_samples(rows, checker: CollisionChecker, offset: float = BOUNDARY_OFFSET) -> np.ndarray:
    """Points (m, 2) next to obstacle boundaries from ``rows`` (2n, 3) of uniforms (module docstring).

    Pair ``i`` uses rows ``2i`` (its columns 1, 2 place ``p`` in the checker's bounds) and ``2i + 1``
    (columns 1, 2 give the offset); column 0 is unused. The kept points are valid, in pair order.
    """
    rows = np.asarray(rows, dtype=float).reshape(-1, 3)
    n = rows.shape[0] // 2
    b = checker.bounds
    p = np.column_stack(
        [
            b.xmin + rows[0 : 2 * n : 2, 1] * (b.xmax - b.xmin),
            b.ymin + rows[0 : 2 * n : 2, 2] * (b.ymax - b.ymin),
        ]
    )
    q = p + (2.0 * rows[1 : 2 * n : 2, 1:3] - 1.0) * offset
    vp = checker.points_valid(p)
    vq = checker.points_valid(q)
    pick = np.where(vp[:, None], p, q)
    return pick[vp != vq]


def graph_nodes(tree_points, samples, route, start, goal, bound: float) -> tuple[np.ndarray, list[int]]:
    """The visibility graph's vertices and the known route through them.

    ``tree_points`` (n, 2) are the tree's vertices (vertex 0 = the start), ``samples`` (m, 2) further
    valid points, ``route`` the tree indices of the shortcut first solution (goal excluded). Returns
    ``nodes``: the route vertices, then the other points strictly inside the ellipse of sum ``bound``
    (not equal to the goal; at most ``MAX_NODES`` nodes in all, evenly strided in index order), then
    the goal; and the route as node indices (``0 .. len(route) - 1``, then the last node).
    """
    verts = np.vstack(
        [np.asarray(tree_points, dtype=float).reshape(-1, 2), np.asarray(samples, dtype=float).reshape(-1, 2)]
    )
    inside = focal_sum(verts, start, goal) < bound
    inside[route] = False
    inside &= (verts[:, 0] != goal[0]) | (verts[:, 1] != goal[1])
    others = np.flatnonzero(inside)
    room = max(MAX_NODES - len(route) - 1, 0)
    if others.size > room:
        others = others[(np.arange(room) * (others.size - 1)) // max(room - 1, 1)] if room else others[:0]
    nodes = np.vstack([verts[route], verts[others], np.array([goal], dtype=float)])
    return nodes, [*range(len(route)), nodes.shape[0] - 1]


def _astar(weights: np.ndarray, heuristic: np.ndarray, source: int, target: int) -> list[int] | None:
    """Dense A* on a symmetric (n, n) weight matrix (``inf`` = no edge) with a consistent heuristic
    (straight-line distance to the target); the vertex list of a shortest path, or None."""
    n = weights.shape[0]
    dist = np.full(n, np.inf)
    dist[source] = 0.0
    prev = np.full(n, -1, dtype=np.int64)
    open_ = np.ones(n, dtype=bool)
    while True:
        u = int(np.argmin(np.where(open_, dist + heuristic, np.inf)))
        if not open_[u] or not np.isfinite(dist[u]):
            return None
        if u == target:
            break
        open_[u] = False
        cand = dist[u] + weights[u]
        better = open_ & (cand < dist)
        dist[better] = cand[better]
        prev[better] = u
    route = [target]
    while route[-1] != source:
        route.append(int(prev[route[-1]]))
    return route[::-1]


def shortest_visible_path(nodes, checker: CollisionChecker, bound: float, route) -> np.ndarray:
    """Shortest path from ``nodes[0]`` to ``nodes[-1]`` through the visibility graph of ``nodes``.

    ``route`` is a list of node indices (from 0 to the last node) forming a known valid path of
    length ``bound``; its edges are in the graph whatever the pair filter says, so a path is always
    found and it is never longer than ``route``. Only pairs that can lie on a path of length
    ``<= bound`` (see the module docstring) are tested by ``checker``.
    """
    pts = np.asarray(nodes, dtype=float).reshape(-1, 2)
    n = pts.shape[0]
    start, goal = pts[0], pts[-1]
    i, j = np.triu_indices(n, 1)
    dx = pts[j, 0] - pts[i, 0]
    dy = pts[j, 1] - pts[i, 1]
    d = np.sqrt(dx * dx + dy * dy)
    sx = pts[:, 0] - start[0]
    sy = pts[:, 1] - start[1]
    gx = pts[:, 0] - goal[0]
    gy = pts[:, 1] - goal[1]
    to_s = np.sqrt(sx * sx + sy * sy)
    to_g = np.sqrt(gx * gx + gy * gy)
    via = np.minimum(to_s[i] + to_g[j], to_s[j] + to_g[i]) + d
    cand = np.flatnonzero(via <= bound)
    ok = checker.segments_valid(pts[i[cand]], pts[j[cand]])
    cand = cand[ok]
    w = np.full((n, n), np.inf)
    w[i[cand], j[cand]] = d[cand]
    w[j[cand], i[cand]] = d[cand]
    a = np.asarray(route[:-1], dtype=np.int64)
    b = np.asarray(route[1:], dtype=np.int64)
    ex = pts[b, 0] - pts[a, 0]
    ey = pts[b, 1] - pts[a, 1]
    e = np.sqrt(ex * ex + ey * ey)
    w[a, b] = e
    w[b, a] = e
    best = _astar(w, to_g, 0, n - 1)
    return pts[route if best is None else best].copy()
