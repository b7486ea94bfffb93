"""A boolean is never a number at the gateway (issue 31): ``true`` used to be read as 1 (a goal
``{"x": true, "y": 7}`` became [1.0, 7.0], ``duration: true`` a 1 s mission). Every number of a request
body is strict (``pinswarm.gateway.models.Number`` / ``Integer``); the scenario model already was.

The models are checked field by field; the routes the issue names are checked on a real gateway, each
beside the same request with a real number, which is accepted."""

from __future__ import annotations

import json

import httpx
import pytest

from pinswarm.gateway import models as M

from .conftest import ADMIN, ALICE, start_mission, wait_for

API = "/api/v1"

# (model, a valid body, the numeric fields to set to a boolean)
BODIES = [
    (M.GoalRequest, {"x": 1.0, "y": 7.0}, ["x", "y"]),
    (M.ReferenceRequest, {"x": 1.0, "y": 7.0}, ["x", "y"]),
    (M.WaypointsRequest, {"waypoints": [{"x": 1, "y": 2}], "acceptance_radius": 0.5}, ["acceptance_radius"]),
    (M.StepRequest, {"ticks": 3}, ["ticks"]),
    (
        M.MissionCreate,
        {"scenario": "paper-navigation", "seed": 1, "duration": 5.0, "agents_per_process": 2},
        ["seed", "duration", "agents_per_process"],
    ),
]


@pytest.mark.parametrize(
    "model, body, field",
    [(m, b, f) for m, b, fields in BODIES for f in fields],
    ids=lambda v: v.__name__ if isinstance(v, type) else None,
)
@pytest.mark.parametrize("boolean", [True, False])
def test_every_number_of_a_request_model_refuses_a_boolean(model, body, field, boolean):
    model.model_validate(body)  # the body as given is valid
    with pytest.raises(ValueError, match=field):
        model.model_validate({**body, field: boolean})
    with pytest.raises(ValueError, match=field):
        model.model_validate_json(json.dumps({**body, field: boolean}))


def test_nested_numbers_refuse_booleans_too():
    with pytest.raises(ValueError, match="groups"):
        M.MergeRequest.model_validate({"groups": [True, 2]})
    with pytest.raises(ValueError, match="waypoints"):
        M.WaypointsRequest.model_validate({"waypoints": [{"x": True, "y": 2}]})
    with pytest.raises(ValueError, match="ticks"):
        M.StepRequest.model_validate({"ticks": "3"})  # nor a string
    assert M.GoalRequest.model_validate({"x": 1, "y": 7}).xy() == (1.0, 7.0)  # an integer is a number


@pytest.fixture(scope="module")
def strict_mission(gateway):
    m = start_mission(
        gateway, scenario="paper-pin-selection", agents_per_process=9, duration=300, id="strict"
    )
    yield m
    with gateway.client() as c:
        c.stop_mission(m.id)


def _post(gw, path: str, body, token: str = ADMIN) -> httpx.Response:
    return httpx.post(
        f"{gw.url}{API}{path}", json=body, headers={"Authorization": f"Bearer {token}"}, timeout=30
    )


def _refused(r: httpx.Response, field: str) -> None:
    assert r.status_code == 422, (r.status_code, r.text)
    assert r.json()["detail"].startswith(f"body.{field}:"), r.text


def test_a_boolean_goal_is_refused_and_a_number_accepted(gateway, strict_mission):
    mid = strict_mission.id
    _refused(_post(gateway, f"/missions/{mid}/goal", {"x": True, "y": 7}), "x")
    _refused(_post(gateway, f"/missions/{mid}/goal", {"x": 10, "y": False}), "y")
    _refused(_post(gateway, f"/missions/{mid}/groups/0/goal", {"x": True, "y": 7}), "x")
    r = _post(gateway, f"/missions/{mid}/goal", {"x": 10, "y": 1})
    assert r.status_code == 202 and r.json()["goal"] == [10.0, 1.0], r.text


def test_a_boolean_operator_reference_is_refused_and_a_number_accepted(gateway, strict_mission):
    mid = strict_mission.id
    wait_for(
        lambda: _post(gateway, f"/missions/{mid}/groups/0/claim", None, ALICE).status_code == 200, 20, "claim"
    )
    try:
        _refused(_post(gateway, f"/missions/{mid}/groups/0/reference", {"x": True, "y": 1}, ALICE), "x")
        bad = {"waypoints": [{"x": 5, "y": True}]}
        _refused(_post(gateway, f"/missions/{mid}/groups/0/waypoints", bad, ALICE), "waypoints.0.y")
        r = _post(gateway, f"/missions/{mid}/groups/0/reference", {"x": 5, "y": 1}, ALICE)
        assert r.status_code == 202 and r.json()["reference"] == [5.0, 1.0], r.text
    finally:
        _post(gateway, f"/missions/{mid}/groups/0/release", None, ALICE)


@pytest.mark.parametrize("field", ["duration", "seed", "agents_per_process"])
def test_a_mission_with_a_boolean_duration_seed_or_agents_per_process_is_refused(gateway, field):
    before = {m["id"] for m in httpx.get(f"{gateway.url}{API}/missions", timeout=10).json()["missions"]}
    _refused(_post(gateway, "/missions", {"scenario": "paper-pin-selection", field: True}), field)
    after = {m["id"] for m in httpx.get(f"{gateway.url}{API}/missions", timeout=10).json()["missions"]}
    assert after == before  # nothing was started


def test_a_boolean_in_the_overrides_is_refused_by_the_scenario_model(gateway):
    r = _post(
        gateway, "/missions", {"scenario": "paper-pin-selection", "overrides": {"world.duration": True}}
    )
    assert r.status_code == 422 and "world.duration: must be a number, got boolean" in r.json()["detail"]
