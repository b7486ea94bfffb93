"""Initial agent positions: explicit, random-connected or a jittered triangular lattice.

Every random draw comes from one generator, :func:`start_rng`:
``numpy.random.default_rng(numpy.random.SeedSequence(seed).spawn(1)[0])``, i.e. the first child
(``spawn_key=(0,)``) of the scenario seed's SeedSequence. It is a stream of its own, so drawing the start
never shifts the numbers of any other consumer (pin selection, planners, which derive their own children)
and vice versa.

Proximity graph (paper §4): agents ``i`` and ``j`` are neighbours when ``‖q_i - q_j‖ < r`` (strictly closer
than the sensing range ``params.r``). A point is *inside an obstacle* when its clearance
(:meth:`pinswarm.geometry.ObstacleSet.clearance`) is ``<= 0``.
"""

from __future__ import annotations

import math

import numpy as np

from pinswarm.geometry import Bounds, ObstacleSet

#: The start's child index under ``SeedSequence(seed)``.
START_STREAM = 0
#: Resample budget for one point that keeps landing inside obstacles (random-connected start).
POINT_REDRAWS = 1000


class StartError(ValueError):
    """No start could be built. ``key`` is the ``[agents]`` key to blame (``"region"`` or ``"start"``)."""

    def __init__(self, key: str, message: str):
        super().__init__(message)
        self.key = key


def start_rng(seed: int) -> np.random.Generator:
    """The generator of the start positions: child ``START_STREAM`` of ``SeedSequence(seed)``."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(START_STREAM,)))


def proximity_edges(q: np.ndarray, r: float) -> np.ndarray:
    """Edges ``(E, 2)`` with ``i < j``, sorted, of every pair strictly closer than ``r`` (k-d tree)."""
    from pinswarm.network import proximity_edges as tree_edges

    return tree_edges(np.asarray(q, dtype=float).reshape(-1, 2), r)


def is_connected(q: np.ndarray, r: float) -> bool:
    """True when the proximity graph of ``q`` with range ``r`` is connected (one agent counts)."""
    n = len(np.asarray(q).reshape(-1, 2))
    if n <= 1:
        return True
    from pinswarm.network import components

    e = proximity_edges(q, r)
    return int(components(n, e).max()) == 0  # one component: label 0 everywhere


def _inside(points: np.ndarray, obstacles: ObstacleSet) -> np.ndarray:
    if not (obstacles.n_circles or obstacles.n_walls):
        return np.zeros(len(points), dtype=bool)
    return obstacles.clearance(points) <= 0.0


def _uniform(rng: np.random.Generator, n: int, region: Bounds) -> np.ndarray:
    low = np.array([region.xmin, region.ymin])
    high = np.array([region.xmax, region.ymax])
    return rng.uniform(low, high, size=(n, 2))


def random_connected_start(
    rng: np.random.Generator,
    n: int,
    region: Bounds,
    r: float,
    obstacles: ObstacleSet,
    max_attempts: int,
    d_min: float = 0.0,
) -> np.ndarray:
    """Uniform positions in ``region`` whose proximity graph (range ``r``) is connected.

    Each attempt draws all ``n`` points afresh (``rng.uniform`` over the region, redrawing the points that
    fall inside an obstacle) and keeps them if the graph is connected; after ``max_attempts`` failures it
    raises :class:`StartError`. With ``d_min`` > 0 (the safe model's d_safe) the draw is a hard core:
    each point closer than ``d_min`` to an earlier one is redrawn, so that no run starts in a collision.
    A draw without such a pair is the plain draw, number for number.
    """
    for _ in range(max_attempts):
        q = _uniform(rng, n, region)
        bad = _inside(q, obstacles)
        redraws = 0
        while bad.any():
            redraws += 1
            if redraws > POINT_REDRAWS:
                raise StartError("region", "region is (almost) entirely covered by obstacles")
            q[bad] = _uniform(rng, int(bad.sum()), region)
            bad = _inside(q, obstacles)
        if d_min > 0.0:
            _hard_core(rng, q, region, obstacles, d_min)
        if is_connected(q, r):
            return q
    raise StartError(
        "start",
        f"no connected random start of {n} agents (range r={r}) found in {max_attempts} attempts; "
        "use a smaller region, raise agents.max_attempts or use start = 'lattice'",
    )


def _hard_core(rng: np.random.Generator, q: np.ndarray, region: Bounds, obstacles: ObstacleSet, d_min: float):
    """Redraw, in index order, every point of ``q`` closer than ``d_min`` to an earlier one (in place)."""
    d2 = d_min * d_min
    for i in range(1, len(q)):
        for _ in range(POINT_REDRAWS):
            gap = q[:i] - q[i]
            if (gap[:, 0] * gap[:, 0] + gap[:, 1] * gap[:, 1]).min() >= d2:
                break
            candidate = _uniform(rng, 1, region)
            if not _inside(candidate, obstacles)[0]:
                q[i] = candidate[0]
        else:
            raise StartError(
                "region",
                f"too small for {len(q)} agents at least d_safe = {d_min} m apart; use a larger region",
            )


def lattice_points(n: int, region: Bounds, spacing: float) -> np.ndarray:
    """``n`` points of a triangular lattice (rows along x, spacing ``spacing``), compact and centred.

    The lattice has a node at the region's centre; the ``n`` nodes nearest to it in the region-normalised
    metric ``((x - cx) / width, (y - cy) / height)`` are taken (ties broken by y, then x), so the patch is
    an ellipse with the region's aspect ratio. The patch is then shifted so its mean is the region centre.
    """
    width, height = region.xmax - region.xmin, region.ymax - region.ymin
    row = spacing * math.sqrt(3.0) / 2.0
    # Semi-axes of the ellipse holding n nodes (one node per spacing * row of area), with margin.
    area = n * spacing * row
    semi_x = math.sqrt(area * width / (math.pi * height)) * 1.5 + 2.0 * spacing
    semi_y = semi_x * height / width + 2.0 * spacing
    nx, ny = math.ceil(semi_x / spacing) + 1, math.ceil(semi_y / row) + 1
    jj, ii = np.meshgrid(np.arange(-ny, ny + 1), np.arange(-nx, nx + 1), indexing="ij")
    x = (ii + 0.5 * (jj % 2)) * spacing
    y = jj * row
    x, y = x.ravel(), y.ravel()
    metric = np.hypot(x / width, y / height)
    order = np.lexsort((np.round(x, 9), np.round(y, 9), np.round(metric, 12)))[:n]
    pts = np.stack([x[order], y[order]], axis=1)
    pts -= pts.mean(axis=0)
    pts += np.array([(region.xmin + region.xmax) / 2.0, (region.ymin + region.ymax) / 2.0])
    return pts


def lattice_start(
    rng: np.random.Generator,
    n: int,
    region: Bounds,
    spacing: float,
    jitter: float,
    r: float,
    obstacles: ObstacleSet,
    max_attempts: int,
) -> np.ndarray:
    """:func:`lattice_points` plus uniform jitter in ``[-jitter, jitter]²`` per agent.

    The unjittered lattice must fit in the region shrunk by ``jitter`` (so every agent stays inside the
    region) and clear every obstacle; the jitter is redrawn while an agent lands inside an obstacle or the
    proximity graph is disconnected, at most ``max_attempts`` times.
    """
    base = lattice_points(n, region, spacing)
    lo = np.array([region.xmin + jitter, region.ymin + jitter])
    hi = np.array([region.xmax - jitter, region.ymax - jitter])
    if np.any(base < lo - 1e-12) or np.any(base > hi + 1e-12):
        span = base.max(axis=0) - base.min(axis=0)
        raise StartError(
            "region",
            f"too small for a lattice of {n} agents at spacing {spacing} m with jitter {jitter} m "
            f"(the lattice spans {span[0]:.3g} x {span[1]:.3g} m before jitter)",
        )
    hit = np.flatnonzero(_inside(base, obstacles))
    if hit.size:
        raise StartError("region", f"the lattice puts agent {int(hit[0])} inside an obstacle")
    for _ in range(max_attempts):
        q = base + rng.uniform(-jitter, jitter, size=(n, 2)) if jitter > 0 else base.copy()
        if not _inside(q, obstacles).any() and is_connected(q, r):
            return q
    raise StartError(
        "start",
        f"no jittered lattice with a connected graph clear of obstacles in {max_attempts} attempts "
        f"(jitter {jitter} m, spacing {spacing} m, range r={r})",
    )
