"""Component construction for every wiring: the world, controllers, monitor and operators of a scenario.

The in-process engine, the batched engine and the zenoh services all build their components here, so
that each wiring runs the same components with the same settings (docs/model.md §1).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

# Each builder imports its component on first use: a service process builds one kind of component and
# loads only that one (an agent shard does not load the monitor's network layer or the planners).
if TYPE_CHECKING:
    from pinswarm.components import AgentController, NetworkMonitor, Operator, OperatorConfig, World
    from pinswarm.scenario import Scenario


def build_world(scenarios: list[Scenario], *, stacked: bool = False) -> World:
    """The World of one scenario, or (``stacked``, the batched engine) of B runs of one family in blocks
    of N agents: agent ``b·N + i`` is agent i of run b, each run's faults move with its agents, and the
    runs never sense each other."""
    from pinswarm.components.world import World

    first = scenarios[0]
    n = first.n_agents
    faults = tuple((b * n + a, t) for b, sc in enumerate(scenarios) for a, t in sc.faults)
    return World(
        np.concatenate([np.asarray(sc.initial_q, dtype=float) for sc in scenarios]),
        np.concatenate([np.asarray(sc.initial_p, dtype=float) for sc in scenarios]),
        first.obstacles,
        first.params,
        first.dt,
        faults=faults,
        block=n if stacked else None,
    )


def build_monitor(scenario: Scenario) -> NetworkMonitor:
    """The scenario's NetworkMonitor (every wiring builds it here)."""
    from pinswarm.components.monitor import NetworkMonitor

    return NetworkMonitor(
        n_agents=scenario.n_agents,
        operators=scenario.operators,
        params=scenario.params,
        seed=scenario.seed,
        goal=scenario.goal,
        pin_selection=scenario.pin_selection,
        gramian_horizon=scenario.gramian_horizon,
        split=scenario.split,
        debounce_ticks=scenario.split_debounce_ticks,
        obstacles=scenario.obstacles,
        dt=scenario.dt,
    )


def build_controller(scenario: Scenario, ids, *, batch: int = 1) -> AgentController:
    """The AgentController of the agents ``ids`` (every wiring builds it here); ``batch`` runs of the
    scenario stacked in one controller (the batched engine) give ``batch · N`` agents in blocks of N."""
    from pinswarm.components.controller import AgentController

    n = scenario.n_agents
    return AgentController(
        ids,
        batch * n,
        scenario.params,
        scenario.delay_ticks,
        informed=scenario.informed,
        block=n if batch > 1 else None,
        dt=scenario.dt,
        terms=scenario.terms,
    )


def build_operators(scenario: Scenario, ids=None) -> list[Operator]:
    """The scenario's operators (``ids``: only these, e.g. the one of an operator service)."""
    from pinswarm.components.operator import Operator

    ids = range(scenario.operators) if ids is None else ids
    return [Operator(i, operator_config(scenario)) for i in ids]


def operator_config(scenario: Scenario) -> OperatorConfig:
    from pinswarm.components.operator import OperatorConfig

    return OperatorConfig(
        obstacles=scenario.obstacles,
        bounds=scenario.bounds,
        inflate=scenario.params.r_prime,
        planner=scenario.planner,
        max_iterations=scenario.planner_max_iterations,
        refine=scenario.planner_refine,
        spacing=scenario.waypoint_spacing,
        acceptance_radius=scenario.acceptance_radius,
        seed=scenario.seed,
        explicit_waypoints=scenario.explicit_waypoints,
        group_aware=scenario.waypoint_rule == "progress",
        advance_on="centroid" if scenario.waypoint_rule == "centroid" else "pin",
        reference_speed=scenario.reference_speed,
        footprint=scenario.plan_clearance == "footprint",
        d=scenario.params.d,
        dt=scenario.dt,
        sense_range=scenario.params.r,
        drive=scenario.params.gamma_form == "eq16",
        c1_gamma=scenario.params.c1_gamma,
        u_max=scenario.params.u_max,
    )
