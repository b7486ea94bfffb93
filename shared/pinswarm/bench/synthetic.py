"""Synthetic scenarios for benchmarks: N agents on a jittered lattice at constant density, open field."""

from __future__ import annotations

import math

from pinswarm.scenario import Scenario, parse_scenario


def open_field(
    n: int, *, ticks: int = 20, seed: int = 0, operators: int = 2, dt: float = 0.02, model: str = "safe"
) -> Scenario:
    """The scenario of :func:`open_field_mapping`."""
    mapping = open_field_mapping(n, ticks=ticks, seed=seed, operators=operators, dt=dt, model=model)
    return parse_scenario(mapping, source="<bench>")


def open_field_mapping(
    n: int, *, ticks: int = 20, seed: int = 0, operators: int = 2, dt: float = 0.02, model: str = "safe"
) -> dict:
    """N agents at lattice spacing d = 1 (about 1.15 agents/m²) heading for a goal 20 m to the right,
    under ``model`` (``params.model``: the safe default or the literal paper model).

    Two operators keep the single group non-minimal (|S| = N >= 2 floor(N/2)), so the monitor runs its
    full split checks every tick, and no virtual-node tables are needed.
    """
    side = 1.2 * math.sqrt(n / 1.15) + 4.0
    return {
        "seed": seed,
        "scenario": {"name": f"open-field-{n}", "description": "benchmark: open field at constant density"},
        "agents": {
            "count": n,
            "region": {"xmin": 0.0, "xmax": side, "ymin": 0.0, "ymax": side},
            "start": "lattice",
            "jitter": 0.05,
        },
        "world": {
            "bounds": {"xmin": -5.0, "xmax": side + 40.0, "ymin": -5.0, "ymax": side + 5.0},
            "dt": dt,
            "duration": ticks * dt,
        },
        "goal": {"position": [side + 20.0, side / 2]},
        "control": {"operators": operators, "pin_selection": "degree"},
        "params": {"model": model},
    }
