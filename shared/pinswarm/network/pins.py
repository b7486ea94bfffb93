"""Selection of a group's pin (§3.3): controllability-Gramian trace (eq 12), random, or max degree.

Eq 12 with the erratum of docs/model.md §5 (``B_j B_K^T`` is ``B_j B_j^T``): for the group adjacency ``A``
(raw 0/1, used as the dynamics matrix) and the input ``B_j = e_j``,

    trace W_j = sum_{tau=0}^{T-1} || A^tau e_j ||^2.

For symmetric ``A = V diag(l) V^T`` this is ``sum_k V_jk^2 s_k`` with the geometric series
``s_k = sum_{tau<T} l_k^(2 tau)``, evaluated here in the log domain so no horizon overflows.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pinswarm.registry import Registry

from .graph import SMALL_GRAPH, _small_components

__all__ = [
    "PIN_SELECTIONS",
    "PIN_TIE_RTOL",
    "adjacency_matrix",
    "gramian_log_traces",
    "gramian_traces",
    "gramian_traces_exact",
    "PinMethod",
    "select_pin",
]

PIN_TIE_RTOL = 1e-9
"""Gramian traces within this relative tolerance of the maximum are ties (lowest id wins)."""

_LOG_MAX = 700.0  # exp(700) ~ 1e304: largest log-trace returned unscaled by ``gramian_traces``

FloatArray = NDArray[np.float64]


def _check_square(A: ArrayLike) -> FloatArray:
    a = np.asarray(A, dtype=np.float64)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ValueError(f"A must be a square matrix, got shape {a.shape}")
    if not np.array_equal(a, a.T):
        raise ValueError("A must be symmetric (undirected group graph)")
    return a


def _check_horizon(T: int) -> int:
    T = int(T)
    if T < 1:
        raise ValueError(f"horizon T must be >= 1, got {T}")
    return T


def _log_geometric(x: FloatArray, T: int) -> FloatArray:
    """``log sum_{tau<T} x^tau`` for ``x = l^2 >= 0``, exact at ``x = 0`` (0^0 = 1) and ``x = 1``."""
    out = np.empty_like(x)
    zero = x == 0.0
    one = x == 1.0
    lt = (x < 1.0) & ~zero
    gt = x > 1.0
    out[zero] = 0.0
    out[one] = np.log(T)
    lx = np.log(x[lt])  # (1 - x^T) / (1 - x), no overflow for x < 1
    out[lt] = np.log(-np.expm1(T * lx)) - np.log1p(-x[lt])
    lx = np.log(x[gt])  # x^T (1 - x^-T) / (x - 1), in logs
    out[gt] = T * lx + np.log(-np.expm1(-T * lx)) - np.log(x[gt] - 1.0)
    return out


def _components_of_matrix(a: FloatArray) -> tuple[int, NDArray[np.int64]]:
    """``(count, labels)`` of the connected components of the graph whose edges are ``a``'s nonzero
    entries (scipy's ``connected_components`` of ``csr_matrix(a)``). Up to ``SMALL_GRAPH`` nodes a
    union-find gives the same partition without loading scipy.sparse; each component's traces are
    computed on their own, so only the partition matters, not the label order."""
    s = a.shape[0]
    if s <= SMALL_GRAPH:
        i, j = np.nonzero(a)
        labels = _small_components(s, np.stack([i, j], axis=1).astype(np.int64), np.ones(s, dtype=bool))
        return int(labels.max()) + 1, labels
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    return connected_components(csr_matrix(a), directed=False)


def gramian_log_traces(A: ArrayLike, T: int) -> FloatArray:
    """Natural log of ``trace W_j`` (eq 12) for every node ``j``; finite for any horizon ``T >= 1``.

    Closed form via ``numpy.linalg.eigh``: ``trace_j = sum_k V_jk^2 s_k``, evaluated as
    ``logsumexp_k (2 log|V_jk| + log s_k)`` once some ``s_k`` exceeds ``exp(700)``; computed per
    connected component of ``A`` (``trace_j`` depends on ``j``'s component only), so
    rounding noise of one component's eigenvectors cannot leak into another's traces.
    Accuracy: relative ~1e-13 for traces within a few orders of magnitude of their component's largest.
    """
    a = _check_square(A)
    T = _check_horizon(T)
    s = a.shape[0]
    out = np.zeros(s)  # an isolated node's trace is exactly 1 (tau = 0 only)
    if s == 0:
        return out
    ncomp, labels = _components_of_matrix(a)
    for c in range(ncomp):
        idx = np.flatnonzero(labels == c)
        if idx.size == 1:
            continue
        lam, vec = np.linalg.eigh(a[np.ix_(idx, idx)])
        log_s = _log_geometric(lam * lam, T)
        if log_s.max() < _LOG_MAX:  # the series fit in float64: one matrix-vector product
            out[idx] = np.log((vec * vec) @ np.exp(log_s))
            continue
        from scipy.special import logsumexp

        with np.errstate(divide="ignore"):
            log_v2 = 2.0 * np.log(np.abs(vec))
        out[idx] = logsumexp(log_v2 + log_s[None, :], axis=1)
    return out


def gramian_traces(A: ArrayLike, T: int) -> FloatArray:
    """``trace W_j = sum_{tau<T} ||A^tau e_j||^2`` (eq 12, erratum ``B_j B_j^T``), shape ``(s,)``.

    Parameters
    ----------
    A : (s, s) symmetric
        Raw 0/1 adjacency of the group, the dynamics matrix of eq 12.
    T : int
        Control horizon (>= 1).

    Returns
    -------
    The traces. While the largest trace is below ``exp(700)`` (about ``1e304``) the values are
    absolute (accurate to rounding; e.g. ``1 + degree`` at ``T = 2``). Beyond that (raw powers of
    ``A`` overflow float64 from ``T ~ 230`` on dense groups) every trace is divided by the largest,
    so the values are **relative** (max = 1) and the ordering, hence the argmax, is preserved. Use
    ``gramian_log_traces`` for absolute values at any horizon.
    """
    log_t = gramian_log_traces(A, T)
    if log_t.size and log_t.max() > _LOG_MAX:
        log_t = log_t - log_t.max()
    return np.exp(log_t)


def gramian_traces_exact(A: ArrayLike, T: int) -> NDArray:
    """Reference ``trace W_j`` by repeated matrix products ``A^tau`` (tests, small groups).

    If every entry of ``A`` is an integer the computation uses Python ints (object array, exact at
    any horizon); otherwise float64 (may overflow for large ``T``).
    """
    a = _check_square(A)
    T = _check_horizon(T)
    s = a.shape[0]
    if np.all(a == np.round(a)):
        m = np.array([[int(v) for v in row] for row in a], dtype=object).reshape(s, s)
        power = np.identity(s, dtype=np.int64).astype(object)
        total = np.zeros(s, dtype=object)
    else:
        m = a
        power = np.identity(s)
        total = np.zeros(s)
    for _ in range(T):
        total = total + (power * power).sum(axis=0)  # column j of A^tau is A^tau e_j
        power = m @ power
    return total


def adjacency_matrix(members: ArrayLike, edges: ArrayLike) -> FloatArray:
    """Dense 0/1 adjacency (float) of the graph induced by ``members``, rows ordered as ``members``.

    Edges with an end outside ``members`` are ignored.
    """
    ids = np.asarray(members, dtype=np.int64).ravel()
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    s = ids.size
    out = np.zeros((s, s))
    if s == 0 or e.shape[0] == 0:
        return out
    order = np.argsort(ids, kind="stable")
    sorted_ids = ids[order]
    pos = np.searchsorted(sorted_ids, e)
    pos = np.minimum(pos, s - 1)
    inside = np.all(sorted_ids[pos] == e, axis=1)
    loc = order[pos[inside]]
    out[loc[:, 0], loc[:, 1]] = 1.0
    out[loc[:, 1], loc[:, 0]] = 1.0
    np.fill_diagonal(out, 0.0)
    return out


def _lowest_id(members: NDArray[np.int64], candidates: NDArray[np.intp]) -> int:
    return int(members[candidates].min())


@dataclass(frozen=True)
class PinMethod:
    """One pin-selection rule (§3.3), registered in :data:`PIN_SELECTIONS`.

    ``dense(A, ids, rng, horizon)`` picks the pin (a global id from ``ids``) from the group's dense 0/1
    adjacency ``A`` (ordered as ``ids``); it serves groups up to :data:`DENSE_PIN_LIMIT` members.
    ``large(ids, local_edges, rng, horizon)`` is the rule for bigger groups, from the edge list in local
    indices (``(E, 2)``, each edge once); without one, a group above the limit is an error (a scenario
    whose swarm could form one is refused before it runs). ``uses_graph`` False (the random rule) means
    ``A`` is never built or read.
    """

    name: str
    dense: Callable[..., int]
    large: Callable[..., int] | None = None
    uses_graph: bool = True
    description: str = ""


PIN_SELECTIONS: Registry[PinMethod] = Registry("pin_selection", "pin selection method")


def _gramian_dense(a: FloatArray, ids: NDArray[np.int64], rng, horizon: int | None) -> int:
    T = ids.size if horizon is None else horizon
    log_t = gramian_log_traces(a, T)
    tied = np.flatnonzero(log_t >= log_t.max() + np.log1p(-PIN_TIE_RTOL))
    return _lowest_id(ids, tied)


def _gramian_large(ids: NDArray[np.int64], loc: NDArray[np.int64], rng, horizon: int | None) -> int:
    """The long-horizon limit of eq 12: argmax of the leading eigenvector's ``|v_j|`` (see
    :func:`select_pin_in_graph`)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.linalg import eigsh

    s = ids.size
    a = coo_matrix(
        (np.ones(2 * len(loc)), (np.r_[loc[:, 0], loc[:, 1]], np.r_[loc[:, 1], loc[:, 0]])), shape=(s, s)
    ).tocsr()
    _, vec = eigsh(a, k=1, which="LA", v0=np.ones(s), tol=1e-10)
    mag = np.abs(vec[:, 0])
    return _lowest_id(ids, np.flatnonzero(mag >= mag.max() * (1.0 - 1e-9)))


def _random_pick(a, ids: NDArray[np.int64], rng, horizon) -> int:
    if not isinstance(rng, np.random.Generator):
        raise ValueError("method 'random' needs rng, a numpy.random.Generator")
    return int(ids[rng.integers(ids.size)])


def _degree_dense(a: FloatArray, ids: NDArray[np.int64], rng, horizon) -> int:
    deg = a.sum(axis=1)
    return _lowest_id(ids, np.flatnonzero(deg == deg.max()))


def _degree_large(ids: NDArray[np.int64], loc: NDArray[np.int64], rng, horizon) -> int:
    deg = np.bincount(loc.ravel(), minlength=ids.size)
    return _lowest_id(ids, np.flatnonzero(deg == deg.max()))


PIN_SELECTIONS.register(
    PinMethod("gramian", _gramian_dense, _gramian_large, description="argmax trace W_j (eq 12), the paper's")
)
PIN_SELECTIONS.register(
    PinMethod("random", _random_pick, _random_pick, uses_graph=False, description="uniform over the members")
)
PIN_SELECTIONS.register(
    PinMethod("degree", _degree_dense, _degree_large, description="maximum degree, ties to the lowest id")
)


def select_pin(
    method: str,
    A: ArrayLike,
    members: ArrayLike,
    *,
    rng: np.random.Generator | None = None,
    horizon: int | None = None,
) -> int:
    """Choose a group's pin (§3.3) and return its global id.

    Parameters
    ----------
    method : a name in :data:`PIN_SELECTIONS` (built in: "gramian", "random", "degree")
        ``"gramian"``: argmax of ``trace W_j`` (eq 12) over the group, horizon ``T = |S|`` unless
        ``horizon`` is given; traces within ``PIN_TIE_RTOL`` relative of the maximum tie and the lowest
        member id wins. ``"random"``: uniform over the members with ``rng.integers`` (``rng`` required).
        ``"degree"``: maximum degree, ties to the lowest id.
    A : (s, s)
        Raw 0/1 adjacency of the group's induced graph, ordered as ``members`` (``adjacency_matrix``).
    members : (s,) int
        Global ids of the group.
    """
    ids = np.asarray(members, dtype=np.int64).ravel()
    if ids.size == 0:
        raise ValueError("cannot select a pin in an empty group")
    rule = PIN_SELECTIONS.get(method)
    if not rule.uses_graph:
        return rule.dense(A, ids, rng, horizon)
    a = _check_square(A)
    if a.shape[0] != ids.size:
        raise ValueError(f"A is {a.shape[0]}x{a.shape[0]} but the group has {ids.size} members")
    return rule.dense(a, ids, rng, horizon)


DENSE_PIN_LIMIT = 2000  # above this group size a rule needs its large-group form (see below)


def select_pin_in_graph(
    method: str,
    members: ArrayLike,
    edges: ArrayLike,
    *,
    rng: np.random.Generator | None = None,
    horizon: int | None = None,
) -> int:
    """``select_pin`` for a group given by its members and the graph's edge list, at any group size.

    Up to ``DENSE_PIN_LIMIT`` members it is exactly ``select_pin`` on the dense adjacency. Above, each
    rule uses its ``large`` form on the edge list: "degree" and "random" are the same rules, and the
    "gramian" rule uses the limit of eq 12 for a long horizon: trace W_j = sum_k V_jk^2 sum_{tau<T}
    lambda_k^(2 tau) is dominated by the leading eigenvalue, so the pin is the argmax of the leading
    eigenvector's |v_j| (eigenvector centrality), from a sparse eigensolver with a fixed start vector
    (deterministic). This is exact as T -> inf when lambda_1 is simple and the default T = |S| is then far
    beyond the point where the ranking settles. A rule with no large form raises ``ValueError``.
    """
    ids = np.asarray(members, dtype=np.int64).ravel()
    rule = PIN_SELECTIONS.get(method)
    if ids.size <= DENSE_PIN_LIMIT:
        a = adjacency_matrix(ids, edges) if rule.uses_graph else None
        return select_pin(method, a, ids, rng=rng, horizon=horizon)
    if rule.large is None:
        raise ValueError(
            f"pin selection method {method!r} has no large-group form; a group of {ids.size} members "
            f"(above {DENSE_PIN_LIMIT}) needs one"
        )
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    order = np.argsort(ids, kind="stable")
    sorted_ids = ids[order]
    pos = np.minimum(np.searchsorted(sorted_ids, e), ids.size - 1)
    inside = np.all(sorted_ids[pos] == e, axis=1)
    return rule.large(ids, order[pos[inside]], rng, horizon)
