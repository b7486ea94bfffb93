"""``POST /api/v1/scenarios/parse``: a scenario file's text -> the inline mapping ``POST /missions`` takes.

The web page's start form reads a scenario file the user picks (TOML, as the bundled ones, or JSON) and
sends its text here; the answer is the mapping, validated as ``POST /missions`` validates an inline
scenario (422 naming the field, or the TOML line), with the figures the form shows (name, agents,
duration). The page then starts
the mission with ``{"scenario": <that mapping>, ...}``. The gateway reads no file: the text is the body.

Admin only (only the admin starts missions), a JSON body (so a foreign web page cannot send it without a
CORS preflight, which the gateway does not grant), at most :data:`MAX_TEXT` characters. The text's
nesting depth and key length are checked before it is parsed (:mod:`pinswarm.scenario.text_limits`).
"""

import json
import tomllib
from typing import Any, Literal

from fastapi import FastAPI
from pydantic import BaseModel, ConfigDict, Field

from pinswarm.scenario import ScenarioError
from pinswarm.scenario.text_limits import check_json_text, check_toml_text

from .missions import ApiError, build_scenario
from .models import API_PREFIX, MissionCreate

MAX_TEXT = 1_000_000


class ScenarioText(BaseModel):
    model_config = ConfigDict(extra="forbid")

    text: str = Field(max_length=MAX_TEXT, description="the file's contents")
    format: Literal["toml", "json"] = Field(default="toml", description="toml (as bundled) or json")
    filename: str | None = Field(default=None, max_length=255, description="for messages only")


class ParsedScenario(BaseModel):
    scenario: dict[str, Any] = Field(description="the inline mapping for POST /missions")
    name: str
    description: str
    n_agents: int
    operators: int
    duration: float


def parse_text(body: ScenarioText) -> ParsedScenario:
    label = body.filename or f"<uploaded {body.format}>"
    try:  # nesting and key length on the raw text, before any parse (a deep dotted key costs GBs)
        check = check_toml_text if body.format == "toml" else check_json_text
        check(body.text, label)
    except ScenarioError as exc:
        raise ApiError(422, f"scenario: {exc}") from None
    try:
        mapping = tomllib.loads(body.text) if body.format == "toml" else json.loads(body.text)
    except (tomllib.TOMLDecodeError, ValueError) as exc:  # the message carries the line and column
        raise ApiError(422, f"scenario: {label}: {body.format.upper()} syntax error: {exc}") from None
    except RecursionError:
        raise ApiError(422, f"scenario: {label}: nested too deeply") from None
    if not isinstance(mapping, dict):
        raise ApiError(422, f"scenario: {label}: must be a table, got {type(mapping).__name__}")
    try:
        json.dumps(mapping, allow_nan=False)  # TOML dates, inf or nan cannot travel as the API's JSON
    except (TypeError, ValueError, RecursionError) as exc:
        raise ApiError(422, f"scenario: {label}: holds a value JSON cannot carry ({exc})") from None
    sc = build_scenario(MissionCreate(scenario=mapping))  # exactly as POST /missions will judge it
    return ParsedScenario(
        scenario=mapping,
        name=sc.name,
        description=sc.description,
        n_agents=sc.n_agents,
        operators=sc.operators,
        duration=sc.duration,
    )


def add_upload_route(app: FastAPI, admin_dependency, errors) -> None:
    """Register ``POST /scenarios/parse`` behind ``admin_dependency`` (tag "missions")."""

    @app.post(
        f"{API_PREFIX}/scenarios/parse",
        response_model=ParsedScenario,
        responses=errors(401, 403, 413, 422),
        tags=["missions"],
    )
    def parse_scenario_text(body: ScenarioText, who: admin_dependency):
        return parse_text(body)
