"""The hostile scenario inputs through a real gateway's ``POST /api/v1/missions``: inline scenarios and
dotted-key overrides are validated by the same rules as a scenario file (422 naming the field), and
never start a mission, crash the gateway or answer 5xx."""

from __future__ import annotations

import copy
import json
import re
import sys
from pathlib import Path

import httpx
import pytest

from .conftest import ADMIN

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scenario"))
from hostile_cases import BASE, CASES, DELETE  # noqa: E402

INLINE = {c: ch for c, (ch, expected) in CASES.items() if isinstance(ch, dict) and expected is not None}
OVERRIDES = {
    "duration 1e9 past the API's cap": ({"world.duration": 1e9}, "world.duration"),
    "dt 5e-324": ({"world.dt": 5e-324}, "world.dt"),
    "comm_delay 1e308": ({"world.comm_delay": 1e308}, "world.comm_delay"),
    "planner_max_iterations 1e12": (
        {"control.planner_max_iterations": 10**12},
        "control.planner_max_iterations",
    ),
    "count boolean": ({"agents.count": True}, "agents.count"),
    "goal of booleans": ({"goal.position": [True, 1.0]}, "goal.position[0]"),
    "name with ../": ({"scenario.name": "../../../x"}, "scenario.name"),
    "plugin import refused": ({"plugins": ["no_such_module_xyz"]}, "plugins"),
    "unknown key": ({"world.gravity": 9.81}, "world.gravity"),
    "waypoint_spacing 1e-9": ({"control.waypoint_spacing": 1e-9}, "control.waypoint_spacing"),
    "too deep an override key": ({"a.b.c.d.e.f.g.h.i.j": 1}, "overrides"),
}


def inline(change: dict) -> dict:
    m = copy.deepcopy(BASE)
    for key, value in change.items():
        node, parts = m, key.split(".")
        for part in parts[:-1]:
            if not isinstance(node.get(part), dict):
                node[part] = {}
            node = node[part]
        if value is DELETE:
            node.pop(parts[-1], None)
        else:
            node[parts[-1]] = value
    return m


def post(gateway, body: dict) -> httpx.Response:
    return httpx.post(
        f"{gateway.url}/api/v1/missions",
        content=json.dumps(body),  # NaN and inf as JSON's NaN / Infinity tokens
        headers={"Authorization": f"Bearer {ADMIN}", "Content-Type": "application/json"},
        timeout=60,
    )


def assert_422(r: httpx.Response, expected) -> None:
    assert r.status_code == 422, (r.status_code, r.text[:2000])
    detail = r.json()["detail"]
    fields = expected if isinstance(expected, set) else {expected}
    assert any(re.search(re.escape(f) + r"(\[\d+\]|\.\w+)*: ", detail) for f in fields), detail


@pytest.mark.parametrize("case", sorted(INLINE))
def test_inline_scenario_refused_naming_the_field(gateway, case):
    expected = CASES[case][1]
    count = INLINE[case].get("agents.count")
    if isinstance(count, int) and not isinstance(count, bool) and count > 1000:
        expected = {expected, "agents.count"}  # the gateway's own cap on agents per mission may come first
    assert_422(post(gateway, {"scenario": inline(INLINE[case]), "pace": "fast"}), expected)


@pytest.mark.parametrize("case", sorted(OVERRIDES))
def test_overrides_obey_the_same_rules(gateway, case):
    change, field = OVERRIDES[case]
    assert_422(post(gateway, {"scenario": "paper-navigation", "overrides": change, "pace": "fast"}), field)


def test_nothing_started_and_gateway_healthy(gateway):
    r = httpx.get(f"{gateway.url}/api/v1/missions", headers={"Authorization": f"Bearer {ADMIN}"}, timeout=30)
    assert r.status_code == 200
    ids = (
        [m["id"] for m in r.json()] if isinstance(r.json(), list) else [m["id"] for m in r.json()["missions"]]
    )
    assert not any(i.startswith("m-") for i in ids), ids
