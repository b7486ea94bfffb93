"""Shared CLI arguments that select and override a scenario."""

from __future__ import annotations

from pinswarm.cli.errors import UsageError
from pinswarm.params import MODELS
from pinswarm.scenario import Scenario, ScenarioError, load_scenario


def add_scenario_arguments(p) -> None:
    p.add_argument("scenario", help="bundled scenario name (see `pinswarm scenarios`) or a TOML file")
    p.add_argument("--seed", type=int, default=None, help="override the scenario seed")
    p.add_argument(
        "--pin-selection",
        choices=("gramian", "random", "degree"),
        default=None,
        help="override the pin selection method",
    )
    p.add_argument("--duration", type=float, default=None, help="override the duration (s)")
    p.add_argument(
        "--delay-ticks",
        type=int,
        default=None,
        help="override the communication delay c = Δt/dt in ticks (0 = no delay)",
    )
    p.add_argument(
        "--model",
        choices=MODELS,
        default=None,
        help="override params.model: 'safe' (default: the safety layer) or 'paper' (the literal model)",
    )


def scenario_from_args(args) -> Scenario:
    changes = {}
    if args.seed is not None:
        changes["seed"] = args.seed
    if args.pin_selection is not None:
        changes["pin_selection"] = args.pin_selection
    if args.duration is not None:
        changes["duration"] = args.duration
    if getattr(args, "delay_ticks", None) is not None:
        changes["delay_ticks"] = args.delay_ticks
    if getattr(args, "model", None) is not None:
        changes["params"] = {"model": args.model}
    try:
        scenario = load_scenario(args.scenario)
        return scenario.replace(**changes) if changes else scenario
    except ScenarioError as exc:
        raise UsageError(str(exc)) from exc
