"""Shared CLI arguments that select and override a scenario."""

from __future__ import annotations

from pinswarm.cli.errors import UsageError
from pinswarm.network import PIN_SELECTIONS
from pinswarm.params import MODELS
from pinswarm.scenario import Scenario, ScenarioError, load_scenario
from pinswarm.scenario.estimate import check_resources


def add_scenario_arguments(p) -> None:
    p.add_argument("scenario", help="bundled scenario name (see `pinswarm scenarios`) or a TOML file")
    p.add_argument("--seed", type=int, default=None, help="override the scenario seed")
    p.add_argument(
        "--pin-selection",
        default=None,
        metavar="METHOD",
        help=f"override the pin selection method ({', '.join(PIN_SELECTIONS)}, or one a plug-in of the "
        "scenario registers)",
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
    """The scenario with the command line's overrides, validated and within the resource estimate
    (:func:`pinswarm.scenario.estimate.check_resources`); bad input raises UsageError (exit 2)."""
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
        scenario = scenario.replace(**changes) if changes else scenario
        check_resources(scenario)
        return scenario
    except ScenarioError as exc:
        flags = [
            f
            for f, (dest, field) in _FLAG_FIELDS.items()
            if getattr(args, dest, None) is not None and any(where == field for where, _ in exc.errors)
        ]
        raise UsageError(str(exc) + (f" (set by {', '.join(flags)})" if flags else "")) from exc


# Command-line flags and the scenario field each one sets (so an error names both).
_FLAG_FIELDS = {
    "--seed": ("seed", "seed"),
    "--pin-selection": ("pin_selection", "control.pin_selection"),
    "--duration": ("duration", "world.duration"),
    "--delay-ticks": ("delay_ticks", "world.comm_delay"),
    "--model": ("model", "params.model"),
}
