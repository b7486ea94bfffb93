"""β-agents (Olfati-Saber 2006 §VII; docs/model.md §4.3) including the inside-obstacle rule."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from pinswarm.geometry import Circle, ObstacleSet, Wall
from pinswarm.model import (
    CIRCLE,
    WALL,
    beta_agents,
    beta_agents_for_params,
    beta_pairs,
    inside_push_distance,
    phi_beta,
    sigma_norm_of_distance,
)
from pinswarm.params import Params

P = Params()


def one(q, p, obstacles, r_prime=0.78, **kw):
    ba = beta_agents(np.array([q], dtype=float), np.array([p], dtype=float), obstacles, r_prime, **kw)
    assert len(ba) == 1
    return ba


def outward_force(ba, q):
    """Position part of u^beta (damping removed) for each beta-agent row."""
    dq_hat = ba.q_hat - np.asarray(q, dtype=float)[ba.agent]
    return beta_pairs(dq_hat, np.zeros_like(dq_hat), P)


def test_circle_outside_hand_computed():
    obs = ObstacleSet(circles=(Circle((0.0, 0.0), 1.0),))
    # q = (1.5, 0): mu = 1/1.5 = 2/3, a = (1, 0), q_hat = 2/3 (1.5, 0) + 1/3 (0, 0) = (1, 0)
    # P = diag(0, 1), P p = (0, 2), p_hat = 2/3 (0, 2) = (0, 4/3); |q_hat - q| = 0.5 < 0.78
    ba = one((1.5, 0.0), (1.0, 2.0), obs)
    np.testing.assert_allclose(ba.q_hat, [[1.0, 0.0]], atol=1e-15)
    np.testing.assert_allclose(ba.p_hat, [[0.0, 4.0 / 3.0]], atol=1e-15)
    assert ba.agent.tolist() == [0] and ba.obstacle_kind.tolist() == [CIRCLE]
    assert ba.obstacle_index.tolist() == [0] and ba.inside.tolist() == [False]


def test_circle_outside_diagonal_hand_computed():
    obs = ObstacleSet(circles=(Circle((1.0, 1.0), 2.0),))
    # q - y = (3, 4), |q - y| = 5, mu = 0.4, a = (0.6, 0.8)
    # q_hat = 0.4 (4, 5) + 0.6 (1, 1) = (2.2, 2.6); |q_hat - q| = 3 < r' = 3.5
    # p = (1, 0): P p = (1, 0) - 0.6 (0.6, 0.8) = (0.64, -0.48); p_hat = 0.4 P p = (0.256, -0.192)
    ba = one((4.0, 5.0), (1.0, 0.0), obs, r_prime=3.5, inside_distance=0.3)
    np.testing.assert_allclose(ba.q_hat, [[2.2, 2.6]], rtol=1e-14)
    np.testing.assert_allclose(ba.p_hat, [[0.256, -0.192]], rtol=1e-14)


def test_circle_range_is_strict():
    obs = ObstacleSet(circles=(Circle((0.0, 0.0), 1.0),))
    # |q_hat - q| = 1.5 - 1 = 0.5 exactly = r': excluded
    ba = beta_agents(np.array([[1.5, 0.0], [1.4, 0.0]]), np.zeros((2, 2)), obs, 0.5, inside_distance=0.2)
    assert ba.agent.tolist() == [1]


def test_circle_inside_pushes_outward():
    obs = ObstacleSet(circles=(Circle((0.0, 0.0), 1.0),))
    # depth 0.1 < s_in = 0.2: mirror of the surface point (1, 0) through q: 2 * 0.9 - 1 = 0.8
    ba = one((0.9, 0.0), (-1.0, 1.0), obs, inside_distance=0.2)
    np.testing.assert_allclose(ba.q_hat, [[0.8, 0.0]], atol=1e-15)
    # p = (-1, 1), a = (1, 0): P p = (0, 1), inward normal part dropped: p_hat = (0, 1)
    np.testing.assert_allclose(ba.p_hat, [[0.0, 1.0]], atol=1e-15)
    assert ba.inside.tolist() == [True]
    # depth 0.5 > s_in = 0.2: q_hat = q - 0.2 a = (0.3, 0)
    ba = one((0.5, 0.0), (-1.0, 1.0), obs, inside_distance=0.2)
    np.testing.assert_allclose(ba.q_hat, [[0.3, 0.0]], atol=1e-15)
    force = outward_force(ba, [[0.5, 0.0]])
    assert force[0, 0] > 0.0 and force[0, 1] == 0.0
    # total force, damping included, also outward for an agent moving inward
    total = beta_pairs(ba.q_hat - [0.5, 0.0], ba.p_hat - [-1.0, 1.0], P)
    assert total[0, 0] > 0.0


def test_circle_inside_keeps_outward_velocity():
    obs = ObstacleSet(circles=(Circle((0.0, 0.0), 1.0),))
    # moving outward, p = (2, 3): p_hat = P p + max(p.a, 0) a = (0, 3) + (2, 0) = p -> no damping
    ba = one((0.5, 0.0), (2.0, 3.0), obs, inside_distance=0.2)
    np.testing.assert_allclose(ba.p_hat, [[2.0, 3.0]], atol=1e-15)


def test_circle_deep_inside_is_still_a_neighbour():
    obs = ObstacleSet(circles=(Circle((0.0, 0.0), 10.0),))
    ba = one((3.0, 4.0), (0.0, 0.0), obs)  # depth 5 >> r'
    s_in = inside_push_distance(P)
    # q_hat = q - s_in (0.6, 0.8)
    np.testing.assert_allclose(ba.q_hat, [[3.0 - 0.6 * s_in, 4.0 - 0.8 * s_in]], rtol=1e-14)
    f = outward_force(ba, [[3.0, 4.0]])[0]
    assert f @ np.array([0.6, 0.8]) > 0.0


def test_circle_agent_at_centre_is_deterministic():
    obs = ObstacleSet(circles=(Circle((2.0, -1.0), 1.0),))
    # q == y: outward direction a = (1, 0); q_hat = q - 0.2 (1, 0) = (1.8, -1)
    ba = one((2.0, -1.0), (0.5, -0.5), obs, inside_distance=0.2)
    np.testing.assert_allclose(ba.q_hat, [[1.8, -1.0]], atol=1e-15)
    # P p = (0, -0.5), max(0.5, 0) (1, 0) = (0.5, 0): p_hat = (0.5, -0.5)
    np.testing.assert_allclose(ba.p_hat, [[0.5, -0.5]], atol=1e-15)
    assert ba.inside.tolist() == [True]
    f = outward_force(ba, [[2.0, -1.0]])[0]
    assert f[0] > 0.0 and f[1] == 0.0


def test_wall_interior_hand_computed():
    obs = ObstacleSet(walls=(Wall((0.0, 0.0), (4.0, 0.0)),))
    # closest point (1, 0), t = 0.25; normal (0, 1): P = diag(1, 0); p_hat = (1, 0)
    ba = one((1.0, 0.5), (1.0, -1.0), obs)
    np.testing.assert_allclose(ba.q_hat, [[1.0, 0.0]], atol=1e-15)
    np.testing.assert_allclose(ba.p_hat, [[1.0, 0.0]], atol=1e-15)
    assert ba.obstacle_kind.tolist() == [WALL] and ba.inside.tolist() == [False]
    assert outward_force(ba, [[1.0, 0.5]])[0, 1] > 0.0


def test_wall_endpoint_is_a_zero_radius_circle():
    obs = ObstacleSet(walls=(Wall((0.0, 0.0), (4.0, 0.0)),))
    # q = (4.3, 0.4): closest point is the endpoint (4, 0) at distance 0.5; q_hat = (4, 0), p_hat = 0
    ba = one((4.3, 0.4), (1.0, 1.0), obs)
    np.testing.assert_allclose(ba.q_hat, [[4.0, 0.0]], atol=1e-15)
    np.testing.assert_array_equal(ba.p_hat, [[0.0, 0.0]])
    f = outward_force(ba, [[4.3, 0.4]])[0]
    assert f @ np.array([0.3, 0.4]) > 0.0  # away from the endpoint


def test_agent_on_wall_pushed_to_positive_normal_side():
    # wall direction (1, 0), left normal (0, 1); s_in = 0.2: q_hat = (2, -0.2)
    obs = ObstacleSet(walls=(Wall((0.0, 0.0), (4.0, 0.0)),))
    ba = one((2.0, 0.0), (1.0, -1.0), obs, inside_distance=0.2)
    np.testing.assert_allclose(ba.q_hat, [[2.0, -0.2]], atol=1e-15)
    np.testing.assert_allclose(ba.p_hat, [[1.0, 0.0]], atol=1e-15)  # P p + max(-1, 0) n = (1, 0)
    assert ba.inside.tolist() == [True]
    assert outward_force(ba, [[2.0, 0.0]])[0, 1] > 0.0
    # reversed wall (4,0)->(0,0): left normal (0, -1), push downwards; also at an endpoint
    obs = ObstacleSet(walls=(Wall((4.0, 0.0), (0.0, 0.0)),))
    for q in ((2.0, 0.0), (0.0, 0.0)):
        ba = one(q, (0.0, 0.0), obs, inside_distance=0.2)
        np.testing.assert_allclose(ba.q_hat, [[q[0], 0.2]], atol=1e-15)
        assert outward_force(ba, [q])[0, 1] < 0.0


def test_empty_and_no_obstacles():
    ba = beta_agents(np.zeros((3, 2)), np.zeros((3, 2)), ObstacleSet(), 0.78)
    assert len(ba) == 0 and ba.q_hat.shape == (0, 2) and ba.agent.dtype == np.int64
    obs = ObstacleSet(circles=(Circle((50.0, 50.0), 1.0),), walls=(Wall((60.0, 0.0), (60.0, 5.0)),))
    assert len(beta_agents(np.zeros((3, 2)), np.zeros((3, 2)), obs, 0.78)) == 0
    assert len(beta_agents(np.zeros((0, 2)), np.zeros((0, 2)), obs, 0.78)) == 0


def test_bad_arguments():
    obs = ObstacleSet(circles=(Circle((0.0, 0.0), 1.0),))
    with pytest.raises(ValueError):
        beta_agents(np.zeros((2, 2)), np.zeros((3, 2)), obs, 0.78)
    with pytest.raises(ValueError):
        beta_agents(np.zeros((2, 2)), np.zeros((2, 2)), obs, 0.78, inside_distance=0.78)
    with pytest.raises(ValueError):
        beta_agents(np.zeros((2, 2)), np.zeros((2, 2)), obs, 0.0)


def test_inside_push_distance_maximises_repulsion():
    def strength(s):
        return -phi_beta(sigma_norm_of_distance(s, P.epsilon), P) * s / math.sqrt(1.0 + P.epsilon * s * s)

    s_in = inside_push_distance(P)
    assert 0.0 < s_in < P.d_prime
    assert s_in == pytest.approx(0.435, abs=1e-3)  # Table 1 (dense-grid maximiser 0.43503)
    for ds in (1e-3, 1e-2, 0.1):
        assert strength(s_in) >= strength(s_in - ds) and strength(s_in) >= strength(s_in + ds)
    ba = beta_agents_for_params(
        np.array([[0.0, 0.0]]), np.zeros((1, 2)), ObstacleSet((Circle((0, 0), 2),)), P
    )
    np.testing.assert_allclose(ba.q_hat, [[-s_in, 0.0]])


# --- a loop-based reference of the documented rule, to check the vectorised code and the row order ---


def reference(q, p, obs, r_prime, s_in):
    rows = []
    for i in range(len(q)):
        qi, pi = q[i], p[i]
        for k, c in enumerate(obs.circles):
            y, R = np.array(c.center, dtype=float), c.radius
            dist = math.hypot(*(qi - y))
            a = (qi - y) / dist if dist > 1e-12 else np.array([1.0, 0.0])
            Pp = pi - (pi @ a) * a
            if dist < R:
                s = min(R - dist, s_in)
                rows.append((i, 0, k, qi - s * a, Pp + max(pi @ a, 0.0) * a, True))
            elif dist - R < r_prime:
                mu = R / dist if dist > 1e-12 else 0.0
                rows.append((i, 0, k, mu * qi + (1 - mu) * y, mu * Pp, False))
        for k, w in enumerate(obs.walls):
            s0, s1 = np.array(w.start, dtype=float), np.array(w.end, dtype=float)
            seg = s1 - s0
            L2 = seg @ seg
            t = min(max(((qi - s0) @ seg) / L2, 0.0), 1.0) if L2 > 0 else 0.0
            c = s0 + t * seg
            dist = math.hypot(*(qi - c))
            if dist >= r_prime:
                continue
            u = seg / math.sqrt(L2) if L2 > 0 else np.array([1.0, 0.0])
            n = np.array([-u[1], u[0]])
            Pp = pi - (pi @ n) * n
            if dist <= 1e-12:
                rows.append((i, 1, k, qi - s_in * n, Pp + max(pi @ n, 0.0) * n, True))
            elif 0.0 < t < 1.0:
                rows.append((i, 1, k, c, Pp, False))
            else:
                rows.append((i, 1, k, c, np.zeros(2), False))
    return rows


def random_world(rng, n, n_c, n_w, size=6.0):
    circles = tuple(Circle(tuple(rng.uniform(0, size, 2)), float(rng.uniform(0.0, 1.5))) for _ in range(n_c))
    walls = tuple(Wall(tuple(rng.uniform(0, size, 2)), tuple(rng.uniform(0, size, 2))) for _ in range(n_w))
    q = rng.uniform(0, size, (n, 2))
    p = rng.normal(size=(n, 2))
    return ObstacleSet(circles, walls), q, p


def assert_matches_reference(ba, ref):
    assert len(ba) == len(ref)
    assert ba.agent.tolist() == [r[0] for r in ref]
    assert ba.obstacle_kind.tolist() == [r[1] for r in ref]
    assert ba.obstacle_index.tolist() == [r[2] for r in ref]
    assert ba.inside.tolist() == [r[5] for r in ref]
    if ref:
        np.testing.assert_allclose(ba.q_hat, np.array([r[3] for r in ref]), atol=1e-12)
        np.testing.assert_allclose(ba.p_hat, np.array([r[4] for r in ref]), atol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_vectorised_matches_reference_and_order(seed):
    rng = np.random.default_rng(seed)
    obs, q, p = random_world(rng, 300, 6, 5)
    # put a few agents exactly on centres, on walls and on wall endpoints
    q[0] = obs.circles[0].center
    q[1] = obs.walls[0].start
    q[2] = 0.5 * (np.array(obs.walls[1].start) + np.array(obs.walls[1].end))
    ba = beta_agents(q, p, obs, 0.78, inside_distance=0.3)
    order = np.lexsort((ba.obstacle_index, ba.obstacle_kind, ba.agent))
    np.testing.assert_array_equal(order, np.arange(len(ba)))
    assert_matches_reference(ba, reference(q, p, obs, 0.78, 0.3))
    assert ba.inside[ba.agent == 0].any()


def test_large_swarm_vectorised():
    rng = np.random.default_rng(7)
    obs, q, p = random_world(rng, 100_000, 12, 8, size=100.0)
    obs = ObstacleSet(tuple(Circle(c.center, 3.0 * c.radius + 0.5) for c in obs.circles), obs.walls)
    ba = beta_agents(q, p, obs, 0.78, inside_distance=0.3)
    assert len(ba) > 1000 and ba.inside.any()
    head = 300
    keep = ba.agent < head
    sub = beta_agents(q[:head], p[:head], obs, 0.78, inside_distance=0.3)
    np.testing.assert_array_equal(sub.agent, ba.agent[keep])
    np.testing.assert_array_equal(sub.q_hat, ba.q_hat[keep])
    assert_matches_reference(sub, reference(q[:head], p[:head], obs, 0.78, 0.3))


# --- repulsion direction ---------------------------------------------------------------------------

angles = st.floats(min_value=0.0, max_value=2.0 * math.pi)


@given(
    cx=st.floats(-10, 10),
    cy=st.floats(-10, 10),
    radius=st.floats(0.1, 5.0),
    gap=st.floats(1e-6, 0.78 - 1e-6),
    theta=angles,
)
def test_circle_repulsion_points_away_outside(cx, cy, radius, gap, theta):
    a = np.array([math.cos(theta), math.sin(theta)])
    q = np.array([cx, cy]) + (radius + gap) * a
    ba = one(q, (0.3, -0.2), ObstacleSet(circles=(Circle((cx, cy), radius),)))
    assert not ba.inside[0]
    along = outward_force(ba, [q])[0] @ a
    assert along >= 0.0
    if gap < 0.99 * P.d_prime:
        assert along > 0.0


@given(
    radius=st.floats(0.1, 5.0),
    depth_fraction=st.floats(1e-3, 1.0 - 1e-6),
    theta=angles,
    p=st.tuples(st.floats(-3, 3), st.floats(-3, 3)),
)
def test_circle_repulsion_points_away_inside(radius, depth_fraction, theta, p):
    a = np.array([math.cos(theta), math.sin(theta)])
    q = (radius * (1.0 - depth_fraction)) * a
    ba = one(q, p, ObstacleSet(circles=(Circle((0.0, 0.0), radius),)))
    # (within COINCIDENT_TOL of the centre the direction is the fixed (1, 0): tested above)
    assert ba.inside[0]
    assert outward_force(ba, [q])[0] @ a > 0.0
    # damping never pulls inward
    total = beta_pairs(ba.q_hat - q, ba.p_hat - np.asarray(p), P)[0]
    assert total @ a > 0.0


@given(
    start=st.tuples(st.floats(-5, 5), st.floats(-5, 5)),
    end=st.tuples(st.floats(-5, 5), st.floats(-5, 5)),
    t=st.floats(-0.5, 1.5),
    offset=st.floats(1e-4, 0.7),
    theta=angles,
)
def test_wall_repulsion_points_away(start, end, t, offset, theta):
    s0, s1 = np.array(start), np.array(end)
    base = s0 + min(max(t, 0.0), 1.0) * (s1 - s0)
    q = base + offset * np.array([math.cos(theta), math.sin(theta)])
    ba = beta_agents(q[None], np.zeros((1, 2)), ObstacleSet(walls=(Wall(start, end),)), 0.78)
    if len(ba) == 0:
        return
    away = q - ba.q_hat[0]
    if ba.inside[0]:
        return
    along = outward_force(ba, [q])[0] @ away
    assert along >= 0.0
    if np.linalg.norm(away) < 0.99 * P.d_prime:
        assert along > 0.0
