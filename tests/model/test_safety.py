"""The safety filter's math (pinswarm.model.safety): the barrier (S1, S2), its invariance, the QP."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import minimize

from pinswarm.model.safety import (
    CONSTRAINED,
    INFEASIBLE,
    SATURATED,
    UNTOUCHED,
    SafetyRows,
    barrier_min_accel,
    barrier_value,
    filter_inputs,
    pair_rows,
    solve_qp,
)

DT = 0.02


def test_min_accel_by_hand():
    # s = 1, v = 0, D = 0.3, A = 3: v'* = A dt - sqrt(A² dt² + 2 A (s - D)).
    v_star = 3 * DT - math.sqrt((3 * DT) ** 2 + 2 * 3 * 0.7)
    assert barrier_min_accel(1.0, 0.0, 0.3, 3.0, DT) == pytest.approx(v_star / DT, rel=1e-12)
    # Already inside the margin: leave it within one tick, v'* = (D - s) / dt.
    assert barrier_min_accel(0.2, -1.0, 0.3, 3.0, DT) == pytest.approx(((0.1 / DT) + 1.0) / DT, rel=1e-12)
    # H by hand: s - D - v² / (2A) when closing, s - D when opening.
    assert barrier_value(1.0, -1.0, 0.3, 2.0) == pytest.approx(0.7 - 0.25)
    assert barrier_value(1.0, 1.0, 0.3, 2.0) == pytest.approx(0.7)


def _step(s, v, a):
    v1 = v + a * DT
    return s + v1 * DT, v1


@given(
    gap=st.floats(0.0, 3.0),
    v=st.floats(-4.0, 4.0),
    brake=st.floats(0.2, 6.0),
    extra=st.floats(0.0, 50.0),
)
def test_barrier_is_forward_invariant_in_1d(gap, v, brake, extra):
    reach = 0.3
    s = reach + gap
    if barrier_value(s, v, reach, brake) < 0:
        return
    a_min = barrier_min_accel(s, v, reach, brake, DT)
    # Braking at A is always admissible from the safe set ...
    assert a_min <= brake + 1e-9
    # ... and every a >= a_min keeps the next state safe, the least one exactly on the boundary.
    s1, v1 = _step(s, v, a_min + extra)
    assert barrier_value(s1, v1, reach, brake) >= -1e-9
    s0, v0 = _step(s, v, a_min)
    assert barrier_value(s0, v0, reach, brake) == pytest.approx(0.0, abs=1e-9) or s0 - reach >= -1e-12


@given(
    x=st.floats(-1.5, 1.5),
    y=st.floats(-1.5, 1.5),
    vx=st.floats(-3, 3),
    vy=st.floats(-3, 3),
    ax=st.floats(-3, 3),
    ay=st.floats(-3, 3),
)
def test_planar_pair_obeys_the_projected_bound(x, y, vx, vy, ax, ay):
    # A pair in the safe set whose relative input meets the row keeps distance >= D at the next tick,
    # and its next state is again in the safe set (distance and opening speed along the new direction).
    reach, brake = 0.3, 3.0
    dq = np.array([x, y])
    s = float(np.hypot(x, y))
    if s <= 1e-9:
        return
    n = dq / s
    dp = np.array([vx, vy])
    v = float(n @ dp)
    if barrier_value(s, v, reach, brake) < 0:
        return
    a_min = barrier_min_accel(s, v, reach, brake, DT)
    a = np.array([ax, ay])
    along = float(n @ a)
    if along < a_min:
        a = a + (a_min - along) * n  # meet the row exactly
    dp1 = dp + a * DT
    dq1 = dq + dp1 * DT
    s1 = float(np.hypot(*dq1))
    assert s1 >= reach - 1e-9
    v1 = float(dq1 @ dp1) / s1
    assert barrier_value(s1, v1, reach, brake) >= -1e-9


def _oracle(u_nom, g, h, u_max):
    cons = [{"type": "ineq", "fun": lambda u, gi=gi, hi=hi: hi - gi @ u} for gi, hi in zip(g, h, strict=True)]
    cons.append({"type": "ineq", "fun": lambda u: u_max**2 - u @ u})
    best = None
    for x0 in (np.zeros(2), u_nom, -u_nom):
        res = minimize(lambda u: float((u - u_nom) @ (u - u_nom)), x0, constraints=cons, method="SLSQP")
        ok = all(c["fun"](res.x) >= -1e-7 for c in cons)
        if ok and (best is None or res.fun < best):
            best = res.fun
    return best


@given(
    seed=st.integers(0, 10_000),
    rows=st.integers(1, 6),
)
def test_qp_matches_a_general_solver(seed, rows):
    rng = np.random.default_rng(seed)
    u_max = 3.0
    u_nom = rng.uniform(-5, 5, 2)
    angle = rng.uniform(0, 2 * np.pi, rows)
    g = np.stack([np.cos(angle), np.sin(angle)], axis=1)
    h = rng.uniform(-2.5, 2.5, rows)
    u, feasible = solve_qp(u_nom[None], g[None], h[None], np.ones((1, rows), dtype=bool), u_max)
    oracle = _oracle(u_nom, g, h, u_max)
    if feasible[0]:
        assert np.all(g @ u[0] <= h + 1e-8)
        assert u[0] @ u[0] <= u_max**2 * (1 + 1e-9)
        if oracle is not None:
            # SLSQP may cross a row by 1e-7, so it may win by a hair.
            assert float((u[0] - u_nom) @ (u[0] - u_nom)) <= oracle + 1e-6 * (1.0 + oracle)
    else:
        # Infeasible: the general solver finds nothing either, and the fallback stays within u_max.
        assert oracle is None
        assert u[0] @ u[0] <= u_max**2 * (1 + 1e-9)


def test_answer_depends_on_the_agents_own_rows_only():
    rng = np.random.default_rng(3)
    u_nom = rng.uniform(-4, 4, (5, 2))
    owner = np.repeat(np.arange(5), [1, 4, 2, 6, 3])
    angle = rng.uniform(0, 2 * np.pi, len(owner))
    rows = SafetyRows(owner, np.stack([np.cos(angle), np.sin(angle)], 1), rng.uniform(-1.5, 0.5, len(owner)))
    together = filter_inputs(u_nom, rows, 3.0)
    for i in range(5):
        mine = owner == i
        alone = filter_inputs(
            u_nom[i : i + 1], SafetyRows(np.zeros(mine.sum(), int), rows.g[mine], rows.h[mine]), 3.0
        )
        assert np.array_equal(alone.u[0], together.u[i])  # bit for bit, whatever the padding
        assert alone.mode[0] == together.mode[i]


def test_modes():
    # Agent 0 sits still (no row binds), agent 1 is saturated, agent 2 meets its row x <= 0.5.
    rows = SafetyRows(np.array([0, 2]), np.array([[1.0, 0.0], [1.0, 0.0]]), np.array([0.5, 0.5]))
    out = filter_inputs(np.array([[0.0, 0.0], [4.0, 0.0], [1.0, 0.0]]), rows, 3.0)
    assert list(out.mode) == [UNTOUCHED, SATURATED, CONSTRAINED]
    assert out.u[1] == pytest.approx([3.0, 0.0])
    assert out.u[2] == pytest.approx([0.5, 0.0])
    # Two opposite rows that both demand motion away: infeasible, least common violation.
    squeeze = SafetyRows(np.array([0, 0]), np.array([[1.0, 0.0], [-1.0, 0.0]]), np.array([-1.0, -2.0]))
    out = filter_inputs(np.array([[0.0, 1.0]]), squeeze, 3.0)
    assert out.mode[0] == INFEASIBLE
    # min t: x <= -1 + t and -x <= -2 + t  ->  t = 1.5, x = 0.5; y keeps its nominal 1.
    assert out.u[0] == pytest.approx([0.5, 1.0], abs=1e-9)


def test_pair_rows_split_the_barrier_half_and_half():
    # Two agents 0.5 m apart closing at 1 m/s: each agent's row asks half of the relative a_min.
    dq = np.array([[0.5, 0.0]])
    dp = np.array([[-1.0, 0.0]])
    rows = pair_rows([0], dq, dp, np.array([[1.0, 0.0]]), reach=0.3, a_brake=1.5, dt=DT, share=0.5)
    a_min = barrier_min_accel(0.5, -1.0, 0.3, 3.0, DT)
    assert rows.g[0] == pytest.approx([1.0, 0.0])
    assert rows.h[0] == pytest.approx(-0.5 * a_min)
    # The same hazard that does not brake: the agent takes all of a_min at its own brake.
    rows = pair_rows([0], dq, dp, np.array([[1.0, 0.0]]), reach=0.3, a_brake=1.5, dt=DT, share=1.0)
    assert rows.h[0] == pytest.approx(-barrier_min_accel(0.5, -1.0, 0.3, 1.5, DT))
