"""Centre drive: the reference that makes a group's centre follow its path at a speed its pin can brake
and turn from (safe model, group-aware operator; docs/choices.md, "Navigation").

Why. The α forces of eq 3 are antisymmetric (a_ij φ_α terms of a pair cancel), so the centre q̄ of a group
of N agents obeys N q̄'' = u_pin + Σ u^β: one pin accelerates, brakes and turns its whole group with at most
its own input, which the safety layer bounds by u_max. A 60-agent group whose pin chases a waypoint some
metres ahead reaches ~1 m/s and then needs u_max/N = 0.05 m/s² to stop: 10 m of overshoot, or a wall. The
paper's operator serves waypoints and leaves the speed to chance; this one serves the *force* the centre
needs, encoded as the pin's eq 16 reference:

* a speed limit along the path (:func:`speed_limit`): at deceleration ``a = A_SHARE·u_max / N`` the
  centre can still slow to each vertex's turn speed and stop at the goal, ``v ≤ √(v_j² + 2 a (s_j − s))``;
  a turn of angle θ at a vertex is taken at ``v_j = √(a ρ / (2 sin(θ/2)))`` with ρ the group's radius (at
  least d), the speed at which the centre's lateral acceleration over an arc of the group's size stays
  within ``a``; never above ``V_CRUISE``;
* the desired centre velocity (:func:`desired_velocity`): towards the served waypoint at that limit, and
  at the goal at most ``√(2 a d)`` and ``d / TAU_GOAL`` (d the centre's distance to the goal), so the group
  comes to rest on it instead of oscillating about it (its eq 16 damping acts on the pin alone: the
  centre's damping ratio is c₂ᵞ / (2 √(c₁ᵞ N)), 0.16 at N = 40);
* the force (:func:`drive_force`): ``F = N (v_des − v̄) / TAU``, its norm capped at ``F_SHARE·u_max``;
* the reference (:func:`pin_reference`): eq 16's non-minimal case ``−c₁(q − q_ref) − c₂(p − p_ref)``
  equals F for ``q_ref = q_pin + F / c₁``, ``p_ref = p_pin``. Minimal groups keep their waypoint: their
  members are held together by eq 15 and packed at d_safe by the safety layer, and a pin pushing such a
  pack is stopped by the filter (tried: the group stalled or ran off the map);
* the gathering (:func:`gather`): once the centre is at rest on the goal (within ``GATHER_AT`` m, slower
  than ``GATHER_SPEED``), members farther than ``GATHER_SHARE`` of the arrival radius from the goal are
  led to it with eq 16's plain form (``Reference.rejoin``), until they are within ``RELEASE_SHARE`` of it
  (a band against members on the edge starting and ending gatherings every few ticks): a group that streamed
  in through a passage otherwise rests as an elongated lattice (the α potential is as low for it as for
  a round one), whose ends lie outside the arrival disc.

All functions are pure elementwise float arithmetic (bit-identical in every wiring).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["F_SHARE", "V_CRUISE", "desired_velocity", "drive_force", "gather", "pin_reference", "speed_limit"]

F_SHARE = 0.8  # part of u_max the pin spends on driving its group's centre
A_SHARE = 0.3  # part of u_max per agent the speed profile budgets for braking and turning
V_CRUISE = 1.0  # m/s: the centre's top speed (below the safety layer's v_max, 1.195 m/s)
TAU = 1.5  # s: time constant of the centre's velocity loop
TAU_GOAL = 2.0  # s: time constant of the last metres to the goal
GATHER_AT = 1.0  # m: the centre this close to the goal ...
GATHER_SPEED = 0.1  # m/s: ... and this slow is at rest on it
GATHER_SHARE = 0.7  # members beyond this part of the arrival radius are gathered
RELEASE_SHARE = 0.5  # ... and led until they are within this part of it (hysteresis)
HOLD = (
    2.0  # a gathering under way holds while the centre is within HOLD x GATHER_AT, below HOLD x GATHER_SPEED
)


def group_deceleration(n: int, u_max: float) -> float:
    """The deceleration ``a = A_SHARE·u_max / N`` (m/s²) the speed profile budgets for a group of ``n``."""
    return A_SHARE * u_max / max(int(n), 1)


def speed_limit(
    waypoints: np.ndarray,
    arc: np.ndarray,
    progress: float,
    a: float,
    radius: float,
    v_cruise: float = V_CRUISE,
) -> float:
    """The highest centre speed (m/s) at arc length ``progress`` from which the group can slow, at
    deceleration ``a``, to the turn speed of every vertex ahead and to 0 at the last waypoint."""
    w = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    s = np.asarray(arc, dtype=float)
    if len(w) < 2:
        return 0.0
    d_in = w[1:-1] - w[:-2]
    d_out = w[2:] - w[1:-1]
    n_in = np.sqrt(d_in[:, 0] ** 2 + d_in[:, 1] ** 2)
    n_out = np.sqrt(d_out[:, 0] ** 2 + d_out[:, 1] ** 2)
    cos = (d_in[:, 0] * d_out[:, 0] + d_in[:, 1] * d_out[:, 1]) / np.maximum(n_in * n_out, 1e-12)
    half_sin = np.sqrt(np.clip((1.0 - cos) / 2.0, 0.0, 1.0))  # sin(θ/2)
    turn = np.sqrt(a * radius / np.maximum(2.0 * half_sin, 1e-9))
    v_at = np.minimum(np.concatenate([turn, [0.0]]), v_cruise)  # vertices 1..K-2, then the goal
    s_at = s[1:]
    ahead = s_at > progress
    if not ahead.any():
        return 0.0
    reach = np.sqrt(v_at[ahead] ** 2 + 2.0 * a * (s_at[ahead] - progress))
    return float(min(v_cruise, reach.min()))


def desired_velocity(centre, target, v_limit: float, a: float, final: bool) -> np.ndarray:
    """The centre's desired velocity: towards ``target`` at ``v_limit``; at the goal (``final``) also at
    most ``√(2 a d)`` and ``d / TAU_GOAL``, d the distance to it."""
    delta = np.asarray(target, dtype=float) - np.asarray(centre, dtype=float)
    dist = math.hypot(float(delta[0]), float(delta[1]))
    if dist <= 1e-9:
        return np.zeros(2)
    speed = v_limit
    if final:
        speed = min(speed, math.sqrt(2.0 * a * dist), dist / TAU_GOAL)
    return delta / dist * speed


def drive_force(n: int, v_centre, v_desired, f_max: float) -> np.ndarray:
    """``F = N (v_des − v̄) / TAU``, its norm capped at ``f_max``: the total input the centre needs."""
    force = max(int(n), 1) * (np.asarray(v_desired, dtype=float) - np.asarray(v_centre, dtype=float)) / TAU
    norm = math.hypot(float(force[0]), float(force[1]))
    if norm > f_max:
        force = force * (f_max / norm)
    return force


def pin_reference(force, c1: float, q_pin, p_pin):
    """(q_ref, p_ref) for which the pin's eq 16 term (non-minimal case) equals ``force``."""
    q_ref = np.asarray(q_pin, dtype=float) + np.asarray(force, dtype=float) / c1
    p_ref = np.asarray(p_pin, dtype=float)
    return (float(q_ref[0]), float(q_ref[1])), (float(p_ref[0]), float(p_ref[1]))


def gather(q, members, pin: int, goal, centre, v_centre, arrival_radius: float, led=()) -> tuple:
    """``(agent, x, y)`` for the members the gathering leads to the goal (module docstring), the pin
    excepted; () while the centre is not at rest on the goal.

    With hysteresis, so that members on the edge do not start and end a gathering every few ticks:
    ``led`` (the agents led on the last tick) are led on until they are within ``RELEASE_SHARE`` of the
    arrival radius, and while any is, the centre counts as at rest up to ``HOLD`` times the distance and
    speed that start a gathering."""
    goal = np.asarray(goal, dtype=float)
    off = np.asarray(centre, dtype=float) - goal
    hold = HOLD if len(led) else 1.0
    if math.hypot(float(off[0]), float(off[1])) > hold * GATHER_AT:
        return ()
    if math.hypot(float(v_centre[0]), float(v_centre[1])) > hold * GATHER_SPEED:
        return ()
    members = np.asarray(members, dtype=np.int64)
    d = np.asarray(q, dtype=float)[members] - goal
    dist = np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2)
    still = np.isin(members, np.asarray(tuple(led), dtype=np.int64)) & (dist > RELEASE_SHARE * arrival_radius)
    far = members[((dist > GATHER_SHARE * arrival_radius) | still) & (members != pin)]
    return tuple((int(i), float(goal[0]), float(goal[1])) for i in far)
