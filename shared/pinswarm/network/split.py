"""Group sizes (§3.1), minimal groups and the active split of a group (§3.2, docs/model.md §6).

The paper says *when* to split (a node's eq 11 metric reaches the threshold, the group is not minimal)
but not *which* edges to break. docs/model.md §6.2's choice is implemented here:

1. Edge weights are the closeness of the two agents, the eq 10 adjacency element
   ``w_ij = rho_h(||q_j - q_i||_sigma / r_alpha)`` (eq 9 bump, eq 5 sigma-norm), i.e. exactly the
   coupling strength of the alpha-lattice term of the control law. It is 1 for short edges, falls
   smoothly to 0 at the sensing range ``r``, and is floored at ``WEIGHT_FLOOR`` so that every edge
   within range has a strictly positive weight.
2. Nodes are sorted by the Fiedler vector of the weighted Laplacian ``L = D - W`` of the group's
   induced graph (dense ``eigh`` for ``m <= DENSE_MAX``, shift-invert ``eigsh`` above).
3. Every prefix cut ``k = nmin .. m - nmin`` of that order whose two sides are both connected is a
   candidate; the lightest total crossing weight wins.
4. Fallback when no prefix cut is valid: for ``m <= EXHAUSTIVE_MAX`` the exact ``exhaustive_split``;
   above, the edge cuts of spanning trees (maximum-closeness tree, then BFS/DFS trees from up to
   ``MAX_ROOTS`` roots; cutting a tree edge leaves both sides connected). With the exact fallback,
   "a valid split exists <=> ``find_split`` returns one" holds for ``m <= EXHAUSTIVE_MAX``. Above it a
   miss is possible but rare: checked against the oracle, Fiedler scan + tree cuts missed 2 of 3 301
   random groups of 4-12 (where the exact fallback covers them) and 0 of 496 near-balanced groups of
   13-16. Deciding existence exactly is NP-hard in general (balanced connected 2-partition, Dyer &
   Frieze 1985).

Tie-break (identical in ``find_split`` and ``exhaustive_split``): smaller crossing weight (weights within
``TIE_RTOL`` relative are equal), then fewer crossing edges, then the lexicographically smallest sorted
part containing the group's smallest id. ``Split.part_a`` is always the part holding the smallest id.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pinswarm.params import Params

from .graph import SMALL_GRAPH, components, edge_lengths, restrict_edges

# scipy (linalg, sparse, csgraph) is imported by the functions below on first use: a split is rare, and a
# process that never splits a group (a short run, an agent or operator service) does not load it.

__all__ = [
    "DENSE_MAX",
    "EXHAUSTIVE_MAX",
    "MAX_ROOTS",
    "TIE_RTOL",
    "WEIGHT_FLOOR",
    "Split",
    "closeness_weights",
    "exhaustive_split",
    "find_split",
    "is_minimal",
    "n_min",
]

WEIGHT_FLOOR = 1e-12
"""Smallest edge weight: keeps edges at the very edge of the range strictly positive."""
DENSE_MAX = 300
"""Groups up to this size use a dense ``eigh``; larger ones use sparse shift-invert ``eigsh``."""
EXHAUSTIVE_MAX = 12
"""Largest group for which ``find_split`` falls back to the exact ``exhaustive_split``."""
TIE_RTOL = 1e-9
"""Crossing weights within this relative tolerance of the lightest count as ties."""
MAX_ROOTS = 64
"""Largest number of BFS/DFS roots the spanning-tree fallback tries (groups above EXHAUSTIVE_MAX)."""

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Split:
    """A bipartition of a group into two connected parts.

    Attributes
    ----------
    part_a : (a,) int64, sorted global ids; the part holding the group's smallest id.
    part_b : (b,) int64, sorted global ids.
    crossing : (C, 2) int64 canonical edges between the parts, i.e. the edges to remove.
    weight : total closeness weight of ``crossing``.
    """

    part_a: IntArray
    part_b: IntArray
    crossing: IntArray
    weight: float


def n_min(n_agents: int, n_operators: int) -> int:
    """Minimum group size ``N_min = floor(N / #operators)`` (§3.1)."""
    n_agents, n_operators = int(n_agents), int(n_operators)
    if n_operators < 1:
        raise ValueError(f"n_operators must be >= 1, got {n_operators}")
    if n_agents < 1:
        raise ValueError(f"n_agents must be >= 1, got {n_agents}")
    return n_agents // n_operators


def is_minimal(size: int, nmin: int) -> bool:
    """A *minimal* group has fewer than ``2 N_min`` agents and is indivisible (§3.2)."""
    return int(size) < 2 * int(nmin)


def _sigma_norm(z: FloatArray, epsilon: float) -> FloatArray:
    """sigma-norm of distances (eq 5, corrected, docs/model.md §5): (sqrt(1 + eps z^2) - 1) / eps."""
    return (np.sqrt(1.0 + epsilon * z * z) - 1.0) / epsilon


def _bump(z: FloatArray, h: float) -> FloatArray:
    """Bump function rho_h (eq 9): 1 on [0, h), (1 + cos(pi (z-h)/(1-h)))/2 on [h, 1], 0 beyond.

    Written as cos^2(pi x / 2) so values near z = 1 do not cancel to zero.
    """
    x = np.clip((z - h) / (1.0 - h), 0.0, None)
    return np.where(z < h, 1.0, np.where(z <= 1.0, np.cos(0.5 * np.pi * np.minimum(x, 1.0)) ** 2, 0.0))


def closeness_weights(q: ArrayLike, edges: ArrayLike, params: Params | None = None) -> FloatArray:
    """Split weights ``w_ij = max(rho_h(||q_j - q_i||_sigma / r_alpha), WEIGHT_FLOOR)`` (eqs 5, 9, 10).

    Strictly positive for every edge (edges of the proximity graph are within ``r``).
    """
    p = Params() if params is None else params
    z = _sigma_norm(edge_lengths(q, edges), p.epsilon) / p.r_alpha
    return np.maximum(_bump(z, p.h), WEIGHT_FLOOR)


# --------------------------------------------------------------------------------------------------
# Shared preparation and tie-break
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Group:
    ids: IntArray  # (m,) sorted global ids
    edges: IntArray  # (E, 2) global canonical edges inside the group
    local: IntArray  # (E, 2) the same in local indices 0..m-1
    w: FloatArray  # (E,) closeness weights


def _prepare(members: ArrayLike, edges: ArrayLike, q: ArrayLike, params: Params | None) -> _Group:
    ids = np.unique(np.asarray(members, dtype=np.int64).ravel())
    e = restrict_edges(edges, ids)
    if e.shape[0]:
        e = np.unique(np.sort(e, axis=1), axis=0)
        e = e[e[:, 0] != e[:, 1]]
    local = np.searchsorted(ids, e).astype(np.int64).reshape(-1, 2)
    return _Group(ids, e, local, closeness_weights(q, e, params))


def _is_connected(m: int, local: IntArray) -> bool:
    if m <= 1:
        return True
    if m <= SMALL_GRAPH:  # the same answer from the union-find of pinswarm.network.graph
        return int(components(m, local).max()) == 0
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    adj = coo_matrix((np.ones(local.shape[0]), (local[:, 0], local[:, 1])), shape=(m, m))
    return connected_components(adj, directed=False)[0] == 1


def _choose(weights: FloatArray, counts: IntArray, part_of_first) -> int:
    """Index of the best candidate: lightest weight (TIE_RTOL), fewest edges, lexicographic part."""
    wmin = float(weights.min())
    tied = np.flatnonzero(weights <= wmin + TIE_RTOL * max(1.0, abs(wmin)))
    cmin = counts[tied].min()
    tied = tied[counts[tied] == cmin]
    if tied.size == 1:
        return int(tied[0])
    return int(min(tied, key=lambda c: tuple(part_of_first(c))))


def _make_split(g: _Group, in_a: NDArray[np.bool_]) -> Split:
    """Build a Split from a local membership mask (``in_a[0]`` must be True)."""
    cross = in_a[g.local[:, 0]] != in_a[g.local[:, 1]]
    return Split(
        part_a=g.ids[in_a].copy(),
        part_b=g.ids[~in_a].copy(),
        crossing=g.edges[cross].copy(),
        weight=float(np.sum(g.w[cross])),
    )


# --------------------------------------------------------------------------------------------------
# Fiedler prefix scan
# --------------------------------------------------------------------------------------------------


def _fiedler(m: int, local: IntArray, w: FloatArray) -> FloatArray:
    """Fiedler vector of the weighted Laplacian, sign fixed so the lowest-id node's entry is <= 0."""
    i, j = local[:, 0], local[:, 1]
    wdeg = np.bincount(i, w, m) + np.bincount(j, w, m)
    if m <= DENSE_MAX:
        from scipy.linalg import eigh

        lap = np.zeros((m, m))
        lap[i, j] = -w
        lap[j, i] = -w
        lap[np.arange(m), np.arange(m)] = wdeg
        _, vecs = eigh(lap, subset_by_index=[0, 1])
        f = vecs[:, 1]
    else:
        from scipy.sparse import csr_matrix
        from scipy.sparse.linalg import eigsh

        rows = np.concatenate([i, j, np.arange(m)])
        cols = np.concatenate([j, i, np.arange(m)])
        data = np.concatenate([-w, -w, wdeg])
        lap = csr_matrix((data, (rows, cols)), shape=(m, m))
        shift = 1e-3 * float(wdeg.mean())
        v0 = np.linspace(1.0, 2.0, m)  # deterministic ARPACK start
        vals, vecs = eigsh(lap, k=2, sigma=-shift, which="LM", v0=v0)
        f = vecs[:, np.argsort(vals)[1]]
    big = np.flatnonzero(np.abs(f) > 1e-9 * np.abs(f).max())
    if big.size and f[big[0]] > 0:
        f = -f
    return f


def _prefix_components(m: int, key: IntArray, local: IntArray) -> IntArray:
    """Number of components of the subgraph on the first ``k`` nodes, for k = 0..m.

    An edge joins the prefix once ``k >= key = max(rank_i, rank_j) + 1``. By Kruskal's threshold
    property, the MST edges of weight ``<= k`` span the prefix graph, so
    ``components(k) = k - #{MST edges with key <= k}`` -- one spanning tree, no per-k search.
    """
    if local.shape[0] == 0:
        return np.arange(m + 1, dtype=np.int64)
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import minimum_spanning_tree

    g = coo_matrix((key.astype(np.float64), (local[:, 0], local[:, 1])), shape=(m, m))
    mst = minimum_spanning_tree(g).tocoo()
    used = np.bincount(mst.data.astype(np.int64), minlength=m + 1)[: m + 1]
    return np.arange(m + 1, dtype=np.int64) - np.cumsum(used)


def _fiedler_split(g: _Group, nmin: int) -> Split | None:
    m = g.ids.size
    f = _fiedler(m, g.local, g.w)
    order = np.lexsort((np.arange(m), f))  # by Fiedler value, ties by id
    rank = np.empty(m, dtype=np.int64)
    rank[order] = np.arange(m)
    ra = np.minimum(rank[g.local[:, 0]], rank[g.local[:, 1]])
    rb = np.maximum(rank[g.local[:, 0]], rank[g.local[:, 1]])
    # Crossing weight / count of the cut "ranks < k | ranks >= k": edges with ra < k <= rb.
    cw = np.cumsum(np.bincount(ra + 1, g.w, m + 1) - np.bincount(rb + 1, g.w, m + 1))
    cc = np.cumsum(np.bincount(ra + 1, minlength=m + 1) - np.bincount(rb + 1, minlength=m + 1))
    pre = _prefix_components(m, rb + 1, g.local)  # pre[k]: components of ranks < k
    suf = _prefix_components(m, m - ra, g.local)  # suf[s]: components of the last s ranks
    k = np.arange(nmin, m - nmin + 1)
    k = k[(pre[k] == 1) & (suf[m - k] == 1)]
    if k.size == 0:
        return None
    first_in_prefix = rank[0] < k

    def part_of_first(c: int) -> IntArray:
        side = rank < k[c]
        return np.flatnonzero(side if first_in_prefix[c] else ~side)

    best = _choose(cw[k], cc[k], part_of_first)
    in_a = rank < k[best]
    if not in_a[0]:
        in_a = ~in_a
    return _make_split(g, in_a)


# --------------------------------------------------------------------------------------------------
# Fallbacks
# --------------------------------------------------------------------------------------------------


def _spanning_trees(g: _Group):
    """Spanning trees of the group, as sparse matrices, in the order the fallback tries them.

    First the maximum-closeness tree (MST of ``2 - w > 0``) and the BFS and DFS trees from the lowest
    id; then BFS and DFS trees from further roots (every node for ``m <= MAX_ROOTS``, else
    ``MAX_ROOTS`` roots evenly spaced over the ids).
    """
    from scipy.sparse import coo_matrix, csr_matrix
    from scipy.sparse.csgraph import breadth_first_order, depth_first_order, minimum_spanning_tree

    m = g.ids.size
    i, j = g.local[:, 0], g.local[:, 1]
    graph = csr_matrix((np.ones(i.size), (i, j)), shape=(m, m))
    yield minimum_spanning_tree(coo_matrix((2.0 - g.w, (i, j)), shape=(m, m)))
    roots = np.arange(m) if m <= MAX_ROOTS else np.unique(np.linspace(0, m - 1, MAX_ROOTS).astype(int))
    for root in roots:
        for search in (breadth_first_order, depth_first_order):
            _, pred = search(graph, int(root), directed=False, return_predecessors=True)
            child = np.flatnonzero(pred >= 0)
            yield coo_matrix((np.ones(child.size), (child, pred[child])), shape=(m, m))


def _tree_cut_split(g: _Group, nmin: int) -> Split | None:
    """Lightest valid cut among the edge cuts of spanning trees (both sides of a tree cut are connected).

    Trees come from ``_spanning_trees``; after the first three, the search stops at the first tree
    offering a cut with both sides ``>= nmin``. The subtree below a node is a contiguous interval of
    the tree's preorder (rooted at the lowest id), which makes every candidate cheap to evaluate.
    """
    from scipy.sparse.csgraph import depth_first_order

    m = g.ids.size
    i, j = g.local[:, 0], g.local[:, 1]
    lo_all, hi_all, tins, weights, counts = [], [], [], [], []
    for t, tree in enumerate(_spanning_trees(g)):
        if t >= 3 and any(c.size for c in counts):
            break
        order, pred = depth_first_order(tree, 0, directed=False, return_predecessors=True)
        tin = np.empty(m, dtype=np.int64)
        tin[order] = np.arange(m)
        size_l, pred_l = [1] * m, pred.tolist()
        for v in order[:0:-1].tolist():  # reverse preorder: children before parents
            size_l[pred_l[v]] += size_l[v]
        size = np.array(size_l, dtype=np.int64)
        sub = order[1:]
        cand = sub[(size[sub] >= nmin) & (size[sub] <= m - nmin)]
        lo, hi = tin[cand], tin[cand] + size[cand]
        ta, tb = tin[i], tin[j]
        step = max(1, (1 << 22) // max(1, i.size))
        for s0 in range(0, cand.size, step):
            L, H = lo[s0 : s0 + step, None], hi[s0 : s0 + step, None]
            cross = ((ta >= L) & (ta < H)) != ((tb >= L) & (tb < H))
            weights.append(cross.astype(np.float64) @ g.w)
            counts.append(cross.sum(axis=1))
        lo_all.append(lo)
        hi_all.append(hi)
        tins.append(tin)
    if not any(c.size for c in counts):
        return None
    lo, hi = np.concatenate(lo_all), np.concatenate(hi_all)
    tree_of = np.concatenate([np.full(x.size, t) for t, x in enumerate(lo_all)])

    def in_a(c: int) -> NDArray[np.bool_]:
        tin = tins[tree_of[c]]
        return ~((tin >= lo[c]) & (tin < hi[c]))  # node 0 is the root, outside every subtree

    best = _choose(np.concatenate(weights), np.concatenate(counts), lambda c: np.flatnonzero(in_a(c)))
    return _make_split(g, in_a(best))


def _exhaustive(g: _Group, nmin: int) -> Split | None:
    m = g.ids.size
    codes = np.arange(2 ** (m - 1), dtype=np.int64)
    # Node 0 (the smallest id) is always in part A; bit b of the code puts node b+1 in A.
    in_a = np.ones((codes.size, m), dtype=bool)
    in_a[:, 1:] = ((codes[:, None] >> np.arange(m - 1)) & 1).astype(bool)
    size_a = in_a.sum(axis=1)
    ok = (size_a >= nmin) & (m - size_a >= nmin)
    in_a = in_a[ok]
    if in_a.shape[0] == 0:
        return None
    adj = np.zeros((m, m))
    adj[g.local[:, 0], g.local[:, 1]] = 1.0
    adj[g.local[:, 1], g.local[:, 0]] = 1.0

    def connected(part: NDArray[np.bool_]) -> NDArray[np.bool_]:
        start = np.argmax(part, axis=1)
        reach = np.zeros_like(part)
        reach[np.arange(part.shape[0]), start] = True
        for _ in range(m - 1):
            nxt = part & (reach | ((reach.astype(np.float64) @ adj) > 0))
            if np.array_equal(nxt, reach):
                break
            reach = nxt
        return np.all(reach == part, axis=1)

    in_a = in_a[connected(in_a) & connected(~in_a)]
    if in_a.shape[0] == 0:
        return None
    cross = in_a[:, g.local[:, 0]] != in_a[:, g.local[:, 1]]
    weights = cross.astype(np.float64) @ g.w
    best = _choose(weights, cross.sum(axis=1), lambda c: np.flatnonzero(in_a[c]))
    return _make_split(g, in_a[best])


# --------------------------------------------------------------------------------------------------
# Public entry points
# --------------------------------------------------------------------------------------------------


def _check_nmin(nmin: int) -> int:
    nmin = int(nmin)
    if nmin < 1:
        raise ValueError(f"nmin must be >= 1, got {nmin}")
    return nmin


def find_split(
    members: ArrayLike,
    edges: ArrayLike,
    q: ArrayLike,
    nmin: int,
    params: Params | None = None,
) -> Split | None:
    """Split a group into two connected parts of at least ``nmin`` agents each (§3.2, docs/model.md §6.2).

    Parameters
    ----------
    members : (m,) int
        Global ids of the group (any order; duplicates ignored).
    edges : (E, 2) int
        Global-id edges; only those with both ends in ``members`` are used.
    q : (N, 2) float
        Positions of all agents (indexed by global id).
    nmin : int
        ``N_min`` (see ``n_min``), >= 1.
    params : Params, optional
        Supplies ``epsilon``, ``h`` and ``r_alpha`` for the closeness weights (default ``Params()``).

    Returns
    -------
    The lightest Fiedler prefix cut (module docstring), else the fallback's result, else ``None``.
    ``None`` when the group is minimal (``m < 2 nmin``), its induced graph is disconnected, or no
    valid cut is found. A returned part is never smaller than ``nmin`` nor disconnected.
    """
    nmin = _check_nmin(nmin)
    g = _prepare(members, edges, q, params)
    m = g.ids.size
    if is_minimal(m, nmin) or not _is_connected(m, g.local):
        return None
    split = _fiedler_split(g, nmin)
    if split is not None:
        return split
    if m <= EXHAUSTIVE_MAX:
        return _exhaustive(g, nmin)
    return _tree_cut_split(g, nmin)


def exhaustive_split(
    members: ArrayLike,
    edges: ArrayLike,
    q: ArrayLike,
    nmin: int,
    params: Params | None = None,
    *,
    max_size: int = 16,
) -> Split | None:
    """Exact lightest valid split by brute force over all ``2^(m-1)`` bipartitions (test oracle).

    Same inputs, weights, validity rules and tie-break as ``find_split``. Raises ``ValueError`` for
    groups larger than ``max_size`` (cost grows as ``2^m``).
    """
    nmin = _check_nmin(nmin)
    g = _prepare(members, edges, q, params)
    m = g.ids.size
    if m > max_size:
        raise ValueError(f"exhaustive_split is limited to {max_size} members, got {m}")
    if is_minimal(m, nmin) or not _is_connected(m, g.local):
        return None
    return _exhaustive(g, nmin)
