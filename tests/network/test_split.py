"""Tests for pinswarm.network.split: N_min (§3.1), minimal groups and the active split (§3.2)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pinswarm.network import (
    EXHAUSTIVE_MAX,
    WEIGHT_FLOOR,
    Split,
    canonical_edges,
    closeness_weights,
    components,
    exhaustive_split,
    find_split,
    is_minimal,
    n_min,
    proximity_edges,
    restrict_edges,
)
from pinswarm.network import split as split_mod
from pinswarm.params import Params


def test_n_min_and_minimal():
    assert n_min(10, 3) == 3  # §4.1: 10 agents, 3 operators
    assert n_min(9, 1) == 9
    assert n_min(2, 5) == 0
    with pytest.raises(ValueError):
        n_min(10, 0)
    with pytest.raises(ValueError):
        n_min(0, 2)
    assert is_minimal(5, 3) and not is_minimal(6, 3)  # Fig 5: |S| = 4 with N_min = 3 is indivisible
    assert is_minimal(4, 3)


def test_closeness_weights_follow_eq10():
    p = Params()
    q = np.array([[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [1.2999999, 0.0]])
    e = np.array([[0, 1], [0, 2], [0, 3]])
    w = closeness_weights(q, e, p)
    assert w[0] == 1.0  # inside the bump plateau (||0.5||_sigma / r_alpha < h)
    z = p.sigma(1.0) / p.r_alpha
    assert w[1] == pytest.approx(0.5 * (1 + np.cos(np.pi * (z - p.h) / (1 - p.h))), rel=1e-12)
    assert WEIGHT_FLOOR <= w[2] < 1e-10  # at the very edge of the range: tiny but positive
    assert np.all(np.diff(w) < 0)


def check_split(s: Split, members, edges, nmin) -> None:
    members = np.unique(members)
    assert s.part_a.size >= nmin and s.part_b.size >= nmin
    assert np.array_equal(np.union1d(s.part_a, s.part_b), members)
    assert np.intersect1d(s.part_a, s.part_b).size == 0
    assert s.part_a[0] == members[0]
    assert np.all(np.diff(s.part_a) > 0) and np.all(np.diff(s.part_b) > 0)
    n = int(members.max()) + 1
    for part in (s.part_a, s.part_b):
        lab = components(n, edges, part)
        assert lab[part].max() == 0, "a part is disconnected"
    e = restrict_edges(edges, members)
    cross = np.isin(e[:, 0], s.part_a) != np.isin(e[:, 1], s.part_a)
    np.testing.assert_array_equal(s.crossing, e[cross])


@st.composite
def group(draw, max_size=EXHAUSTIVE_MAX):
    """A random group: geometric (proximity at r = 1.3) or random tree + chords on close points."""
    m = draw(st.integers(2, max_size))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    offset = draw(st.integers(0, 5))  # non-contiguous global ids
    ids = np.sort(rng.choice(np.arange(3 * m + offset), m, replace=False))
    q = np.zeros((3 * m + offset, 2))
    if draw(st.booleans()):
        q[ids] = rng.uniform(0, np.sqrt(m) * rng.uniform(0.5, 1.1), (m, 2))
        active = np.zeros(len(q), bool)
        active[ids] = True
        e = proximity_edges(q, 1.3, active)
    else:
        q[ids] = rng.uniform(0, 0.9, (m, 2))
        parent = [int(rng.integers(0, k)) for k in range(1, m)]
        local = [(p, k) for k, p in zip(range(1, m), parent, strict=True)]
        local += [tuple(rng.integers(0, m, 2)) for _ in range(int(rng.integers(0, m)))]
        e = canonical_edges(ids[np.array(local, dtype=np.int64).reshape(-1, 2)])
    nmin = draw(st.integers(1, max(1, m // 2)))
    return ids, e, q, nmin


@settings(max_examples=150, deadline=None)
@given(g=group())
def test_find_split_against_exhaustive(g):
    ids, e, q, nmin = g
    s = find_split(ids, e, q, nmin)
    x = exhaustive_split(ids, e, q, nmin)
    assert (s is None) == (x is None)  # a valid split exists <=> find_split returns one
    if s is not None:
        check_split(s, ids, e, nmin)
        check_split(x, ids, e, nmin)
        assert s.weight >= x.weight - 1e-9 * max(1.0, x.weight)
        assert s.weight == pytest.approx(closeness_weights(q, s.crossing).sum(), rel=1e-12)


@settings(max_examples=100, deadline=None)
@given(g=group())
def test_tree_cut_fallback_is_valid(g):
    ids, e, q, nmin = g
    grp = split_mod._prepare(ids, e, q, None)
    if split_mod.is_minimal(ids.size, nmin) or not split_mod._is_connected(ids.size, grp.local):
        return
    s = split_mod._tree_cut_split(grp, nmin)
    x = split_mod._exhaustive(grp, nmin)
    if x is None:
        assert s is None
    elif s is not None:
        check_split(s, ids, e, nmin)
        assert s.weight >= x.weight - 1e-9 * max(1.0, x.weight)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(13, 120), nmin=st.integers(1, 40))
def test_find_split_large_groups_valid(seed, m, nmin):
    rng = np.random.default_rng(seed)
    q = rng.uniform(0, np.sqrt(m) * 0.8, (m, 2))
    e = proximity_edges(q, 1.3)
    s = find_split(np.arange(m), e, q, nmin)
    if s is not None:
        check_split(s, np.arange(m), e, nmin)


def test_two_clusters_split_at_the_bridge():
    # Two 2x2 squares (side 1) joined by one long edge (1.25): the weak bridge is cut.
    q = np.array([[0, 0], [1, 0], [0, 1], [1, 1], [2.25, 0], [3.25, 0], [2.25, 1], [3.25, 1]], float)
    e = proximity_edges(q, 1.3)
    s = find_split(np.arange(8), e, q, 3)
    assert s is not None
    assert s.part_a.tolist() == [0, 1, 2, 3] and s.part_b.tolist() == [4, 5, 6, 7]
    assert s.crossing.tolist() == [[1, 4], [3, 6]]
    assert find_split(np.arange(8), e, q, 5) is None  # minimal: 8 < 2 * 5


def test_none_cases():
    q = np.array([[0, 0], [1, 0], [2, 0], [10, 0], [11, 0], [12, 0]], float)
    e = proximity_edges(q, 1.3)
    assert find_split(np.arange(6), e, q, 2) is None  # disconnected group
    assert find_split(np.arange(3), e, q, 2) is None  # minimal
    # star: every connected part avoiding the centre is one leaf
    q = np.array([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]], float)
    e = proximity_edges(q, 1.3)
    assert find_split(np.arange(5), e, q, 2) is None
    assert exhaustive_split(np.arange(5), e, q, 2) is None
    s = find_split(np.arange(5), e, q, 1)
    assert s is not None and s.part_b.size == 1
    with pytest.raises(ValueError):
        find_split(np.arange(5), e, q, 0)
    with pytest.raises(ValueError):
        exhaustive_split(np.arange(20), e, np.zeros((20, 2)), 2)


def test_symmetric_tie_break_is_deterministic():
    # A ring of 8 at lattice distance 1: every 4 | 4 cut of two opposite edges has the same weight.
    ang = np.arange(8) * 2 * np.pi / 8
    q = np.stack([np.cos(ang), np.sin(ang)], axis=1) / (2 * np.sin(np.pi / 8))
    e = proximity_edges(q, 1.3)
    assert len(e) == 8
    s = find_split(np.arange(8), e, q, 4)
    x = exhaustive_split(np.arange(8), e, q, 4)
    assert x.part_a.tolist() == [0, 1, 2, 3]  # lexicographically smallest part holding id 0
    assert s.crossing.shape == (2, 2)
    assert s.weight == pytest.approx(x.weight, rel=1e-12)
    again = find_split(np.arange(8)[::-1], e, q, 4)
    assert again.part_a.tolist() == s.part_a.tolist()


def test_sparse_eigensolver_path(monkeypatch):
    rng = np.random.default_rng(7)
    m = 160
    q = rng.uniform(0, np.sqrt(m) * 0.75, (m, 2))
    e = proximity_edges(q, 1.3)
    lab = components(m, e)
    big = np.flatnonzero(lab == np.bincount(lab).argmax())
    dense = find_split(big, e, q, 10)
    monkeypatch.setattr(split_mod, "DENSE_MAX", 20)
    sparse = find_split(big, e, q, 10)
    assert dense is not None and sparse is not None
    check_split(sparse, big, e, 10)
    assert sparse.part_a.tolist() == dense.part_a.tolist()
    assert sparse.weight == pytest.approx(dense.weight, rel=1e-9)


def test_tree_cut_fallback_above_exhaustive_range():
    # m = 19 > EXHAUSTIVE_MAX where no Fiedler prefix cut is valid but a spanning-tree cut is.
    e = np.array(
        [[0, 1], [0, 3], [0, 4], [0, 5], [0, 17], [1, 2], [1, 13], [2, 15], [2, 18], [3, 6], [3, 7]]
        + [[3, 8], [3, 9], [6, 11], [8, 14], [8, 16], [9, 10], [10, 12], [10, 18], [12, 13], [12, 17]]
    )
    q = np.array(
        [[0.079, 0.033], [0.556, 0.668], [0.182, 0.417], [0.144, 0.746], [0.121, 0.506], [0.851, 0.19]]
        + [[0.656, 0.444], [0.775, 0.778], [0.449, 0.423], [0.692, 0.642], [0.297, 0.85], [0.453, 0.222]]
        + [[0.356, 0.361], [0.45, 0.311], [0.413, 0.876], [0.894, 0.231], [0.278, 0.34], [0.208, 0.2]]
        + [[0.437, 0.375]]
    )
    grp = split_mod._prepare(np.arange(19), e, q, None)
    assert split_mod._fiedler_split(grp, 9) is None
    s = find_split(np.arange(19), e, q, 9)
    assert s is not None
    check_split(s, np.arange(19), e, 9)
