"""Control terms of eqs 3, 15, 16 (pinswarm.model.terms)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pinswarm.model import (
    alpha_pairs,
    beta_pairs,
    cohesion_term,
    gamma_term,
    gamma_term_minimal,
    sum_by_owner,
)
from pinswarm.params import Params

P = Params()


def test_alpha_pairs_hand_computed():
    dq = np.array([[1.0, 0.0], [0.5, 0.0], [0.5, 0.0], [1.3, 0.0], [2.0, 0.0]])
    dp = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 2.0], [1.0, 2.0], [1.0, 2.0]])
    out = alpha_pairs(dq, dp, P)
    # row 0: |dq| = d -> |dq|_sigma = d_alpha -> phi_alpha = 0, dp = 0 -> 0 (up to rounding of d_alpha)
    np.testing.assert_allclose(out[0], [0.0, 0.0], atol=1e-14)
    # row 1: s = 2 (sqrt(1 + 0.5*0.25) - 1) = 0.12132034355964239, s / r_alpha = 0.1693 < h -> bump = 1
    #   phi(s - d_alpha) = 5 sigma1(0.12132034355964239 - 0.4494897427831779 = -0.3281693992235355)
    #                    = 5 * -0.3281693992235355 / sqrt(1.107695...) = -1.5590425143111475
    #   n = 0.5 / sqrt(1.125) = 0.47140452079103173
    #   c1 * phi * n = 2 * -1.5590425143111475 * 0.47140452079103173 = -1.4698793787033835
    np.testing.assert_allclose(out[1], [-1.4698793787033835, 0.0], rtol=1e-13)
    # row 2: + c2 * a_ij * dp = 2.83 * 1 * (1, 2) = (2.83, 5.66)
    np.testing.assert_allclose(out[2], [-1.4698793787033835 + 2.83, 5.66], rtol=1e-13)
    # rows 3, 4: |dq| >= r -> a_ij = 0 and phi_alpha = 0
    np.testing.assert_allclose(out[3], [0.0, 0.0], atol=1e-15)
    np.testing.assert_array_equal(out[4], [0.0, 0.0])


def test_beta_pairs_hand_computed():
    dq_hat = np.array([[0.2, 0.0], [0.0, 0.7]])
    dp_hat = np.array([[-1.0, 0.5], [1.0, 1.0]])
    out = beta_pairs(dq_hat, dp_hat, P)
    # row 0: s = 2 (sqrt(1 + 0.5*0.04) - 1) = 0.01990098767241566, s / d_beta = 0.1153 < h -> b_ik = 1
    #   phi_beta = sigma1(0.01990098767241566 - 0.17255609824004292 = -0.15265511056762726) - 1
    #            = -1.1509069010684592;  n_hat = 0.2 / sqrt(1.02) = 0.19802950859533486
    #   c1 * phi_beta * n_hat = 3 * -1.1509069010684592 * 0.19802950859533486 = -0.6837405841727
    #   + c2 * b * dp_hat = 3.46 * (-1, 0.5) = (-3.46, 1.73)
    np.testing.assert_allclose(out[0], [-0.6837405841727 - 3.46, 1.73], rtol=1e-12)
    # row 1: |dq_hat| = 0.7 > d' = 0.6 -> phi_beta = 0 and b_ik = 0
    np.testing.assert_array_equal(out[1], [0.0, 0.0])


def test_pair_terms_accept_empty_input():
    assert alpha_pairs(np.zeros((0, 2)), np.zeros((0, 2)), P).shape == (0, 2)
    assert beta_pairs(np.zeros((0, 2)), np.zeros((0, 2)), P).shape == (0, 2)
    with pytest.raises(ValueError):
        alpha_pairs(np.zeros(2), np.zeros(2), P)


def test_sum_by_owner():
    values = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
    # agent 0: (1+5, 2+6) = (6, 8); agent 2: (3, 4); agents 1, 3: nothing
    out = sum_by_owner(values, np.array([0, 2, 0]), 4)
    np.testing.assert_array_equal(out, [[6.0, 8.0], [0.0, 0.0], [3.0, 4.0], [0.0, 0.0]])
    np.testing.assert_array_equal(sum_by_owner(np.zeros((0, 2)), np.zeros(0, dtype=int), 3), np.zeros((3, 2)))
    with pytest.raises(ValueError):
        sum_by_owner(values, np.array([0, 4, 0]), 4)


def test_gamma_term_forms():
    q, p = np.array([[0.0, 0.0]]), np.array([[1.0, 1.0]])
    q_ref, p_ref = np.array([[3.0, 4.0]]), np.array([[0.0, 0.0]])
    # eq 16: 1 * (3, 4) + 2 * (-1, -1) = (1, 2)
    np.testing.assert_allclose(gamma_term(q, p, q_ref, p_ref, P), [[1.0, 2.0]])
    # eq 3: 1 * (3, 4)/sqrt(26) + 2 * (-1, -1) = (0.5883484054145521 - 2, 0.7844645405527362 - 2)
    eq3 = Params(gamma_form="eq3")
    np.testing.assert_allclose(
        gamma_term(q, p, q_ref, p_ref, eq3),
        [[0.5883484054145521 - 2.0, 0.7844645405527362 - 2.0]],
        rtol=1e-14,
    )


def test_gamma_term_minimal_uses_virtual_node():
    q_vn, p_vn = np.array([[1.0, 1.0]]), np.array([[0.5, 0.0]])
    q_goal, p_goal = np.array([[2.0, 3.0]]), np.array([[0.0, 0.0]])
    # eq 16 minimal: 1 * ((2, 3) - (1, 1)) + 2 * ((0, 0) - (0.5, 0)) = (1 - 1, 2) = (0, 2)
    np.testing.assert_allclose(gamma_term_minimal(q_vn, p_vn, q_goal, p_goal, P), [[0.0, 2.0]])
    # eq 3 form: (1, 2)/sqrt(6) + (-1, 0) = (0.4082482904638631 - 1, 0.8164965809277261)
    np.testing.assert_allclose(
        gamma_term_minimal(q_vn, p_vn, q_goal, p_goal, Params(gamma_form="eq3")),
        [[0.4082482904638631 - 1.0, 0.8164965809277261]],
        rtol=1e-14,
    )


def test_cohesion_term():
    q, p = np.array([[1.0, 2.0], [0.0, 0.0]]), np.array([[0.0, 1.0], [0.0, 0.0]])
    q_vn, p_vn = np.array([[0.0, 0.0], [0.0, 0.0]]), np.array([[1.0, 1.0], [0.0, 0.0]])
    # row 0: 1 * (-1, -2) + 2 * (1, 0) = (1, -2); row 1: 0
    np.testing.assert_allclose(cohesion_term(q, p, q_vn, p_vn, P), [[1.0, -2.0], [0.0, 0.0]])


@settings(max_examples=60, deadline=None)
@given(
    q=arrays(np.float64, st.tuples(st.integers(2, 12), st.just(2)), elements=st.floats(0.0, 3.0)),
    data=st.data(),
)
def test_alpha_forces_of_pin_free_swarm_sum_to_zero(q, data):
    n = len(q)
    p = data.draw(arrays(np.float64, (n, 2), elements=st.floats(-2.0, 2.0)))
    i, j = np.nonzero(~np.eye(n, dtype=bool))
    dq = q[j] - q[i]
    within = np.linalg.norm(dq, axis=1) < P.r
    i, j = i[within], j[within]
    pairs = alpha_pairs(q[j] - q[i], p[j] - p[i], P)
    u = sum_by_owner(pairs, i, n)
    scale = 1.0 + np.abs(pairs).sum()
    np.testing.assert_allclose(u.sum(axis=0), [0.0, 0.0], atol=1e-12 * scale)
    # and pair by pair: the (j, i) row is the negation of the (i, j) row
    reverse = alpha_pairs(q[i] - q[j], p[i] - p[j], P)
    np.testing.assert_allclose(reverse, -pairs, atol=1e-15)
