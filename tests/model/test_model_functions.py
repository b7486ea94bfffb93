"""Hand-computed values and properties of pinswarm.model.functions (eqs 4-10)."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from pinswarm.model import (
    adjacency_alpha,
    adjacency_beta,
    bump,
    phi,
    phi_alpha,
    phi_beta,
    sigma1,
    sigma1_vec,
    sigma_grad,
    sigma_norm,
    sigma_norm_of_distance,
)
from pinswarm.params import Params

P = Params()
finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)


def test_sigma_norm_hand_values():
    # |(3,4)|_sigma, eps = 0.5: (sqrt(1 + 0.5*25) - 1) / 0.5 = (sqrt(13.5) - 1) * 2 = 5.3484692283495345
    assert sigma_norm(np.array([3.0, 4.0]), 0.5) == pytest.approx(5.3484692283495345, rel=1e-14)
    assert sigma_norm_of_distance(5.0, 0.5) == pytest.approx(5.3484692283495345, rel=1e-14)
    assert sigma_norm(np.zeros(2), 0.5) == 0.0
    # Table 1: d_alpha = |1|_sigma = 2 (sqrt(1.5) - 1) = 0.4494897427831779
    assert sigma_norm_of_distance(1.0, 0.5) == pytest.approx(0.4494897427831779, rel=1e-14)
    # over the last axis: (2, 3, 2) -> (2, 3)
    z = np.zeros((2, 3, 2))
    z[1, 2] = [3.0, 4.0]
    out = sigma_norm(z, 0.5)
    assert out.shape == (2, 3)
    assert out[1, 2] == pytest.approx(5.3484692283495345, rel=1e-14)
    assert out[0, 0] == 0.0


def test_sigma_grad_hand_values():
    # n = (3,4) / sqrt(1 + 0.5*25) = (3,4) / sqrt(13.5) = (0.816496580927726, 1.0886621079036347)
    n = sigma_grad(np.array([[3.0, 4.0], [0.0, 0.0]]), 0.5)
    np.testing.assert_allclose(n[0], [0.816496580927726, 1.0886621079036347], rtol=1e-14)
    np.testing.assert_array_equal(n[1], [0.0, 0.0])


def test_sigma1_scalar_and_vector_forms():
    assert sigma1(0.0) == 0.0
    # 1 / sqrt(2) = 0.7071067811865475
    assert sigma1(1.0) == pytest.approx(0.7071067811865475, rel=1e-15)
    assert sigma1(-1.0) == pytest.approx(-0.7071067811865475, rel=1e-15)
    assert sigma1(1e300) == pytest.approx(1.0)  # no overflow
    # vector form: (3,4) / sqrt(1 + 25) = (3,4) / sqrt(26) = (0.5883484054145521, 0.7844645405527362)
    np.testing.assert_allclose(sigma1_vec([3.0, 4.0]), [0.5883484054145521, 0.7844645405527362], rtol=1e-14)
    # ... which is NOT elementwise: (3/sqrt(10), 4/sqrt(17)) = (0.9486832980505138, 0.9701425001453319)
    assert not np.allclose(sigma1_vec([3.0, 4.0]), [0.9486832980505138, 0.9701425001453319])


def test_bump_values():
    h = 0.5
    assert bump(0.0, h) == 1.0
    assert bump(0.25, h) == 1.0
    assert bump(h, h) == 1.0  # 0.5 (1 + cos 0) = 1
    assert bump(0.75, h) == pytest.approx(0.5, abs=1e-15)  # (1+h)/2: 0.5 (1 + cos(pi/2)) = 0.5
    assert bump(1.0, h) == pytest.approx(0.0, abs=1e-15)  # 0.5 (1 + cos(pi)) = 0
    assert bump(1.5, h) == 0.0
    assert bump(-0.1, h) == 0.0
    # h = 0.2: x = 0.6 is the ramp's midpoint: (0.6 - 0.2) / 0.8 = 0.5 -> 0.5 (1 + cos(pi/2)) = 0.5
    assert bump(0.6, 0.2) == pytest.approx(0.5, abs=1e-15)
    # h = 0.5, x = 0.625: (0.625 - 0.5)/0.5 = 0.25 -> 0.5 (1 + cos(pi/4)) = 0.8535533905932737
    assert bump(0.625, h) == pytest.approx(0.8535533905932737, rel=1e-14)
    np.testing.assert_allclose(bump(np.array([0.0, 0.75, 2.0]), h), [1.0, 0.5, 0.0], atol=1e-15)


def test_bump_is_continuous_at_h_and_1():
    h, e = 0.5, 1e-9
    assert bump(h - e, h) == 1.0
    assert bump(h + e, h) == pytest.approx(1.0, abs=1e-12)
    assert bump(1.0 - e, h) == pytest.approx(0.0, abs=1e-12)
    assert bump(1.0 + e, h) == 0.0


def test_bump_rejects_bad_plateau():
    with pytest.raises(ValueError):
        bump(0.3, 1.0)


def test_phi_values():
    # a = b = 5: c = 0, phi(0) = 0.5 (10 * 0 + 0) = 0
    assert phi(0.0, 5.0, 5.0) == 0.0
    # phi(1) = 0.5 * 10 * sigma1(1) = 5 / sqrt(2) = 3.5355339059327378
    assert phi(1.0, 5.0, 5.0) == pytest.approx(3.5355339059327378, rel=1e-15)
    # a = 1, b = 4: c = 3 / sqrt(16) = 0.75; phi(-0.75) = 0.5 (5 sigma1(0) + (1 - 4)) = -1.5
    assert phi(-0.75, 1.0, 4.0) == pytest.approx(-1.5, rel=1e-15)
    # a <= b gives phi(0) = 0 for any a, b: 0.5 (5 * 0.75/sqrt(1.5625) - 3) = 0.5 (5 * 0.6 - 3) = 0
    assert phi(0.0, 1.0, 4.0) == pytest.approx(0.0, abs=1e-15)


def test_phi_alpha_values():
    assert abs(phi_alpha(P.d_alpha, P)) <= 1e-15  # phi(0) = 0 with a = b
    assert phi_alpha(0.5 * P.d_alpha, P) < 0.0  # repulsive below d_alpha
    assert phi_alpha(0.5 * (P.d_alpha + P.r_alpha), P) > 0.0  # attractive between d_alpha and r_alpha
    assert phi_alpha(P.r_alpha, P) == pytest.approx(0.0, abs=1e-15)
    assert phi_alpha(2.0 * P.r_alpha, P) == 0.0
    # x = 0: bump(0) = 1, phi(0 - d_alpha) = 5 sigma1(-0.4494897427831779)
    #      = 5 * -0.4494897427831779 / sqrt(1 + 0.20204102886728742)
    #      = -2.2474487139158895 / 1.0963763171773127
    #      = -2.049888052764659
    assert phi_alpha(0.0, P) == pytest.approx(-2.049888052764659, rel=1e-13)


def test_phi_beta_values():
    d_beta = P.d_beta  # 2 (sqrt(1.18) - 1) = 0.17255609824004292
    assert d_beta == pytest.approx(0.17255609824004292, rel=1e-14)
    # x = 0: bump(0) (sigma1(-d_beta) - 1) = -0.17255609824004292 / sqrt(1.0297756070398274) - 1
    #      = -1.1700430992910285
    assert phi_beta(0.0, P) == pytest.approx(-1.1700430992910285, rel=1e-13)
    assert phi_beta(d_beta, P) == pytest.approx(0.0, abs=1e-15)
    assert phi_beta(1.5 * d_beta, P) == 0.0


@given(st.floats(min_value=-1e6, max_value=1e6, allow_nan=False))
def test_phi_beta_nonpositive_and_zero_beyond_d_beta(x):
    value = phi_beta(x, P)
    assert value <= 0.0
    if x >= P.d_beta:
        assert value == 0.0


def test_adjacencies():
    assert adjacency_alpha(0.0, P) == 1.0
    assert adjacency_alpha(0.75 * P.r_alpha, P) == pytest.approx(0.5, abs=1e-15)
    assert adjacency_alpha(P.r_alpha, P) == pytest.approx(0.0, abs=1e-15)
    assert adjacency_beta(0.0, P) == 1.0
    assert adjacency_beta(0.75 * P.d_beta, P) == pytest.approx(0.5, abs=1e-15)
    assert adjacency_beta(1.01 * P.d_beta, P) == 0.0


@given(
    st.floats(min_value=-1e3, max_value=1e3, allow_nan=False),
    st.floats(min_value=-1e3, max_value=1e3, allow_nan=False),
    st.floats(min_value=1.0, max_value=1e3),
    st.floats(min_value=0.01, max_value=0.99),
)
def test_sigma_norm_monotone_in_norm(x, y, scale, eps):
    z = np.array([x, y])
    small, large = sigma_norm(z, eps), sigma_norm(scale * z, eps)
    assert small >= 0.0
    assert small <= large * (1.0 + 1e-12)


@given(st.lists(st.floats(min_value=0.0, max_value=1e4), min_size=2, max_size=20))
def test_sigma_norm_of_distance_monotone(dists):
    d = np.sort(np.array(dists))
    s = sigma_norm_of_distance(d, 0.5)
    assert np.all(np.diff(s) >= -1e-12 * s[1:])


@given(st.floats(allow_nan=False), st.floats(min_value=0.01, max_value=0.99))
def test_bump_in_unit_interval(x, h):
    value = bump(x, h)
    assert 0.0 <= value <= 1.0


def test_sigma_norm_agrees_with_params_sigma():
    for dist in (0.0, 0.3, 1.0, 1.3, 7.0):
        assert sigma_norm_of_distance(dist, P.epsilon) == pytest.approx(P.sigma(dist), rel=1e-12, abs=1e-15)
    assert sigma_norm_of_distance(P.r, P.epsilon) == pytest.approx(P.r_alpha, rel=1e-14)
    assert math.isclose(sigma_norm(np.array([0.6, 0.0]), P.epsilon), P.d_beta, rel_tol=1e-14)
