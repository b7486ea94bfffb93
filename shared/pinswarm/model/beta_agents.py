"""β-agents: the obstacle's virtual agents of Olfati-Saber (2006, §VII), used by u^β in eq 3.

For each agent i and obstacle k the β-agent (q̂_ik, p̂_ik) is the obstacle's point nearest to q_i, moving
with the projection of p_i onto the obstacle's tangent (docs/model.md §4.3):

* circle (centre y, radius R): μ = R/‖q - y‖, a = (q - y)/‖q - y‖, P = I - a aᵀ,
  q̂ = μ q + (1 - μ) y (computed as the equal y + R a), p̂ = μ P p;
* wall (finite segment): q̂ is the closest point of the segment. If that point is interior (0 < t < 1),
  with the segment's unit normal a and P = I - a aᵀ, p̂ = P p. If it is an endpoint the wall acts as a
  circle of radius 0 there: q̂ = endpoint, p̂ = 0 (μ = 0).

A pair is kept only when ‖q̂ - q_i‖ < r' (strict; the β-neighbourhood N_i^β of eq 3).

Inside-obstacle rule (``inside=True``). For an agent inside a circle (‖q - y‖ < R) the formula above puts
q̂ on the surface *outside* q, and φ_β ≤ 0 would then pull the agent further in (μ > 1 also amplifies p̂).
Instead the β-agent is mirrored through q: with penetration depth δ = R - ‖q - y‖ and outward unit a,

    q̂ = q - min(δ, s_in) a,        p̂ = P p + max(p·a, 0) a.

Mirroring makes q̂ - q point inward, so u^β's position term points outward; the distance grows with the
depth (continuous with the outside case at the surface, where both give q̂ = q) and saturates at
``s_in``, by default the distance at which the repulsion ‖φ_β(‖s‖_σ) n̂‖ is largest
(:func:`inside_push_distance`), so a deeply embedded agent is pushed out at full strength. p̂ keeps the
tangential velocity and the outward normal velocity, so the damping term c₂^β b_ik (p̂ - p) opposes only
inward motion and never holds the agent in. Inside pairs are always kept (s_in < r').

Degenerate cases, deterministic: an agent within ``COINCIDENT_TOL`` (1e-12 m) of a circle's centre uses
the outward direction a = (1, 0). An agent within ``COINCIDENT_TOL`` of a wall segment (on it, endpoints
included) is treated as inside the (zero-thickness) wall and pushed to the positive side of the wall
normal a = rot90(end - start) / ‖end - start‖ (the left normal; (0, 1) for a zero-length wall), with the
same formulas and depth s_in.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from pinswarm.geometry import ObstacleSet
from pinswarm.kernels import f64, lib, u8
from pinswarm.model.functions import phi_beta, sigma_norm_of_distance
from pinswarm.params import Params

__all__ = [
    "CIRCLE",
    "COINCIDENT_TOL",
    "WALL",
    "BetaAgents",
    "beta_agents",
    "beta_agents_for_params",
    "inside_push_distance",
]

CIRCLE = 0
WALL = 1
COINCIDENT_TOL = 1e-12


@dataclass(frozen=True, eq=False)
class BetaAgents:
    """β-agents of a set of agents, one row per kept (agent, obstacle) pair, K rows.

    Rows are sorted by (agent, obstacle_kind, obstacle_index).
    """

    agent: np.ndarray  # (K,) int: row index into the q passed to beta_agents
    obstacle_kind: np.ndarray  # (K,) int: CIRCLE = 0, WALL = 1
    obstacle_index: np.ndarray  # (K,) int: index into ObstacleSet.circles or .walls
    q_hat: np.ndarray  # (K, 2)
    p_hat: np.ndarray  # (K, 2)
    inside: np.ndarray  # (K,) bool: the inside-obstacle rule was applied

    def __len__(self) -> int:
        return len(self.agent)


@functools.lru_cache(maxsize=64)
def _push_peak(epsilon: float, h: float, d_prime: float) -> float:
    params = Params(epsilon=epsilon, h=h, d_prime=d_prime, r_prime=2.0 * d_prime)

    def strength(s: np.ndarray) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        return -phi_beta(sigma_norm_of_distance(s, epsilon), params) * s / np.sqrt(1.0 + epsilon * s * s)

    grid = np.linspace(0.0, d_prime, 2049)
    k = int(np.argmax(strength(grid)))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    for _ in range(60):  # golden-section refinement inside the bracketing grid cells
        x1, x2 = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
        if strength(x1) >= strength(x2):
            hi = x2
        else:
            lo = x1
    return float(0.5 * (lo + hi))


def inside_push_distance(params: Params) -> float:
    """Distance s in (0, d') maximising the β repulsion ``-φ_β(‖s‖_σ) · s / sqrt(1 + ε s²)`` (eqs 3, 6, 8).

    Used as the saturation depth ``s_in`` of the inside-obstacle rule. About 0.435 m for Table 1.
    """
    return _push_peak(float(params.epsilon), float(params.h), float(params.d_prime))


def _empty() -> BetaAgents:
    i = np.zeros(0, dtype=np.int64)
    v = np.zeros((0, 2))
    return BetaAgents(i, i.copy(), i.copy(), v, v.copy(), np.zeros(0, dtype=bool))


def beta_agents(
    q, p, obstacles: ObstacleSet, r_prime: float, *, inside_distance: float | None = None
) -> BetaAgents:
    """β-agents of agents ``q``, ``p`` (n, 2) for every obstacle within ``r_prime`` (Olfati-Saber §VII).

    ``inside_distance`` is the saturation depth s_in of the inside-obstacle rule (module docstring); it
    must lie in (0, r_prime). Pass ``inside_push_distance(params)``, or call
    :func:`beta_agents_for_params`. Default: ``inside_push_distance(Params())`` (Table 1, ≈ 0.435 m),
    lowered to ``r_prime / 2`` if that is not below ``r_prime``.

    One compiled loop over agents x obstacles (:mod:`pinswarm.kernels`); memory O(n m).
    """
    q = f64(q).reshape(-1, 2)
    p = f64(p).reshape(-1, 2)
    if q.shape != p.shape:
        raise ValueError(f"q and p must have the same shape, got {q.shape} and {p.shape}")
    r_prime = float(r_prime)
    if not (math.isfinite(r_prime) and r_prime > 0.0):
        raise ValueError(f"r_prime must be a finite positive number, got {r_prime!r}")
    if inside_distance is None:
        s_in = inside_push_distance(Params())
        if s_in >= r_prime:
            s_in = 0.5 * r_prime
    else:
        s_in = float(inside_distance)
        if not 0.0 < s_in < r_prime:
            raise ValueError(f"inside_distance must lie in (0, r_prime={r_prime}), got {inside_distance!r}")

    return _sensed(q, p, None, obstacles, r_prime, s_in)


def _sensed(q, p, active, obstacles: ObstacleSet, r_prime: float, s_in: float) -> BetaAgents:
    """The kernel's β-agents (``pk_beta_agents``; module docstring's formulas), rows of ``active`` agents."""
    n, mc, mw = len(q), obstacles.n_circles, obstacles.n_walls
    size = n * (mc + mw)
    if size == 0:
        return _empty()
    agent, kind, index = (np.empty(size, dtype=np.int64) for _ in range(3))
    q_hat, p_hat = np.empty((size, 2)), np.empty((size, 2))
    inside = np.empty(size, dtype=bool)
    count = lib().beta_agents(
        n, q, p, active, mc, obstacles.circle_centers, obstacles.circle_radii,
        mw, obstacles.wall_starts, obstacles.wall_ends, r_prime, s_in,
        agent, kind, index, q_hat, p_hat, inside,
    )  # fmt: skip
    return BetaAgents(
        agent=agent[:count], obstacle_kind=kind[:count], obstacle_index=index[:count],
        q_hat=q_hat[:count], p_hat=p_hat[:count], inside=inside[:count],
    )  # fmt: skip


def beta_agents_for_params(q, p, obstacles: ObstacleSet, params: Params, active=None) -> BetaAgents:
    """:func:`beta_agents` with r' and the inside saturation depth taken from ``params``; ``active``
    (n,) bool, if given, keeps only the rows of the active agents."""
    q, p = f64(q).reshape(-1, 2), f64(p).reshape(-1, 2)
    mask = None if active is None else u8(active)
    return _sensed(q, p, mask, obstacles, float(params.r_prime), inside_push_distance(params))
