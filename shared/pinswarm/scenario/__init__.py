"""Scenarios: the TOML schema, its validation into a frozen :class:`Scenario`, starts, bundled files.

See :mod:`pinswarm.scenario.schema` (or ``docs/scenario-format.md``) for the format.
"""

from pinswarm.scenario.loader import bundled_names, list_bundled, load_scenario
from pinswarm.scenario.schema import (
    FORMAT_VERSION,
    Scenario,
    ScenarioError,
    apply_overrides,
    obstacle_containing,
    parse_scenario,
)
from pinswarm.scenario.start import is_connected, lattice_points, proximity_edges, start_rng

__all__ = [
    "FORMAT_VERSION",
    "Scenario",
    "ScenarioError",
    "apply_overrides",
    "bundled_names",
    "is_connected",
    "lattice_points",
    "list_bundled",
    "load_scenario",
    "obstacle_containing",
    "parse_scenario",
    "proximity_edges",
    "start_rng",
]
