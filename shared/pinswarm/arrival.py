"""When a swarm (or a group) has arrived: every live agent within the arrival radius of the goal."""

from __future__ import annotations

ARRIVAL_RADIUS = 2.0  # m: the least arrival radius


def arrival_radius(n_agents: int, d: float) -> float:
    """max(2 m, 0.6 d sqrt(N) + 0.5 m): about the radius of N agents packed at the lattice distance d,
    plus half a metre, so that a large swarm can arrive at all."""
    return max(ARRIVAL_RADIUS, 0.6 * d * float(n_agents) ** 0.5 + 0.5)
