"""Extra controller terms: the registry of inputs added to eq 17's sum by plug-ins.

Eq 17's own terms (u^α, u^β, u^γ, u^c; :func:`pinswarm.components.controller.compute_terms`) are fixed.
A scenario adds more with ``control.terms = ["name", ...]``, each a :class:`ControllerTerm` registered in
:data:`CONTROLLER_TERMS` by a plug-in module (``plugins = [...]``, docs/plugins.md). The terms are added
to the nominal input in the order listed, before the safety filter; a failed agent gets none. With no
terms (the default) nothing is added, so the runs are bit for bit those without this hook.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pinswarm.registry import Registry


@dataclass(frozen=True)
class ControllerTerm:
    """``term(sense, assignment, params) -> (n, 2)``: the input of each agent of the shard
    (``sense.ids``) from what the shard senses at the tick. It must be a pure function of its arguments
    (no state, no I/O), so every wiring computes the same input."""

    name: str
    term: Callable[..., np.ndarray]
    description: str = ""


CONTROLLER_TERMS: Registry[ControllerTerm] = Registry("controller_term", "controller term")


def extra_input(names, sense, assignment, params) -> np.ndarray | None:
    """The sum of the terms ``names`` for the shard, zero for failed agents; None when ``names`` is empty."""
    if not names:
        return None
    total = np.zeros((len(sense.ids), 2))
    for name in names:
        value = np.asarray(CONTROLLER_TERMS.get(name).term(sense, assignment, params), dtype=float)
        if value.shape != total.shape:
            raise ValueError(f"controller term {name!r} returned shape {value.shape}, expected {total.shape}")
        total += value
    total[sense.failed] = 0.0
    return total
