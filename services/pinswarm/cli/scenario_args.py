"""Shared CLI arguments that select and override a scenario.

Errors speak the user's language: a bad flag value is named by its flag and in its own unit
(``--delay-ticks must be >= 0 (got -1)``, not the scenario field ``world.comm_delay`` in seconds), a
scenario the schema rejects after an override names the flag too, and a mistyped bundled name gets a
"did you mean".
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from pinswarm.cli.errors import UsageError
from pinswarm.cli.parser import did_you_mean
from pinswarm.network.pins import PIN_SELECTIONS
from pinswarm.params import MODELS

# pinswarm.scenario (pydantic, the scenario models) loads when a scenario is read, not with the parser.
if TYPE_CHECKING:
    from pinswarm.scenario import Scenario, ScenarioError

# Scenario fields an override flag writes, for naming the flag when the schema rejects the value.
FLAG_OF_FIELD = {
    "seed": "--seed",
    "world.duration": "--duration",
    "world.comm_delay": "--delay-ticks",
    "control.pin_selection": "--pin-selection",
    "params.model": "--model",
}


def add_scenario_arguments(p) -> None:
    p.add_argument("scenario", help="bundled scenario name (see `pinswarm scenarios`) or a TOML file")
    p.add_argument("--seed", type=int, default=None, help="override the scenario seed (integer >= 0)")
    p.add_argument(
        "--pin-selection",
        default=None,
        metavar="METHOD",
        help=f"override the pin selection method ({', '.join(PIN_SELECTIONS)}, or one a plug-in of the "
        "scenario registers)",
    )
    p.add_argument("--duration", type=float, default=None, help="override the duration (s, > 0)")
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


def check_flag_values(args) -> None:
    """The override flags' own ranges, in their own units (before the scenario sees them)."""
    seed = getattr(args, "seed", None)
    if seed is not None and seed < 0:
        raise UsageError(f"--seed must be >= 0 (got {seed})")
    duration = getattr(args, "duration", None)
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise UsageError(f"--duration must be a number of seconds > 0 (got {duration:g})")
    delay = getattr(args, "delay_ticks", None)
    if delay is not None and delay < 0:
        raise UsageError(f"--delay-ticks must be >= 0 (got {delay})")


def scenario_error(exc: ScenarioError, name: str, given: Mapping[str, Any] | None = None) -> UsageError:
    """A :class:`ScenarioError` as the CLI reports it: with the flag that set the field, only when that
    flag was given (``given``: flag -> value; a value that came from the file is named by its field
    alone), and a "did you mean" for a mistyped bundled name."""
    from pinswarm.scenario import bundled_names

    field = getattr(exc, "field", "")
    text = str(exc)
    if "no such bundled scenario" in text:
        return UsageError(text + did_you_mean(str(name), bundled_names()))
    for prefix, flag in FLAG_OF_FIELD.items():
        if (field == prefix or field.startswith(prefix + ".")) and flag in (given or {}):
            return UsageError(f"{flag}: {text} (you gave {flag} {given[flag]})")
    return UsageError(text)


def load_for_cli(name: str, overrides: Mapping[str, Any] | None = None) -> Scenario:
    """``load_scenario`` with the CLI's errors (:func:`scenario_error`)."""
    from pinswarm.scenario import ScenarioError, load_scenario

    try:
        return load_scenario(name, overrides=overrides)
    except ScenarioError as exc:
        raise scenario_error(exc, name) from exc


def scenario_from_args(args) -> Scenario:
    """The scenario with the command line's overrides, validated and within the resource estimate
    (:func:`pinswarm.scenario.estimate.check_resources`); bad input raises UsageError (exit 2)."""
    from pinswarm.scenario import ScenarioError
    from pinswarm.scenario.estimate import check_resources

    check_flag_values(args)
    changes: dict[str, Any] = {}
    given: dict[str, Any] = {}
    for attr, key, flag in (
        ("seed", "seed", "--seed"),
        ("pin_selection", "pin_selection", "--pin-selection"),
        ("duration", "duration", "--duration"),
        ("delay_ticks", "delay_ticks", "--delay-ticks"),
    ):
        value = getattr(args, attr, None)
        if value is not None:
            changes[key] = value
            given[flag] = value
    if getattr(args, "model", None) is not None:
        changes["params"] = {"model": args.model}
        given["--model"] = args.model
    scenario = load_for_cli(args.scenario)
    try:
        scenario = scenario.replace(**changes) if changes else scenario
        check_resources(scenario)
        return scenario
    except ScenarioError as exc:
        raise scenario_error(exc, args.scenario, given) from exc
