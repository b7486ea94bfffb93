"""Pure flocking math of the control law (paper eqs 3-10, 15, 16; docs/model.md §5 errata).

* :mod:`.functions` — σ-norm, σ₁, bump, φ, φ_α, φ_β, adjacencies (eqs 4-10);
* :mod:`.beta_agents` — obstacle β-agents (Olfati-Saber 2006 §VII) with an explicit inside-obstacle rule;
* :mod:`.terms` — per-pair α/β contributions, per-agent γ and cohesion terms (eqs 3, 15, 16);
* :mod:`.safety` — the safety filter (beyond the paper): braking barrier rows and the per-agent QP.
"""

from pinswarm.model.beta_agents import (
    CIRCLE,
    COINCIDENT_TOL,
    WALL,
    BetaAgents,
    beta_agents,
    beta_agents_for_params,
    inside_push_distance,
)
from pinswarm.model.functions import (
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
from pinswarm.model.terms import (
    alpha_pairs,
    alpha_repulsion_pairs,
    beta_pairs,
    cohesion_term,
    gamma_term,
    gamma_term_minimal,
    pair_sum,
    sum_by_owner,
)

__all__ = [
    "CIRCLE",
    "COINCIDENT_TOL",
    "WALL",
    "BetaAgents",
    "adjacency_alpha",
    "adjacency_beta",
    "alpha_pairs",
    "alpha_repulsion_pairs",
    "beta_agents",
    "beta_agents_for_params",
    "beta_pairs",
    "bump",
    "cohesion_term",
    "gamma_term",
    "gamma_term_minimal",
    "inside_push_distance",
    "phi",
    "phi_alpha",
    "phi_beta",
    "sigma1",
    "sigma1_vec",
    "sigma_grad",
    "sigma_norm",
    "sigma_norm_of_distance",
    "pair_sum",
    "sum_by_owner",
]
