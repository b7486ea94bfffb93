"""Operators plan with the plain setting unless the scenario asks for the refined one."""

import numpy as np
import pytest

from pinswarm.components.operator import CLEARANCE_LADDER, MAX_FOOTPRINT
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


def _wall_with_gap(gap: float) -> str:
    """20 agents before a wall across the map with a centred gap ``gap`` m wide (0: closed)."""
    low, high = 7.0 - gap / 2, 7.0 + gap / 2
    walls = (
        f"[[obstacles.wall]]\nstart = [12.0, -3.0]\nend = [12.0, {low}]\n"
        f"[[obstacles.wall]]\nstart = [12.0, {high}]\nend = [12.0, 17.0]\n"
        if gap > 0
        else "[[obstacles.wall]]\nstart = [12.0, -3.0]\nend = [12.0, 17.0]\n"
    )
    return f"""
seed = 3
[scenario]
name = "gap"
[agents]
count = 20
region = {{ xmin = 1.0, xmax = 6.5, ymin = 4.0, ymax = 10.0 }}
start = "lattice"
[world]
bounds = {{ xmin = 0.0, xmax = 24.0, ymin = 0.0, ymax = 14.0 }}
duration = 0.1
[goal]
position = [20.0, 7.0]
[control]
operators = 2
{walls}
"""


@pytest.mark.parametrize("gap", [1.5, 0.0])
def test_a_gap_narrower_than_two_r_prime_gets_a_single_file_route_and_a_closed_wall_says_what_was_tried(
    tmp_path, gap
):
    path = tmp_path / "gap.toml"
    path.write_text(_wall_with_gap(gap))
    sc = load_scenario(path)
    first = next(e for e in Engine(sc).run().events if e["kind"] == "plan")
    if gap:
        # 1.5 m < 2 r' = 1.56 m: only the last plan, r'/2 off obstacles, fits through
        assert first["status"] == "ok" and first["clearance"] == pytest.approx(sc.params.r_prime / 2)
    else:
        assert first["status"] != "ok" and first["clearance"] is None
        assert f"{sc.params.r_prime / 2:.2f}" in first["message"] and "clearances tried" in first["message"]


@pytest.mark.parametrize("gap", [4.0, 4.5])
def test_a_group_wider_than_a_gap_is_routed_with_the_widest_clearance_of_the_ladder_that_fits(tmp_path, gap):
    """The plan keeps r' + s·R off the gap's ends for the largest ladder share s with r' + s·R < gap / 2
    (a 4 m gap: r' + R/4, where the plan used to fall back to r' and hug the wall's ends)."""
    path = tmp_path / "gap.toml"
    path.write_text(_wall_with_gap(gap))
    sc = load_scenario(path)
    result = Engine(sc).run()
    q0 = result.arrays["q"][0]
    radius = min(float(np.sqrt(((q0 - q0.mean(axis=0)) ** 2).sum(axis=1)).max()), MAX_FOOTPRINT)
    rungs = [sc.params.r_prime + share * radius for share in CLEARANCE_LADDER]
    fitting = [c for c in rungs if c < gap / 2]
    first = next(e for e in result.events if e["kind"] == "plan")
    assert first["status"] == "ok"
    assert first["clearance"] == pytest.approx(max(fitting))
    assert first["clearance"] > sc.params.r_prime  # wider than r': the group's centre keeps off the ends
