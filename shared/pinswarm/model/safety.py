"""Safety filter: a discrete-time braking barrier on every agent's input (beyond the paper; docs/choices.md).

The paper's control law (eq 17) keeps no guaranteed distance: Olfati-Saber's bounded repulsion fades to
zero at contact, so the cohesion pull of eq 15 can merge agents and a crowded flank can touch an
obstacle. This module filters each agent's nominal input u_nom (eq 17) into the input closest to it that
keeps every sensed pair at least ``D`` apart, with ``|u| <= u_max``:

    u_i = argmin ‖u - u_nom,i‖²   s.t.   g_kᵀ u <= h_k  (one row per sensed hazard k),   ‖u‖ <= u_max.

It follows the safety barrier certificates of Wang, Ames and Egerstedt (IEEE T-RO 2017) for double
integrators (a braking-distance barrier, the pair constraint split half and half between the two
agents, a minimally invasive QP per agent), written for the world's own integrator so that the guarantee
holds tick by tick rather than in continuous time.

**The barrier.** Along the unit vector n from agent i to a hazard (a neighbour, a failed agent, an
obstacle's centre or closest point), with distance s, opening speed v = nᵀ(p_hazard - p_i) and relative
opening acceleration a, the world's semi-implicit Euler gives v' = v + a dt, s' = s + v' dt. The safe set
is

    H(s, v) = s - D - max(0, -v)² / (2A) >= 0                                                  (S1)

(brake at A before reaching D). For a in [a_min, ∞) the next state stays in S1, where

    a_min = (v'* - v) / dt,   v'* = A dt - sqrt(A² dt² + 2A (s - D))  if s >= D,
                              v'* = (D - s) / dt                       otherwise.              (S2)

If H(s, v) >= 0 then a = A is admissible (H(s', v') = H(s, v) + A dt² / 2 when v' < 0), and the
discrete braking distance never exceeds v²/(2A), so S1 is forward invariant. The 2-D distance is at
least the projection (‖Δq'‖ >= nᵀΔq') and the next opening speed along the new direction is at least
v' (Cauchy-Schwarz), so the planar pair obeys the 1-D bound. A circle is taken from its centre
(D = R + clearance), a wall segment from its closest point (D = clearance); the supporting half-plane
then separates the whole obstacle, so no tick can jump through a wall.

**Rows.** With a_brake = ``brake_share · u_max`` per agent:

* live neighbour j (sensed within r, whatever the groups): A = 2 a_brake, D = d_safe, and each agent takes
  half: nᵀ u_i <= -a_min / 2 (j's own filter takes the other half with -n);
* failed agent or obstacle (sensed within r; it does not brake): A = a_brake, nᵀ u_i <= -a_min.

* speed: a hazard is sensed only within r, so the barrier holds from first contact only if nothing
  approaches faster than it can brake within r. :func:`speed_limit` gives the largest speed v_max for
  which a neighbour first sensed (up to one tick of travel inside r) is in S1, and likewise an obstacle;
  one row per moving agent, along its velocity p̂ = p/‖p‖, keeps p̂ᵀ(p + u dt) <= v_row with
  v_row = sqrt(v_max² - (u_max dt)²), so that the speed after the tick (the tangential part of u dt
  included) never exceeds v_max.

A row with h >= u_max can never bind under ‖u‖ <= u_max and is dropped. The rows keep D + ``BUFFER``
(1 cm): in a squeeze the least-violation fallback below lets rows slip. Measured on the mission
benchmark's 200 default missions: by less than the buffer (closest approach 0.3002 m, lowest clearance
0.1049 m); an earlier version of the navigation layer, which pressed a pin towards a wall through its
neighbour, slipped 24.5 mm on a wall row (0.0855 m off the wall, inside the 0.1 m clearance margin but
outside the wall). The run's ``agent_ticks_below_clearance`` counts such ticks.

**The QP.** Two unknowns: the optimum is u_nom itself, its radial projection onto ‖u‖ = u_max, its
projection onto one row's line, the intersection of two rows' lines, or the intersection of one line
with the circle. :func:`solve_qp` evaluates every candidate and keeps the feasible one closest to u_nom
(first in a fixed order on ties), so each agent's answer depends on its own rows only: the same in
every wiring and every shard. When no candidate is feasible (a squeeze the bounded input cannot
resolve), the rows are relaxed by the least common slack t (bisection) and the closest input within the
relaxed rows is taken; such agent-ticks are reported as ``INFEASIBLE``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "CONSTRAINED",
    "INFEASIBLE",
    "SATURATED",
    "UNTOUCHED",
    "FilterResult",
    "SafetyRows",
    "BUFFER",
    "barrier_min_accel",
    "barrier_value",
    "filter_inputs",
    "solve_qp",
    "speed_limit",
    "speed_rows",
]

UNTOUCHED = 0  # u = u_nom
SATURATED = 1  # u = u_nom scaled to ‖u‖ = u_max, no row binds
CONSTRAINED = 2  # a barrier row binds
INFEASIBLE = 3  # no input satisfies every row: least-violation fallback

FEASIBILITY_TOL = 1e-9  # m/s² of slack allowed on a row (and relative on ‖u‖ <= u_max)
BUFFER = 0.01  # m the barrier keeps beyond d_safe and the clearance: it absorbs the fallback's slack
_BISECTION_STEPS = 50


def barrier_value(s, v, reach, brake):
    """H(s, v) = s - D - max(0, -v)² / (2A) (S1). Vectorised; ``reach`` is D, ``brake`` is A."""
    s, v = np.asarray(s, dtype=float), np.asarray(v, dtype=float)
    closing = np.maximum(-v, 0.0)
    return s - reach - closing * closing / (2.0 * brake)


def barrier_min_accel(s, v, reach, brake, dt: float):
    """The least relative opening acceleration that keeps the next tick in the safe set S1 (S2).

    ``s`` distance, ``v`` opening speed (negative when closing), ``reach`` D, ``brake`` A, all
    broadcastable arrays; ``dt`` the world's step.
    """
    s = np.asarray(s, dtype=float)
    v = np.asarray(v, dtype=float)
    gap = s - reach
    ad = brake * dt
    closing_ok = ad - np.sqrt(ad * ad + 2.0 * brake * np.maximum(gap, 0.0))
    v_next = np.where(gap >= 0.0, closing_ok, -gap / dt)
    return (v_next - v) / dt


@dataclass(frozen=True, eq=False)
class SafetyRows:
    """Linear rows gᵀ u_owner <= h of a shard; an owner's rows may be spread, their order is kept."""

    owner: np.ndarray  # (K,) int row index into the shard
    g: np.ndarray  # (K, 2) unit vectors
    h: np.ndarray  # (K,)

    def __len__(self) -> int:
        return len(self.owner)


@dataclass(frozen=True, eq=False)
class FilterResult:
    u: np.ndarray  # (n, 2) filtered input
    mode: np.ndarray  # (n,) int8: UNTOUCHED, SATURATED, CONSTRAINED or INFEASIBLE


def _unit(dq: np.ndarray, fallback) -> tuple[np.ndarray, np.ndarray]:
    """(‖dq‖, dq / ‖dq‖); rows where dq = 0 take ``fallback(rows)`` (an (m, 2) array of unit vectors)."""
    s = np.sqrt(dq[:, 0] * dq[:, 0] + dq[:, 1] * dq[:, 1])
    zero = np.flatnonzero(s <= 0.0)
    if len(zero) == 0:
        return s, dq / s[:, None]
    n = dq / np.where(s > 0.0, s, 1.0)[:, None]
    n[zero] = fallback(zero)
    return s, n


def speed_limit(a_brake: float, sensing: float, d_safe: float, clearance: float, dt: float) -> float:
    """The largest speed v_max at which the barrier holds from first sensing (module docstring).

    Two agents at v_max close at 2 v_max and brake at 2 a_brake: (2v)² / (4 a_brake) + 2 v dt <=
    r - d_safe. An obstacle is approached at v_max and braked at a_brake: v² / (2 a_brake) + v dt <=
    r - clearance. Each is the positive root of a quadratic; v_max is the smaller.
    """
    a = float(a_brake)
    pair = a * (-dt + np.sqrt(dt * dt + (sensing - d_safe) / a))
    static = a * (-dt + np.sqrt(dt * dt + 2.0 * (sensing - clearance) / a))
    return float(min(pair, static))


def speed_rows(p, v_max: float, u_max: float, dt: float) -> SafetyRows:
    """One row per moving agent: p̂ᵀ(p + u dt) <= sqrt(v_max² - (u_max dt)²) (module docstring)."""
    p = np.asarray(p, dtype=float).reshape(-1, 2)
    speed = np.sqrt(p[:, 0] * p[:, 0] + p[:, 1] * p[:, 1])
    moving = np.flatnonzero(speed > 0.0)
    v_row = np.sqrt(max(v_max * v_max - (u_max * dt) ** 2, 0.0))
    g = p[moving] / speed[moving, None]
    return SafetyRows(owner=moving.astype(np.int64), g=g, h=(v_row - speed[moving]) / dt)


def pair_rows(owner, dq, dp, coincident_dir, *, reach, a_brake: float, dt: float, share: float):
    """Rows for hazards at ``dq`` (hazard minus agent) moving at ``dp`` relative to the agent.

    ``share`` is the agent's part of the relative acceleration (1/2 between two filtered agents, 1 for a
    hazard that does not brake); the barrier's A is ``a_brake / share``. ``coincident_dir`` gives n where
    dq = 0: a (K, 2) array, or a function of the row indices returning their (m, 2) unit vectors.
    """
    fallback = coincident_dir if callable(coincident_dir) else (lambda rows: np.asarray(coincident_dir)[rows])
    s, n = _unit(np.asarray(dq, dtype=float).reshape(-1, 2), fallback)
    dp = np.asarray(dp, dtype=float).reshape(-1, 2)
    v = n[:, 0] * dp[:, 0] + n[:, 1] * dp[:, 1]
    a_min = barrier_min_accel(s, v, reach, a_brake / share, dt)
    return SafetyRows(owner=np.asarray(owner, dtype=np.int64), g=n, h=-share * a_min)


def concat_rows(parts: list[SafetyRows]) -> SafetyRows:
    """Rows of several kinds in one table. Not regrouped: :func:`filter_inputs` groups the few rows it
    needs by owner with a stable sort, so an owner's rows keep the order of ``parts``."""
    if not parts:
        return SafetyRows(np.zeros(0, dtype=np.int64), np.zeros((0, 2)), np.zeros(0))
    return SafetyRows(
        np.concatenate([p.owner for p in parts]),
        np.concatenate([p.g for p in parts]),
        np.concatenate([p.h for p in parts]),
    )


def _dot(g, u):
    return g[..., 0] * u[..., 0] + g[..., 1] * u[..., 1]


def _candidates(u_nom, g, h, valid, u_max):
    """Candidate optima (m, C, 2) for agents with rows (m, M) padded by ``valid`` (see module doc)."""
    m, width = h.shape
    norm = np.sqrt(_dot(u_nom, u_nom))
    scale = np.where(norm > u_max, u_max / np.where(norm > 0, norm, 1.0), 1.0)
    radial = u_nom * scale[:, None]
    excess = _dot(g, u_nom[:, None, :]) - h
    proj = u_nom[:, None, :] - excess[..., None] * g
    proj = np.where(valid[..., None], proj, np.nan)
    # Line ∩ circle: h g ± sqrt(u_max² - h²) t, t ⟂ g.
    t = np.stack([-g[..., 1], g[..., 0]], axis=-1)
    rad2 = u_max * u_max - h * h
    ok = valid & (rad2 >= 0.0)
    root = np.sqrt(np.where(ok, rad2, 0.0))
    base = h[..., None] * g
    circ_a = np.where(ok[..., None], base + root[..., None] * t, np.nan)
    circ_b = np.where(ok[..., None], base - root[..., None] * t, np.nan)
    parts = [radial[:, None, :], proj, circ_a, circ_b]
    if width >= 2:
        k, l = np.triu_indices(width, 1)
        g1, g2, h1, h2 = g[:, k], g[:, l], h[:, k], h[:, l]
        det = g1[..., 0] * g2[..., 1] - g1[..., 1] * g2[..., 0]
        ok2 = valid[:, k] & valid[:, l] & (np.abs(det) > 1e-12)
        safe_det = np.where(ok2, det, 1.0)
        x = (h1 * g2[..., 1] - h2 * g1[..., 1]) / safe_det
        y = (g1[..., 0] * h2 - g2[..., 0] * h1) / safe_det
        parts.append(np.where(ok2[..., None], np.stack([x, y], axis=-1), np.nan))
    return np.concatenate(parts, axis=1)


def _best_feasible(u_nom, cand, g, h, valid, u_max):
    """Index of the feasible candidate closest to u_nom, the candidates' feasibility, per agent."""
    lhs = _dot(g[:, None, :, :], cand[:, :, None, :])  # (m, C, M)
    row_ok = (lhs <= h[:, None, :] + FEASIBILITY_TOL) | ~valid[:, None, :]
    norm2 = _dot(cand, cand)
    feasible = row_ok.all(axis=2) & (norm2 <= (u_max * u_max) * (1.0 + 1e-12)) & ~np.isnan(cand[..., 0])
    diff = cand - u_nom[:, None, :]
    dist = np.where(feasible, _dot(diff, diff), np.inf)
    return np.argmin(dist, axis=1), feasible.any(axis=1)


def solve_qp(u_nom, g, h, valid, u_max: float) -> tuple[np.ndarray, np.ndarray]:
    """Solve the per-agent QP of the module docstring for m agents with rows padded to width M.

    ``u_nom`` (m, 2); ``g`` (m, M, 2); ``h`` (m, M); ``valid`` (m, M) bool marks real rows. Returns
    ``(u (m, 2), feasible (m,) bool)``; infeasible agents get the least-common-slack fallback.
    """
    u_nom = np.asarray(u_nom, dtype=float)
    m = len(u_nom)
    if m == 0:
        return np.zeros((0, 2)), np.zeros(0, dtype=bool)
    cand = _candidates(u_nom, g, h, valid, u_max)
    best, feasible = _best_feasible(u_nom, cand, g, h, valid, u_max)
    u = cand[np.arange(m), best]
    bad = np.flatnonzero(~feasible)
    if len(bad):
        u[bad] = _least_violation(u_nom[bad], g[bad], h[bad], valid[bad], u_max)
    return u, feasible


def _least_violation(u_nom, g, h, valid, u_max):
    """Relax every row by the least common slack t that admits an input, then solve (bisection on t)."""
    # u = 0 satisfies every row relaxed by max(-h): an upper bound on t.
    hi = np.max(np.where(valid, np.maximum(-h, 0.0), 0.0), axis=1) + FEASIBILITY_TOL
    lo = np.zeros(len(u_nom))
    for _ in range(_BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        hm = h + mid[:, None]
        cand = _candidates(u_nom, g, hm, valid, u_max)
        _, ok = _best_feasible(u_nom, cand, g, hm, valid, u_max)
        hi = np.where(ok, mid, hi)
        lo = np.where(ok, lo, mid)
    hm = h + hi[:, None]
    cand = _candidates(u_nom, g, hm, valid, u_max)
    best, ok = _best_feasible(u_nom, cand, g, hm, valid, u_max)
    u = cand[np.arange(len(u_nom)), best]
    return np.where(ok[:, None], u, 0.0)


def filter_inputs(u_nom, rows: SafetyRows, u_max: float, active=None) -> FilterResult:
    """Filter a shard's nominal inputs (n, 2) through its rows; ``active`` (n,) False rows pass as 0."""
    u_nom = np.asarray(u_nom, dtype=float).reshape(-1, 2)
    norm = np.sqrt(_dot(u_nom, u_nom))
    over = norm > u_max
    u = np.where(over[:, None], u_nom * (u_max / np.where(over, norm, 1.0))[:, None], u_nom)
    mode = np.where(over, SATURATED, UNTOUCHED).astype(np.int8)
    # Rows that can bind under ‖u‖ <= u_max.
    live = rows.h < u_max
    owner, g, h = rows.owner[live], rows.g[live], rows.h[live]
    if len(owner):
        violated = _dot(g, u[owner]) > h + FEASIBILITY_TOL
        agents = np.unique(owner[violated])
    else:
        agents = np.zeros(0, dtype=np.int64)
    if active is not None:
        agents = agents[np.asarray(active, dtype=bool)[agents]]
    if len(agents):
        pick = np.flatnonzero(np.isin(owner, agents))
        pick = pick[np.argsort(owner[pick], kind="stable")]  # grouped by owner, each in table order
        o, gg, hh = owner[pick], g[pick], h[pick]
        slot = np.searchsorted(agents, o)
        counts = np.bincount(slot, minlength=len(agents))
        width = int(counts.max())
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        col = np.arange(len(o)) - starts[slot]
        G = np.zeros((len(agents), width, 2))
        H = np.zeros((len(agents), width))
        valid = np.zeros((len(agents), width), dtype=bool)
        G[slot, col] = gg
        H[slot, col] = hh
        valid[slot, col] = True
        solved, feasible = solve_qp(u_nom[agents], G, H, valid, u_max)
        u[agents] = solved
        mode[agents] = np.where(feasible, CONSTRAINED, INFEASIBLE)
    if active is not None:
        u[~np.asarray(active, dtype=bool)] = 0.0
    return FilterResult(u=u, mode=mode)
