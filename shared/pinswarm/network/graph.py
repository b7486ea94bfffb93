"""Proximity graph of the swarm (§2.2) and the connectivity metric (eq 11).

Conventions (docs/CONTRACTS.md): agent ids are the ints ``0..n-1``; an undirected edge list is an
``int64`` array of shape ``(E, 2)`` with ``i < j`` in every row, rows unique and sorted
lexicographically; positions ``q`` are a float array ``(n, 2)``.

Every function here is pure and vectorised (numpy / scipy), with no I/O. scipy is imported by the
functions that use it, on first use: graphs of up to ``SMALL_GRAPH`` nodes never need it, so a small run
(and a service process) does not pay for loading scipy.sparse / scipy.spatial.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "canonical_edges",
    "components",
    "connectivity_metric",
    "degree",
    "edge_lengths",
    "edges_within",
    "hop_counts",
    "proximity_edges",
    "remove_edges",
    "restrict_edges",
]

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]


def _empty_edges() -> IntArray:
    return np.empty((0, 2), dtype=np.int64)


def canonical_edges(edges: ArrayLike) -> IntArray:
    """Return ``edges`` in canonical form: int64 ``(E, 2)``, ``i < j``, unique, sorted lexicographically.

    Self-loops (``i == j``) are dropped. Accepts any ``(E, 2)`` integer array-like, including an empty
    one.
    """
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    if e.shape[0] == 0:
        return _empty_edges()
    e = np.sort(e, axis=1)
    e = e[e[:, 0] != e[:, 1]]
    if e.shape[0] == 0:
        return _empty_edges()
    return np.unique(e, axis=0)


def edge_lengths(q: ArrayLike, edges: ArrayLike) -> FloatArray:
    """Euclidean length ``||q_j - q_i||`` of every edge, shape ``(E,)`` (``np.hypot`` for accuracy)."""
    q = np.asarray(q, dtype=np.float64)
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    d = q[e[:, 1]] - q[e[:, 0]]
    return np.hypot(d[:, 0], d[:, 1])


def proximity_edges(q: ArrayLike, r: float, active: ArrayLike | None = None) -> IntArray:
    """Proximity graph of §2.2: an edge ``(i, j)`` exists iff ``||q_j - q_i|| < r`` (strictly).

    Parameters
    ----------
    q : (n, 2) float
        Positions.
    r : float
        Sensing range. ``r <= 0`` gives no edges.
    active : (n,) bool, optional
        Agents outside the mask have no edges (their ids keep their global meaning).

    Returns
    -------
    (E, 2) int64 canonical edge list (``i < j``, sorted lexicographically).

    Notes
    -----
    Compiled (``pk_proximity_edges``, kernels/graph.c): a hashed uniform grid of cell side r, then the
    strict test on ``hypot`` lengths, so the result equals a brute-force O(n^2) evaluation of the same
    test, in O(n + E).
    """
    q = np.asarray(q, dtype=np.float64)
    if q.ndim != 2 or q.shape[1] != 2:
        raise ValueError(f"q must have shape (n, 2), got {q.shape}")
    return _grid_edges(q, r, active, q.shape[0])


def _grid_edges(q: FloatArray, r: float, active, block: int) -> IntArray:
    from pinswarm.kernels import f64, lib, u8

    n = q.shape[0]
    mask = None
    if active is not None:
        mask = np.asarray(active, dtype=bool)
        if mask.shape != (n,):
            raise ValueError(f"active must have shape ({n},), got {mask.shape}")
        mask = u8(mask)
    if not r > 0 or block < 2:
        return _empty_edges()
    q = f64(q)
    cap = 4 * n + 64  # about 3 n edges at the lattice density; more room on demand
    while True:
        out = np.empty((cap, 2), dtype=np.int64)
        count = lib().proximity_edges(n, q, mask, block, float(r), cap, out)
        if count >= 0:
            return out[:count]
        if count == -1:
            raise MemoryError("proximity graph: out of memory")
        cap *= 4


def _keys(edges: IntArray, base: int) -> IntArray:
    return edges[:, 0] * base + edges[:, 1]


def remove_edges(edges: ArrayLike, broken: ArrayLike) -> IntArray:
    """``edges`` without the rows listed in ``broken`` ((B, 2), either orientation accepted).

    Order of the remaining rows is preserved. Vectorised: each pair is encoded as ``i * base + j``
    and filtered with ``np.isin``.
    """
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    b = np.asarray(broken, dtype=np.int64).reshape(-1, 2)
    if e.shape[0] == 0 or b.shape[0] == 0:
        return e.copy()
    b = np.sort(b, axis=1)
    base = int(max(e.max(), b.max())) + 1
    keep = ~np.isin(_keys(e, base), _keys(b, base))
    return e[keep]


def restrict_edges(edges: ArrayLike, members: ArrayLike) -> IntArray:
    """Edges with both ends in ``members`` (ids, any order): the edge list of the induced subgraph."""
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    m = np.asarray(members, dtype=np.int64).ravel()
    if e.shape[0] == 0 or m.size == 0:
        return _empty_edges()
    keep = np.isin(e[:, 0], m) & np.isin(e[:, 1], m)
    return e[keep]


def edges_within(edges: ArrayLike, labels: ArrayLike) -> IntArray:
    """Edges whose two ends carry the same label ``>= 0`` (e.g. intra-group edges for group labels).

    ``labels`` is an ``(n,)`` int array; a negative label means "in no group" and drops the edge.
    """
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    lab = np.asarray(labels, dtype=np.int64).ravel()
    if e.shape[0] == 0:
        return _empty_edges()
    li, lj = lab[e[:, 0]], lab[e[:, 1]]
    return e[(li == lj) & (li >= 0)]


def _node_mask(n: int, nodes: ArrayLike | None) -> NDArray[np.bool_]:
    if nodes is None:
        return np.ones(n, dtype=bool)
    a = np.asarray(nodes)
    if a.dtype == bool:
        if a.shape != (n,):
            raise ValueError(f"a boolean node mask must have shape ({n},), got {a.shape}")
        return a.copy()
    mask = np.zeros(n, dtype=bool)
    mask[a.astype(np.int64).ravel()] = True
    return mask


def _adjacency(n: int, edges: IntArray, data: ArrayLike | None = None):
    from scipy.sparse import coo_matrix

    if data is None:
        data = np.ones(edges.shape[0], dtype=np.float64)
    return coo_matrix((data, (edges[:, 0], edges[:, 1])), shape=(n, n)).tocsr()


SMALL_GRAPH = 64  # up to this many nodes, dense pairwise arrays and a plain union-find beat scipy


def block_proximity_edges(q: ArrayLike, r: float, block: int, active: ArrayLike | None = None) -> IntArray:
    """:func:`proximity_edges` of independent swarms of ``block`` agents stacked in one array.

    Agent ``a`` belongs to swarm ``a // block``; agents of different swarms are never neighbours. The
    result equals the concatenation, in swarm order, of each swarm's own :func:`proximity_edges`
    offset by its first id: the same strict test on the same ``hypot`` lengths, in the same
    (lexicographic) order, so a swarm sees exactly the graph it would see alone.
    """
    q = np.asarray(q, dtype=np.float64)
    n = q.shape[0]
    if block <= 0 or n % block:
        raise ValueError(f"block {block} does not divide the {n} agents")
    return _grid_edges(q, r, active, block)


def _small_components(n: int, e: IntArray, mask: NDArray[np.bool_]) -> IntArray:
    """Union-find with the smallest id as root; same labels as the sparse path."""
    parent = list(range(n))

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for a, b in e.tolist():
        ra, rb = find(a), find(b)
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)
    labels = np.full(n, -1, dtype=np.int64)
    label_of: dict[int, int] = {}
    for i in np.flatnonzero(mask).tolist():
        root = find(i)
        if root not in label_of:
            label_of[root] = len(label_of)  # ids visited ascending: labels follow smallest members
        labels[i] = label_of[root]
    return labels


def components(n: int, edges: ArrayLike, nodes: ArrayLike | None = None) -> IntArray:
    """Connected components of the graph induced by ``nodes``.

    Parameters
    ----------
    n : int
        Number of agents.
    edges : (E, 2) int
        Edge list; edges with an end outside ``nodes`` are ignored.
    nodes : ids or (n,) bool mask, optional
        The node subset (default: all).

    Returns
    -------
    (n,) int64 labels ``0..K-1``; nodes outside ``nodes`` get ``-1``. Labels are deterministic:
    component ``c`` is the one whose smallest member id is the ``c``-th smallest.
    """
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    mask = _node_mask(n, nodes)
    labels = np.full(n, -1, dtype=np.int64)
    if n == 0 or not mask.any():
        return labels
    e = e[mask[e[:, 0]] & mask[e[:, 1]]]
    if n <= SMALL_GRAPH:
        return _small_components(n, e, mask)
    from scipy.sparse.csgraph import connected_components

    _, raw = connected_components(_adjacency(n, e), directed=False)
    raw = raw[mask]
    # np.unique(..., return_index) gives the first (= smallest id) position of every raw label.
    uniq, first = np.unique(raw, return_index=True)
    order = np.argsort(first, kind="stable")
    remap = np.empty(uniq.size, dtype=np.int64)
    remap[order] = np.arange(uniq.size, dtype=np.int64)
    labels[mask] = remap[np.searchsorted(uniq, raw)]
    return labels


def hop_counts(n: int, edges: ArrayLike, sources: ArrayLike) -> FloatArray:
    """Hop distance ``h_ij`` (§2.2, used by eq 14): shortest-path edge counts from each source.

    Returns ``(len(sources), n)`` float with ``inf`` where unreachable (breadth-first search).
    """
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    src = np.asarray(sources, dtype=np.int64).ravel()
    if src.size == 0:
        return np.empty((0, n), dtype=np.float64)
    if e.shape[0] == 0:
        out = np.full((src.size, n), np.inf)
        out[np.arange(src.size), src] = 0.0
        return out
    from scipy.sparse.csgraph import shortest_path

    dist = shortest_path(_adjacency(n, e), method="D", directed=False, unweighted=True, indices=src)
    return np.asarray(dist, dtype=np.float64).reshape(src.size, n)


def degree(n: int, edges: ArrayLike) -> IntArray:
    """Node degree ``d_i = |N_i|`` (eq 11), shape ``(n,)`` int64."""
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    return np.bincount(e.ravel(), minlength=n).astype(np.int64)


def connectivity_metric(q: ArrayLike, edges: ArrayLike, n: int | None = None) -> FloatArray:
    """Connectivity metric of eq 11: ``m_i = max_{j in N_i} ||q_j - q_i|| / (d_i + 1)``.

    Parameters
    ----------
    q : (n, 2) float
        Positions.
    edges : (E, 2) int
        The neighbourhood graph ``N_i`` (usually the group's edges).
    n : int, optional
        Number of nodes (default ``len(q)``).

    Returns
    -------
    (n,) float; ``NaN`` for an isolated node (``d_i = 0``: the max over an empty set is undefined).
    """
    q = np.asarray(q, dtype=np.float64)
    n = q.shape[0] if n is None else int(n)
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    out = np.full(n, np.nan)
    if e.shape[0] == 0:
        return out
    length = edge_lengths(q, e)
    far = np.full(n, -np.inf)
    np.maximum.at(far, e[:, 0], length)  # unbuffered group-wise max (fast in numpy >= 2)
    np.maximum.at(far, e[:, 1], length)
    deg = np.bincount(e.ravel(), minlength=n)
    has = deg > 0
    out[has] = far[has] / (deg[has] + 1.0)
    return out
