"""Tests for pinswarm.network.pins: Gramian traces (eq 12) and pin selection (§3.3)."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pinswarm.network import (
    PIN_TIE_RTOL,
    adjacency_matrix,
    gramian_log_traces,
    gramian_traces,
    gramian_traces_exact,
    select_pin,
)


@st.composite
def adjacency(draw, min_size=1, max_size=10):
    s = draw(st.integers(min_size, max_size))
    bits = draw(st.lists(st.booleans(), min_size=s * (s - 1) // 2, max_size=s * (s - 1) // 2))
    a = np.zeros((s, s))
    iu = np.triu_indices(s, 1)
    a[iu] = np.array(bits, dtype=float)
    return a + a.T


def path(n: int) -> np.ndarray:
    a = np.zeros((n, n))
    i = np.arange(n - 1)
    a[i, i + 1] = a[i + 1, i] = 1.0
    return a


def exact_pick(a: np.ndarray, ids: list[int], T: int) -> int:
    """The documented tie rule on exact (Python int) traces: lowest id within PIN_TIE_RTOL of the max."""
    t = [int(v) for v in gramian_traces_exact(a, T)]
    top = max(t)
    tol = Fraction(PIN_TIE_RTOL)
    return min(ids[j] for j, v in enumerate(t) if Fraction(v) >= top * (1 - tol))


@settings(max_examples=60, deadline=None)
@given(a=adjacency())
def test_trace_is_one_plus_degree_at_T2(a):
    # tau = 0: ||e_j||^2 = 1; tau = 1: ||A e_j||^2 = sum_i A_ij^2 = d_j for a 0/1 matrix.
    np.testing.assert_allclose(gramian_traces(a, 2), 1.0 + a.sum(axis=0), rtol=1e-12)
    assert [int(v) for v in gramian_traces_exact(a, 2)] == (1 + a.sum(axis=0)).astype(int).tolist()


def test_path_graph_T5_by_hand():
    # Path 0-1-2-3-4, columns A^tau e_j for tau = 0..4, squared norms summed:
    # node 0: e0 | e1 | e0+e2 | 2e1+e3 | 2e0+3e2+e4      -> 1 + 1 + 2 + 5 + 14  = 23
    # node 1: e1 | e0+e2 | 2e1+e3 | 2e0+3e2+e4 | 5e1+4e3 -> 1 + 2 + 5 + 14 + 41 = 63
    # node 2: e2 | e1+e3 | e0+2e2+e4 | 3e1+3e3 | 3e0+6e2+3e4 -> 1 + 2 + 6 + 18 + 54 = 81
    # nodes 3, 4 mirror nodes 1, 0.
    want = [23, 63, 81, 63, 23]
    assert [int(v) for v in gramian_traces_exact(path(5), 5)] == want
    np.testing.assert_allclose(gramian_traces(path(5), 5), want, rtol=1e-13)
    assert select_pin("gramian", path(5), [0, 1, 2, 3, 4]) == 2


@settings(max_examples=60, deadline=None)
@given(a=adjacency(max_size=9), T=st.integers(1, 30))
def test_closed_form_matches_matvec(a, T):
    exact = np.array([float(v) for v in gramian_traces_exact(a, T)])
    np.testing.assert_allclose(gramian_traces(a, T), exact, rtol=1e-9)


def test_exact_float_branch():
    a = path(4) * 0.5  # non-integer entries: float matvecs
    t = gramian_traces_exact(a, 3)
    assert t.dtype == np.float64
    np.testing.assert_allclose(gramian_traces(a, 3), t, rtol=1e-12)


@settings(max_examples=40, deadline=None)
@given(a=adjacency(min_size=2, max_size=8), T=st.sampled_from([230, 400, 1000]))
def test_large_horizon_no_overflow_and_exact_argmax(a, T):
    t = gramian_traces(a, T)
    assert np.all(np.isfinite(t)) and np.all(t >= 0)  # relative values may underflow to 0
    exact = [int(v) for v in gramian_traces_exact(a, T)]
    top = max(exact)
    rel = np.array([float(Fraction(v, top)) for v in exact])
    np.testing.assert_allclose(t / t.max(), rel, rtol=1e-9, atol=1e-300)
    log_t = gramian_log_traces(a, T)  # absolute, at any horizon; math.log takes Python ints exactly
    np.testing.assert_allclose(log_t, [math.log(v) for v in exact], rtol=1e-12, atol=1e-12)
    ids = list(range(100, 100 + len(a)))
    assert select_pin("gramian", a, ids, horizon=T) == exact_pick(a, ids, T)


def test_large_horizon_is_relative_only_when_needed():
    a = np.ones((6, 6)) - np.eye(6)  # K6: spectral radius 5, 25^T overflows float64 for T >~ 220
    assert np.allclose(gramian_traces(a, 50), [float(v) for v in gramian_traces_exact(a, 50)], rtol=1e-10)
    t = gramian_traces(a, 400)
    np.testing.assert_allclose(t, 1.0, rtol=1e-12)  # scaled: max = 1


def test_isolated_nodes_and_zero_eigenvalues():
    a = np.zeros((3, 3))  # A = 0: only tau = 0 contributes (0^0 = 1)
    np.testing.assert_array_equal(gramian_traces(a, 7), [1.0, 1.0, 1.0])
    a = np.array([[0, 1.0], [1.0, 0]])  # eigenvalues +-1: every term is 1
    np.testing.assert_allclose(gramian_traces(a, 9), [9.0, 9.0], rtol=1e-13)
    np.testing.assert_allclose(gramian_traces(a, 10**6), [1.0e6, 1.0e6], rtol=1e-9)


@pytest.mark.parametrize("n", [3, 4, 6, 7])
def test_cycle_ties_pick_lowest_id(n):
    a = np.zeros((n, n))
    i = np.arange(n)
    a[i, (i + 1) % n] = a[(i + 1) % n, i] = 1.0
    ids = [50, 7, 33, 12, 90, 41, 5][:n]
    for T in (1, 2, n, 40, 400):
        assert select_pin("gramian", a, ids, horizon=T) == min(ids)
    assert select_pin("degree", a, ids) == min(ids)


def test_star_center_is_most_controllable():
    a = np.zeros((5, 5))
    a[0, 1:] = a[1:, 0] = 1.0
    assert select_pin("gramian", a, [9, 1, 2, 3, 4]) == 9
    assert select_pin("degree", a, [9, 1, 2, 3, 4]) == 9


def test_random_pin_uses_generator():
    ids = [4, 8, 15, 16, 23, 42]
    a = np.zeros((6, 6))
    rng = np.random.default_rng(3)
    picks = [select_pin("random", a, ids, rng=rng) for _ in range(200)]
    assert set(picks) == set(ids)
    again = np.random.default_rng(3)
    assert picks == [select_pin("random", a, ids, rng=again) for _ in range(200)]
    with pytest.raises(ValueError, match="Generator"):
        select_pin("random", a, ids)


def test_select_pin_errors():
    a = path(3)
    with pytest.raises(ValueError, match="unknown pin selection method 'best'"):
        select_pin("best", a, [0, 1, 2])
    with pytest.raises(ValueError):
        select_pin("gramian", a, [0, 1])
    with pytest.raises(ValueError):
        select_pin("gramian", a, [])
    with pytest.raises(ValueError):
        gramian_traces(a, 0)
    with pytest.raises(ValueError):
        gramian_traces(np.triu(a), 3)


def test_adjacency_matrix_follows_member_order():
    edges = np.array([[1, 5], [2, 5], [5, 9], [0, 1]])
    a = adjacency_matrix([9, 5, 2], edges)
    assert a.tolist() == [[0, 1, 0], [1, 0, 1], [0, 1, 0]]
    assert adjacency_matrix([3], edges).tolist() == [[0.0]]
    assert adjacency_matrix([], edges).shape == (0, 0)
