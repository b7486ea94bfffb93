"""Tests for pinswarm.network.graph: proximity graph (§2.2), edge-list helpers, metric (eq 11)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pinswarm.network import (
    canonical_edges,
    components,
    connectivity_metric,
    degree,
    edge_lengths,
    edges_within,
    hop_counts,
    proximity_edges,
    remove_edges,
    restrict_edges,
)


def brute_edges(q: np.ndarray, r: float, active=None) -> np.ndarray:
    n = len(q)
    i, j = np.triu_indices(n, 1)
    d = q[j] - q[i]
    keep = np.hypot(d[:, 0], d[:, 1]) < r
    if active is not None:
        keep &= active[i] & active[j]
    return np.stack([i[keep], j[keep]], axis=1).astype(np.int64).reshape(-1, 2)


def test_proximity_is_strict():
    q = np.array([[0.0, 0.0], [3.0, 4.0], [0.0, 1.3]])
    assert proximity_edges(q, 5.0).tolist() == [[0, 2], [1, 2]]  # |q1 - q0| = 5 exactly: no edge
    assert proximity_edges(q, np.nextafter(5.0, 6.0)).tolist() == [[0, 1], [0, 2], [1, 2]]
    assert proximity_edges(q, 1.3).tolist() == []  # |q2 - q0| = 1.3 = r exactly
    assert proximity_edges(q, 1.3).dtype == np.int64
    assert proximity_edges(q, 1.3).shape == (0, 2)


def test_proximity_edge_cases():
    assert proximity_edges(np.zeros((0, 2)), 1.0).shape == (0, 2)
    assert proximity_edges(np.zeros((1, 2)), 1.0).shape == (0, 2)
    assert proximity_edges(np.zeros((3, 2)), 0.0).shape == (0, 2)
    assert proximity_edges(np.zeros((3, 2)), 1.0).tolist() == [[0, 1], [0, 2], [1, 2]]
    with pytest.raises(ValueError):
        proximity_edges(np.zeros((3, 3)), 1.0)


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(0, 120),
    r=st.floats(0.05, 3.0),
    use_mask=st.booleans(),
)
def test_proximity_matches_brute_force(seed, n, r, use_mask):
    rng = np.random.default_rng(seed)
    q = rng.uniform(0.0, np.sqrt(max(n, 1)), (n, 2))
    # Snap some points to a grid so that exact distance ties with r are exercised too.
    q[: n // 3] = np.round(q[: n // 3] * 4) / 4
    active = rng.random(n) < 0.7 if use_mask else None
    got = proximity_edges(q, r, active)
    want = brute_edges(q, r, active)
    np.testing.assert_array_equal(got, want)


def test_proximity_grid_ties():
    x, y = np.meshgrid(np.arange(6.0), np.arange(6.0))
    q = np.stack([x.ravel(), y.ravel()], axis=1)
    for r in (1.0, 2.0, np.sqrt(2.0), 1.3):
        np.testing.assert_array_equal(proximity_edges(q, r), brute_edges(q, r))


def test_canonical_and_remove_and_restrict():
    e = canonical_edges([[3, 1], [1, 3], [0, 2], [2, 2], [4, 0]])
    assert e.tolist() == [[0, 2], [0, 4], [1, 3]]
    assert remove_edges(e, [[4, 0]]).tolist() == [[0, 2], [1, 3]]
    assert remove_edges(e, np.empty((0, 2), int)).tolist() == e.tolist()
    assert remove_edges(e, [[5, 9]]).tolist() == e.tolist()
    assert remove_edges(np.empty((0, 2), int), [[0, 1]]).shape == (0, 2)
    assert restrict_edges(e, [0, 4, 1]).tolist() == [[0, 4]]
    assert restrict_edges(e, []).shape == (0, 2)
    assert edges_within(e, [0, 1, 0, 1, 2]).tolist() == [[0, 2], [1, 3]]
    assert edges_within(e, [-1, 1, -1, 1, 2]).tolist() == [[1, 3]]


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 40))
def test_remove_edges_property(seed, n):
    rng = np.random.default_rng(seed)
    e = canonical_edges(rng.integers(0, n, (3 * n, 2)))
    pick = rng.random(len(e)) < 0.4
    out = remove_edges(e, e[pick][:, ::-1])  # reversed orientation is accepted
    np.testing.assert_array_equal(out, e[~pick])


def test_components_labels_and_subset():
    e = np.array([[0, 5], [1, 2], [3, 4], [4, 6]])
    assert components(7, e).tolist() == [0, 1, 1, 2, 2, 0, 2]
    # node 4 removed: 6 is cut off from 3; labels stay ordered by smallest member id
    assert components(7, e, nodes=[0, 1, 3, 5, 6]).tolist() == [0, 1, -1, 2, -1, 0, 3]
    mask = np.array([False, True, True, True, True, False, True])
    assert components(7, e, nodes=mask).tolist() == [-1, 0, 0, 1, 1, -1, 1]
    assert components(3, np.empty((0, 2), int)).tolist() == [0, 1, 2]


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 30))
def test_components_are_ordered_by_min_id(seed, n):
    rng = np.random.default_rng(seed)
    e = canonical_edges(rng.integers(0, n, (n, 2)))
    lab = components(n, e)
    firsts = [int(np.flatnonzero(lab == c)[0]) for c in range(lab.max() + 1)]
    assert firsts == sorted(firsts)
    assert np.all(lab[e[:, 0]] == lab[e[:, 1]])


def test_hop_counts_and_degree():
    e = np.array([[0, 1], [1, 2], [2, 3]])
    h = hop_counts(5, e, [0, 3])
    assert h.shape == (2, 5)
    assert h[0].tolist() == [0, 1, 2, 3, np.inf]
    assert h[1].tolist() == [3, 2, 1, 0, np.inf]
    assert hop_counts(3, np.empty((0, 2), int), [1]).tolist() == [[np.inf, 0, np.inf]]
    assert degree(5, e).tolist() == [1, 2, 2, 1, 0]


def test_metric_hand_values():
    # node 0 has neighbours at 1.0 and 1.2 (the two are 1.56 apart, out of range r = 1.3):
    # m_0 = 1.2 / (2 + 1) = 0.4, m_1 = 1.0 / 2 = 0.5, m_2 = 1.2 / 2 = 0.6; node 3 is isolated: NaN.
    q = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.2], [10.0, 10.0]])
    e = proximity_edges(q, 1.3)
    assert e.tolist() == [[0, 1], [0, 2]]
    m = connectivity_metric(q, e)
    np.testing.assert_allclose(m[:3], [0.4, 0.5, 0.6], rtol=1e-15)
    assert np.isnan(m[3])
    assert np.isnan(connectivity_metric(q, np.empty((0, 2), int), 4)).all()


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 40))
def test_metric_matches_loop(seed, n):
    rng = np.random.default_rng(seed)
    q = rng.uniform(0, np.sqrt(n), (n, 2))
    e = proximity_edges(q, 1.3)
    m = connectivity_metric(q, e, n)
    length = edge_lengths(q, e)
    for i in range(n):
        inc = (e[:, 0] == i) | (e[:, 1] == i)
        if not inc.any():
            assert np.isnan(m[i])
        else:
            assert m[i] == pytest.approx(length[inc].max() / (inc.sum() + 1), rel=1e-15)
