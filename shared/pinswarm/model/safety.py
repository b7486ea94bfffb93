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

from pinswarm.kernels import f64, i64, lib, u8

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
    "shard_rows",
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
    broadcastable arrays; ``dt`` the world's step. Compiled (``min_accel`` of kernels/safety.c, the
    function the rows use).
    """
    s, v, reach, brake = (
        f64(x) for x in np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (s, v, reach, brake)))
    )
    out = np.empty(s.shape)
    lib().min_accel(s.size, s, v, reach, brake, float(dt), out)
    return out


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
    p = f64(p).reshape(-1, 2)
    table = _Table(len(p))
    table.speed(p, v_max, u_max, dt)
    return table.rows()


def pair_rows(owner, dq, dp, coincident_dir, *, reach, a_brake: float, dt: float, share: float, ids=None):
    """Rows for hazards at ``dq`` (hazard minus agent) moving at ``dp`` relative to the agent.

    ``share`` is the agent's part of the relative acceleration (1/2 between two filtered agents, 1 for a
    hazard that does not brake); the barrier's A is ``a_brake / share``. ``coincident_dir`` gives n where
    dq = 0: a (K, 2) array, or, with ``ids`` (the shard's global ids), the neighbours' ids (K,): a
    coincident pair then takes opposite unit vectors by id order (+x towards the larger id).
    ``reach``: D, a scalar or (K,). Compiled (``pk_barrier_rows``).
    """
    table = _Table(len(owner))
    table.barrier(owner, dq, dp, coincident_dir, reach=reach, a_brake=a_brake, dt=dt, share=share, ids=ids)
    return table.rows()


class _Table:
    """A row table filled in place, part after part, by the kernels (no concatenation)."""

    def __init__(self, size: int):
        self.owner, self.g, self.h = np.empty(size, dtype=np.int64), np.empty((size, 2)), np.empty(size)
        self.used = 0

    def barrier(self, owner, dq, dp, coincident_dir, *, reach, a_brake, dt, share, ids=None) -> None:
        """Append :func:`pair_rows`' rows."""
        k, at = len(owner), self.used
        dq, dp = f64(dq).reshape(-1, 2), f64(dp).reshape(-1, 2)
        self.owner[at : at + k] = owner
        reach_arr = None if np.ndim(reach) == 0 else f64(reach)
        if ids is None:
            fallback, nbr_id = f64(coincident_dir).reshape(-1, 2), None
        else:
            fallback, nbr_id, ids = None, i64(coincident_dir), i64(ids)
        lib().barrier_rows(
            k, dq, dp, reach_arr, float(reach) if reach_arr is None else 0.0, fallback,
            self.owner[at:], nbr_id, ids, float(a_brake / share), float(dt), float(share),
            self.g[at:], self.h[at:],
        )  # fmt: skip
        self.used += k

    def speed(self, p, v_max: float, u_max: float, dt: float) -> None:
        """Append :func:`speed_rows`' rows."""
        v_row = np.sqrt(max(v_max * v_max - (u_max * dt) ** 2, 0.0))
        at = self.used
        self.used += lib().speed_rows(
            len(p), p, float(v_row), float(dt), self.owner[at:], self.g[at:], self.h[at:]
        )

    def rows(self) -> SafetyRows:
        k = self.used
        return SafetyRows(owner=self.owner[:k], g=self.g[:k], h=self.h[:k])


def shard_rows(pairs, statics, p, *, d_safe: float, a_brake: float, v_max: float, u_max: float, dt: float):
    """The rows of a shard in one table: ``pairs`` (owner, neighbour id, dq, dp, the shard's ids: half the
    barrier each, reach ``d_safe``), then ``statics`` (owner, dq, dp, reach, fallback n: the whole
    barrier), then :func:`speed_rows` of ``p``. The same rows as :func:`pair_rows` twice and
    :func:`speed_rows`, in that order."""
    p = f64(p).reshape(-1, 2)
    table = _Table(len(pairs[0]) + len(statics[0]) + len(p))
    owner, nbr_id, dq, dp, ids = pairs
    table.barrier(owner, dq, dp, nbr_id, reach=d_safe, a_brake=a_brake, dt=dt, share=0.5, ids=ids)
    owner, dq, dp, reach, fallback = statics
    table.barrier(owner, dq, dp, fallback, reach=reach, a_brake=a_brake, dt=dt, share=1.0)
    table.speed(p, v_max, u_max, dt)
    return table.rows()


def solve_qp(u_nom, g, h, valid, u_max: float) -> tuple[np.ndarray, np.ndarray]:
    """Solve the per-agent QP of the module docstring for m agents with rows padded to width M.

    ``u_nom`` (m, 2); ``g`` (m, M, 2); ``h`` (m, M); ``valid`` (m, M) bool marks real rows. Returns
    ``(u (m, 2), feasible (m,) bool)``; infeasible agents get the least-common-slack fallback.
    Compiled (``solve_one`` of kernels/safety.c, which :func:`filter_inputs` runs too).
    """
    u_nom = f64(u_nom).reshape(-1, 2)
    m = len(u_nom)
    if m == 0:
        return np.zeros((0, 2)), np.zeros(0, dtype=bool)
    g, h, valid = f64(g), f64(h), u8(np.asarray(valid, dtype=bool))
    width = h.shape[1]
    u, ok = np.empty((m, 2)), np.empty(m, dtype=bool)
    rg, rh = np.empty((max(width, 1), 2)), np.empty(max(width, 1))
    lib().solve_qp(m, width, u_nom, g, h, valid, float(u_max), u, ok, rg, rh)
    return u, ok


def filter_inputs(u_nom, rows: SafetyRows, u_max: float, active=None) -> FilterResult:
    """Filter a shard's nominal inputs (n, 2) through its rows; ``active`` (n,) False rows pass as 0.

    Every input above u_max is scaled onto ‖u‖ = u_max (SATURATED); an active agent with a row that can
    bind (h < u_max) and is violated gets the QP over those rows, in table order (CONSTRAINED, or
    INFEASIBLE with the fallback). Compiled (``pk_filter``).
    """
    u_nom = f64(u_nom).reshape(-1, 2)
    n = len(u_nom)
    u, mode = np.empty((n, 2)), np.empty(n, dtype=np.int8)
    owner, g, h = i64(rows.owner), f64(rows.g).reshape(-1, 2), f64(rows.h)
    mask = None if active is None else u8(np.asarray(active, dtype=bool))
    if lib().filter(n, u_nom, mask, len(owner), owner, g, h, float(u_max), u, mode):
        raise MemoryError("safety filter: out of memory")
    return FilterResult(u=u, mode=mode)
