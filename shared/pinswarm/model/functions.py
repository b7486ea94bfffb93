"""Scalar and elementwise functions of the flocking control law (paper §2.1, eqs 4-10).

Every function accepts numpy arrays (or Python scalars) and is vectorised. Vector arguments carry their
components on the LAST axis, shape ``(..., M)`` (M = 2 in this project); the result drops that axis.
Formulas follow docs/model.md §4.2, whose errata (docs/model.md §5) override the paper's text:

* eq 5 is garbled in the paper; the σ-norm is ``(sqrt(1 + ε‖z‖²) - 1) / ε``;
* σ₁ (eq 4) is the VECTOR map ``z / sqrt(1 + ‖z‖²)``, not an elementwise one;
* φ_β (eq 8) and b_ik (eq 10) both scale by d_β = ‖d'‖_σ (eq 8's r_β is a typo).

The bump plateau is called ``h`` (Table 1's μ = 0.5) so that it is not confused with the obstacle
projection ratio μ of the β-agents.
"""

from __future__ import annotations

import numpy as np

from pinswarm.params import Params

__all__ = [
    "adjacency_alpha",
    "adjacency_beta",
    "bump",
    "phi",
    "phi_alpha",
    "phi_beta",
    "sigma1",
    "sigma1_vec",
    "sigma_grad",
    "sigma_norm",
    "sigma_norm_of_distance",
]


def _scalar_or_array(x: np.ndarray):
    """Return a numpy scalar for 0-d results, the array otherwise."""
    return x[()] if x.ndim == 0 else x


def _squared_norm(z: np.ndarray) -> np.ndarray:
    return np.einsum("...d,...d->...", z, z)


def sigma_norm_of_distance(dist, eps: float):
    """σ-norm of a scalar distance (eq 5, corrected): ``(sqrt(1 + ε d²) - 1) / ε``.

    Evaluated as the algebraically equal ``d² / (sqrt(1 + ε d²) + 1)``, which has no cancellation for
    small ``d``.
    """
    d = np.asarray(dist, dtype=float)
    d2 = d * d
    return _scalar_or_array(d2 / (np.sqrt(1.0 + eps * d2) + 1.0))


def sigma_norm(z, eps: float):
    """σ-norm ‖z‖_σ = (sqrt(1 + ε‖z‖²) - 1) / ε over the last axis (eq 5, corrected).

    ``z`` has shape ``(..., M)``; the result has shape ``(...)``.
    """
    z = np.asarray(z, dtype=float)
    z2 = _squared_norm(z)
    return _scalar_or_array(z2 / (np.sqrt(1.0 + eps * z2) + 1.0))


def sigma_grad(z, eps: float) -> np.ndarray:
    """Gradient of the σ-norm, n = z / sqrt(1 + ε‖z‖²) over the last axis (eq 6).

    With ``z = q_j - q_i`` this is n_ij; with ``z = q̂_ik - q_i`` it is n̂_ik.
    """
    z = np.asarray(z, dtype=float)
    return z / np.sqrt(1.0 + eps * _squared_norm(z))[..., None]


def sigma1(x):
    """Elementwise σ₁ of a scalar, x / sqrt(1 + x²) (eq 4 for M = 1; used inside φ and φ_β)."""
    x = np.asarray(x, dtype=float)
    # hypot(1, x) = sqrt(1 + x²) without overflow for large |x|.
    return _scalar_or_array(x / np.hypot(1.0, x))


def sigma1_vec(z) -> np.ndarray:
    """Vector σ₁(z) = z / sqrt(1 + ‖z‖²) over the last axis (eq 4). NOT applied elementwise."""
    z = np.asarray(z, dtype=float)
    return z / np.sqrt(1.0 + _squared_norm(z))[..., None]


def bump(x, h: float):
    """Bump function ρ_h (eq 9).

    ``1`` on ``[0, h)``, ``0.5 (1 + cos(π (x - h) / (1 - h)))`` on ``[h, 1]``, ``0`` otherwise (including
    ``x < 0``). Continuous, with values in ``[0, 1]``; ``h`` in ``(0, 1)`` (Table 1's μ).
    """
    if not 0.0 < h < 1.0:
        raise ValueError(f"bump plateau h must lie in (0, 1), got {h!r}")
    x = np.asarray(x, dtype=float)
    # The ramp on x clipped to [h, 1] (no overflow for huge x) is exactly 1.0 on [0, h): there the
    # clipped argument is h, and 0.5 (1 + cos 0) = 1. Only x outside [0, 1] (or NaN) needs its own value, 0.
    out = np.asarray(0.5 * (1.0 + np.cos(np.pi * (np.clip(x, h, 1.0) - h) / (1.0 - h))))
    out[~((x >= 0.0) & (x <= 1.0))] = 0.0
    return _scalar_or_array(out)


def phi(x, a: float, b: float):
    """Uneven sigmoid φ(x) = 0.5 ((a + b) σ₁(x + c) + (a - b)), c = |a - b| / sqrt(4ab) (eq 7).

    Needs ``0 < a <= b``; then φ(0) = 0. With a = b (docs/model.md §5: a = b = 5) c = 0 and φ = a σ₁.
    """
    c = abs(a - b) / np.sqrt(4.0 * a * b)
    x = np.asarray(x, dtype=float)
    return _scalar_or_array(0.5 * ((a + b) * sigma1(x + c) + (a - b)))


def phi_alpha(x, params: Params):
    """Action function φ_α(x) = ρ_h(x / r_α) φ(x - d_α) (eq 7), r_α = ‖r‖_σ, d_α = ‖d‖_σ.

    ``x`` is a σ-norm distance ‖q_j - q_i‖_σ. Zero at d_α (when a <= b, φ(0) = 0) and for x >= r_α.
    """
    x = np.asarray(x, dtype=float)
    return _scalar_or_array(bump(x / params.r_alpha, params.h) * phi(x - params.d_alpha, params.a, params.b))


def phi_beta(x, params: Params):
    """Repulsive action function φ_β(x) = ρ_h(x / d_β) (σ₁(x - d_β) - 1) (eq 8, with docs/model.md §5's d_β).

    ``x`` is a σ-norm distance ‖q̂_ik - q_i‖_σ. Non-positive everywhere; zero for x >= d_β = ‖d'‖_σ.
    """
    x = np.asarray(x, dtype=float)
    d_beta = params.d_beta
    return _scalar_or_array(bump(x / d_beta, params.h) * (sigma1(x - d_beta) - 1.0))


def adjacency_alpha(dist_sigma, params: Params):
    """Spatial adjacency a_ij = ρ_h(‖q_j - q_i‖_σ / r_α) in [0, 1] (eq 10). Input: σ-norm distances."""
    return bump(np.asarray(dist_sigma, dtype=float) / params.r_alpha, params.h)


def adjacency_beta(dist_sigma, params: Params):
    """Obstacle adjacency b_ik = ρ_h(‖q̂_ik - q_i‖_σ / d_β) in [0, 1] (eq 10). Input: σ-norm distances."""
    return bump(np.asarray(dist_sigma, dtype=float) / params.d_beta, params.h)
