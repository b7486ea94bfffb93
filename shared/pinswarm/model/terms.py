"""Control terms of eqs 3, 15 and 16, pure and vectorised.

The pair terms work on RELATIVE quantities the caller has sensed (one row per ordered pair / β-agent)
and return one contribution per row; :func:`sum_by_owner` sums them per agent. The per-agent terms
(γ, cohesion) return the term for each agent; the caller multiplies the navigation term by the pin gain
g_i and decides who gets which (eq 16, eq 17).
"""

from __future__ import annotations

import numpy as np

from pinswarm.kernels import ALPHA, BETA, REPULSION, f64, i64, lib, model_constants, u8
from pinswarm.model.functions import sigma1_vec
from pinswarm.params import Params

__all__ = [
    "alpha_pairs",
    "alpha_repulsion_pairs",
    "beta_pairs",
    "cohesion_term",
    "gamma_term",
    "gamma_term_minimal",
    "pair_sum",
    "sum_by_owner",
]


def _pairs(x, name: str) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim != 2 or x.shape[1] != 2:
        raise ValueError(f"{name} must have shape (E, 2), got {x.shape}")
    return x


def _rows(term: int, dq, dp, params: Params) -> np.ndarray:
    out = np.empty((len(dq), 2))
    if len(dq):
        lib().pair_rows(term, len(dq), dq, dp, model_constants(params), out)
    return out


def alpha_pairs(dq, dp, params: Params) -> np.ndarray:
    """Per-pair α contributions (eq 3, first line, with eqs 6, 7, 10).

    ``dq = q_j - q_i`` and ``dp = p_j - p_i``, shape (E, 2), one row per ordered pair (i, j). Returns

        c₁^α φ_α(‖dq‖_σ) n_ij + c₂^α a_ij dp,    n_ij = dq / sqrt(1 + ε‖dq‖²),  a_ij = ρ_h(‖dq‖_σ / r_α).

    Rows beyond the sensing range (‖dq‖ >= r) contribute exactly 0, so the caller may pass a superset of
    the neighbours. Antisymmetric: the row for (j, i) is the negation of the row for (i, j).
    φ_α(s) = ρ_h(s / r_α) φ(s - d_α) (eq 7) and a_ij share the bump ρ_h(s / r_α), evaluated once.
    Compiled: ``alpha_row`` of kernels/terms.c, the row :func:`pinswarm.components.controller.compute_terms`
    sums.
    """
    return _rows(ALPHA, f64(_pairs(dq, "dq")), f64(_pairs(dp, "dp")), params)


def alpha_repulsion_pairs(dq, params: Params) -> np.ndarray:
    """The repulsive part of the α gradient term for pairs whose edge a split broke (safe model only).

    c₁^α min(φ_α(‖dq‖_σ), 0) n_ij: the part of eq 3's first sum that pushes two agents apart below the
    lattice distance d (φ_α < 0 there), without attraction and without velocity consensus. A split
    removes the edge from the group graph; under ``Params.model == "safe"`` it never removes collision
    avoidance (docs/choices.md). Zero at and beyond d, antisymmetric like :func:`alpha_pairs`.
    Compiled: ``repulsion_row`` of kernels/terms.c.
    """
    dq = f64(_pairs(dq, "dq"))
    return _rows(REPULSION, dq, dq, params)


def beta_pairs(dq_hat, dp_hat, params: Params) -> np.ndarray:
    """Per-β-agent contributions (eq 3, second line, with eqs 6, 8, 10 and docs/model.md §5's d_β).

    ``dq_hat = q̂_ik - q_i`` and ``dp_hat = p̂_ik - p_i``, shape (K, 2). Returns

        c₁^β φ_β(‖dq̂‖_σ) n̂_ik + c₂^β b_ik dp̂,    b_ik = ρ_h(‖dq̂‖_σ / d_β).

    φ_β <= 0, so the position term points from q̂ towards q_i (away from the obstacle). Agents inside an
    obstacle need no special case here: :func:`pinswarm.model.beta_agents` mirrors their q̂ so that this
    same formula pushes them out. φ_β(s) = ρ_h(s / d_β) (σ₁(s - d_β) - 1) (eq 8) and b_ik share the bump.
    Compiled: ``beta_row`` of kernels/terms.c.
    """
    return _rows(BETA, f64(_pairs(dq_hat, "dq_hat")), f64(_pairs(dp_hat, "dp_hat")), params)


def pair_sum(term: int, dq, dp, owner, n: int, params: Params, select=None, repulse: bool = False):
    """(n, 2): the rows of ``term`` (``ALPHA`` or ``BETA`` of :mod:`pinswarm.kernels`) summed per owner,
    as :func:`sum_by_owner` of :func:`alpha_pairs` / :func:`beta_pairs` sums them, over the pairs with
    ``select`` (all when None); for α with ``repulse``, plus the separately summed
    :func:`alpha_repulsion_pairs` of the pairs outside ``select``. One compiled pass, no row arrays."""
    dq, dp, owner = f64(dq), f64(dp), i64(owner)
    out = np.empty((n, 2))
    scratch = np.empty((n, 2)) if repulse else None
    lib().pair_sum(
        term, n, len(dq), owner, dq, dp, None if select is None else u8(select),
        int(repulse), model_constants(params), out, scratch,
    )  # fmt: skip
    return out


def sum_by_owner(values, owner, n: int) -> np.ndarray:
    """Sum rows of ``values`` (E, D) into (n, D) by ``owner`` (E,) ints in [0, n) (the Σ of eq 3).

    Uses ``np.bincount`` per coordinate: fast and independent of thread scheduling.
    """
    values = np.asarray(values, dtype=float)
    owner = np.asarray(owner).astype(np.intp, copy=False).reshape(-1)
    if values.ndim != 2 or values.shape[0] != len(owner):
        raise ValueError(
            f"values must have shape (E, D) with E = len(owner) = {len(owner)}, got {values.shape}"
        )
    if len(owner) == 0:
        return np.zeros((n, values.shape[1]))
    if owner.min() < 0 or owner.max() >= n:
        raise ValueError(f"owner indices must lie in [0, {n}), got range [{owner.min()}, {owner.max()}]")
    out = np.empty((n, values.shape[1]))
    for dim in range(values.shape[1]):
        out[:, dim] = np.bincount(owner, weights=values[:, dim], minlength=n)
    return out


def gamma_term(q, p, q_ref, p_ref, params: Params) -> np.ndarray:
    """Navigation term (without the pin gain g_i), shape (n, 2).

    ``params.gamma_form == "eq16"`` (default, the paper's method): c₁^γ (q_ref - q) + c₂^γ (p_ref - p)
    (eq 16, non-minimal branch). ``"eq3"`` (Olfati-Saber): c₁^γ σ₁(q_ref - q) + c₂^γ (p_ref - p), with the
    vector σ₁ of eq 4.
    """
    q = np.asarray(q, dtype=float)
    p = np.asarray(p, dtype=float)
    dq = np.asarray(q_ref, dtype=float) - q
    dp = np.asarray(p_ref, dtype=float) - p
    if params.gamma_form == "eq3":
        dq = sigma1_vec(dq)
    elif params.gamma_form != "eq16":
        raise ValueError(f"unknown gamma_form {params.gamma_form!r}")
    return params.c1_gamma * dq + params.c2_gamma * dp


def gamma_term_minimal(q_vn, p_vn, q_ref, p_ref, params: Params) -> np.ndarray:
    """Navigation term of a minimal group's pin (eq 16, minimal branch, without g_i).

    c₁^γ (q_goal - q_vn^(i)) + c₂^γ (p_goal - p_vn^(i)): the pin steers its own estimate of the virtual node
    (eq 14) rather than itself. With ``gamma_form == "eq3"`` the position difference goes through σ₁.
    """
    return gamma_term(q_vn, p_vn, q_ref, p_ref, params)


def cohesion_term(q, p, q_vn, p_vn, params: Params) -> np.ndarray:
    """Cohesion term u_i^c = c₁^vn (q_vn^(i) - q_i) + c₂^vn (p_vn^(i) - p_i) (eq 15), shape (n, 2)."""
    q = np.asarray(q, dtype=float)
    p = np.asarray(p, dtype=float)
    return params.c1_vn * (np.asarray(q_vn, dtype=float) - q) + params.c2_vn * (
        np.asarray(p_vn, dtype=float) - p
    )
