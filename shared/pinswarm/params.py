"""Control-law parameters: Table 1 of the paper as one frozen, validated object.

Names follow the paper (docs/model.md §4.5), with the errata of docs/model.md §5:

* ``a = b = 5`` (Table 1 omits them; Olfati-Saber 2006), so ``c = |a-b|/sqrt(4ab) = 0`` in eq 7.
* ``h`` is Table 1's μ = 0.5, the bump function's plateau (eq 9). The paper reuses μ for the circle
  obstacle projection ratio; the code keeps the two apart.
* ``gamma_form`` picks eq 16 (linear navigation term, the method's) or eq 3 (σ₁ form, Olfati-Saber's).

Beyond the paper (docs/choices.md, "Safety layer"): ``model = "safe"`` (default) filters every agent's
eq 17 input through a discrete-time braking barrier (:mod:`pinswarm.model.safety`) that keeps agents at
least ``d_safe`` apart and ``clearance`` off every obstacle surface under ``|u| <= u_max``, and lets pairs
whose edge a split broke keep their α repulsion. ``model = "paper"`` is the literal paper model (no
filter, a broken edge loses its whole α term) that the paper studies run.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any


class ParameterError(ValueError):
    """A parameter value is out of its domain. ``field`` names the offending parameter."""

    def __init__(self, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.field = field


MODELS = ("safe", "paper")


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


@dataclass(frozen=True)
class Params:
    """Control-law parameters (Table 1, eqs 3-17)."""

    c1_alpha: float = 2.0
    c2_alpha: float = 2.83
    c1_beta: float = 3.0
    c2_beta: float = 3.46
    c1_gamma: float = 1.0
    c2_gamma: float = 2.0
    c1_vn: float = 1.0
    c2_vn: float = 2.0
    epsilon: float = 0.5
    h: float = 0.5
    d: float = 1.0
    r: float = 1.3
    d_prime: float = 0.6
    r_prime: float = 0.78
    connectivity_threshold: float = 0.4
    a: float = 5.0
    b: float = 5.0
    gamma_form: str = "eq16"
    model: str = "safe"
    d_safe: float = 0.3
    clearance: float = 0.1
    u_max: float = 3.0
    brake_share: float = 0.5

    def __post_init__(self) -> None:
        positive = (
            "c1_alpha c2_alpha c1_beta c2_beta c1_gamma c2_gamma c1_vn c2_vn d r d_prime r_prime a b"
        ).split()
        for name in positive:
            value = getattr(self, name)
            if not isinstance(value, int | float) or isinstance(value, bool) or not math.isfinite(value):
                raise ParameterError(name, f"must be a finite number, got {value!r}")
            if value <= 0:
                raise ParameterError(name, f"must be > 0, got {value!r}")
        for name in ("epsilon", "h"):
            value = getattr(self, name)
            if not isinstance(value, int | float) or not 0.0 < value < 1.0:
                raise ParameterError(name, f"must lie in (0, 1), got {value!r}")
        if not isinstance(self.connectivity_threshold, int | float) or not self.connectivity_threshold > 0:
            raise ParameterError("connectivity_threshold", "must be > 0")
        if self.a > self.b:
            raise ParameterError("a", f"eq 7 needs 0 < a <= b, got a={self.a}, b={self.b}")
        if self.r <= self.d:
            raise ParameterError("r", f"sensing range must exceed the lattice distance d={self.d}")
        if self.r_prime <= self.d_prime:
            raise ParameterError("r_prime", f"obstacle range must exceed d_prime={self.d_prime}")
        if self.gamma_form not in ("eq16", "eq3"):
            raise ParameterError("gamma_form", f"must be 'eq16' or 'eq3', got {self.gamma_form!r}")
        if self.model not in MODELS:
            raise ParameterError(
                "model", f"must be one of {', '.join(map(repr, MODELS))}, got {self.model!r}"
            )
        for name, upper, what in (("d_safe", self.d, "d"), ("clearance", self.d_prime, "d_prime")):
            value = getattr(self, name)
            if not _is_number(value) or not 0.0 <= value < upper:
                raise ParameterError(name, f"must lie in [0, {what}={upper}), got {value!r}")
        if not _is_number(self.u_max) or not self.u_max > 0:
            raise ParameterError("u_max", f"must be a finite number > 0, got {self.u_max!r}")
        if not _is_number(self.brake_share) or not 0.0 < self.brake_share <= 1.0:
            raise ParameterError("brake_share", f"must lie in (0, 1], got {self.brake_share!r}")

    @property
    def safe(self) -> bool:
        """True when the safety layer is on (``model == "safe"``)."""
        return self.model == "safe"

    @property
    def a_brake(self) -> float:
        """The deceleration each agent budgets for the braking barrier: ``brake_share * u_max``."""
        return self.brake_share * self.u_max

    # Derived quantities (eqs 5, 7, 8). Kept as properties so the object stays the single source.
    def sigma(self, z: float) -> float:
        """σ-norm of a scalar distance (eq 5, corrected): (sqrt(1 + ε z²) - 1) / ε."""
        return (math.sqrt(1.0 + self.epsilon * z * z) - 1.0) / self.epsilon

    @property
    def r_alpha(self) -> float:
        """r_α = ‖r‖_σ (eq 7)."""
        return self.sigma(self.r)

    @property
    def d_alpha(self) -> float:
        """d_α = ‖d‖_σ (eq 7)."""
        return self.sigma(self.d)

    @property
    def d_beta(self) -> float:
        """d_β = ‖d'‖_σ (eq 8)."""
        return self.sigma(self.d_prime)

    @property
    def r_beta(self) -> float:
        """r_β = ‖r'‖_σ (eq 8; unused by the corrected eq 8, kept for reference)."""
        return self.sigma(self.r_prime)

    @property
    def phi_c(self) -> float:
        """c = |a - b| / sqrt(4ab) (eq 7)."""
        return abs(self.a - self.b) / math.sqrt(4.0 * self.a * self.b)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_overrides(cls, overrides: dict[str, Any] | None = None) -> Params:
        """Build from defaults plus ``overrides``; an unknown key raises ParameterError naming it."""
        overrides = dict(overrides or {})
        known = {f.name for f in dataclasses.fields(cls)}
        for key in overrides:
            if key not in known:
                raise ParameterError(key, f"unknown parameter; known: {', '.join(sorted(known))}")
        return cls(**overrides)
