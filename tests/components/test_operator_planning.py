"""Operators plan with the plain setting unless the scenario asks for the refined one."""

import pytest

from pinswarm.engine import Engine
from pinswarm.scenario import ScenarioError, load_scenario


def _first_plan(refine: bool) -> dict:
    sc = load_scenario(
        "paper-navigation", overrides={"world.duration": 0.1, "control.planner_refine": refine}
    )
    assert sc.planner_refine is refine
    result = Engine(sc).run()
    plans = [e for e in result.events if e["kind"] == "plan"]
    assert plans and plans[0]["status"] == "ok"
    return plans[0]


def test_refined_setting_plans_a_route_no_longer_than_the_plain_one():
    plain, refined = _first_plan(False), _first_plan(True)
    assert plain["seed"] == refined["seed"] and plain["start"] == refined["start"]
    assert refined["iterations"] > plain["iterations"]  # the refinement drew its boundary samples
    assert refined["length"] <= plain["length"] + 1e-9


def test_planner_refine_must_be_a_bool():
    with pytest.raises(ScenarioError, match="control.planner_refine"):
        load_scenario("paper-navigation", overrides={"control.planner_refine": "yes"})
