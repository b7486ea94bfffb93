"""Control commands as the services check them, and the ACL the routers enforce (pure functions)."""

import math

import pytest

from pinswarm.protocol import ProtocolError
from pinswarm.protocol.control import (
    MAX_STEP_TICKS,
    monitor_control,
    operator_control,
    point_problem,
    world_control,
)
from pinswarm.scenario import load_scenario
from pinswarm.services.credentials import access_control, run_principals, writable_keys

SC = load_scenario("paper-navigation")
GOAL = [float(SC.goal[0]), float(SC.goal[1])]
OBSTACLE = [float(c) for c in SC.obstacles.circles[0].center]


def msg(command, args=None):
    return {
        "v": 3,
        "kind": "control",
        "run": "r",
        "tick": 0,
        "body": {"command": command, "args": args or {}},
    }


@pytest.mark.parametrize(
    "args",
    [
        {"goal": [math.nan, 0.0]},
        {"goal": [math.inf, 0.0]},
        {"goal": [1e9, 0.0]},
        {"goal": OBSTACLE},
        {"goal": [True, 1.0]},
        {"goal": {"x": True}},
        {"goal": [1.0]},
        {"goal": GOAL, "group": True},
        {"goal": GOAL, "group": -1},
        {"goal": GOAL, "group": 1.5},
        {"goal": GOAL, "at": -1},
        {"goal": GOAL, "at": False},
    ],
)
def test_monitor_drops_every_bad_goal(args):
    with pytest.raises(ProtocolError, match=r"control\.(args|command)"):
        monitor_control(msg("goal", args), SC)


def test_monitor_takes_a_valid_goal_and_merge():
    assert monitor_control(msg("goal", {"goal": GOAL, "group": 2, "at": 7}), SC)[1] == {
        "group": 2,
        "goal": tuple(GOAL),
        "at": 7,
    }
    assert monitor_control(msg("merge", {"groups": [1, 3]}), SC)[1] == {"groups": (1, 3), "at": None}
    for groups in ([1, 1], [1], [1, True], [-1, 2], "ab"):
        with pytest.raises(ProtocolError, match="groups"):
            monitor_control(msg("merge", {"groups": groups}), SC)
    with pytest.raises(ProtocolError, match="command"):
        monitor_control(msg("stop"), SC)


def test_world_commands_in_range_only():
    assert world_control(msg("step", {"ticks": 3})) == ("step", {"ticks": 3})
    assert world_control(msg("step")) == ("step", {"ticks": 1})
    assert world_control(msg("pace", {"factor": None})) == ("pace", {"factor": None})
    assert world_control(msg("pace", {"factor": 2})) == ("pace", {"factor": 2.0})
    for bad in (
        msg("step", {"ticks": 0}),
        msg("step", {"ticks": MAX_STEP_TICKS + 1}),
        msg("step", {"ticks": True}),
        msg("pace", {"factor": math.nan}),
        msg("pace", {"factor": math.inf}),
        msg("pace", {"factor": 0}),
        msg("pace", {"factor": True}),
        msg("goal", {"goal": GOAL}),
        {"v": 3, "kind": "control", "run": "r", "tick": 0, "body": {"command": 7}},
    ):
        with pytest.raises(ProtocolError):
            world_control(bad)


def test_operator_references_and_claimants_are_checked():
    assert operator_control(msg("reference", {"q_ref": GOAL}), SC)[1] == {"q_ref": tuple(GOAL)}
    assert operator_control(msg("claim", {"claimant": "alice"}), SC)[1] == {"claimant": "alice"}
    for bad in (
        msg("reference", {"q_ref": [math.nan, 0]}),
        msg("reference", {"q_ref": OBSTACLE}),
        msg("claim", {"claimant": "x" * 65}),
        msg("claim", {"claimant": ""}),
        msg("claim", {"claimant": 5}),
        msg("claim", {"claimant": "a\nb"}),
    ):
        with pytest.raises(ProtocolError):
            operator_control(bad, SC)


def test_point_problem_is_the_gateways_rule():
    assert point_problem(SC, *GOAL) is None
    assert "finite" in point_problem(SC, math.nan, 0.0)
    assert "bounds" in point_problem(SC, 1e9, 0.0)
    assert "obstacle" in point_problem(SC, *OBSTACLE)


def test_each_principal_writes_only_its_own_keys():
    assert writable_keys("agent-3", "r") == ["pinswarm/r/agents/3/cmd", "pinswarm/r/alive/agent-3"]
    assert writable_keys("monitor") == ["pinswarm/*/monitor/assign", "pinswarm/*/alive/monitor"]
    assert writable_keys("gateway") == [
        "pinswarm/*/control/**",
        "pinswarm/*/mission",
    ]  # mission: serve --deploy
    assert writable_keys("launcher") == []  # the launcher of up --deploy reads only
    assert not any(
        "control" in k for p in ("world", "monitor", "operator-0", "agent-0") for k in writable_keys(p)
    )
    with pytest.raises(ValueError):
        writable_keys("agent-x")
    acl = access_control(run_principals(2, 3, gateway=True), "r")
    assert acl["enabled"] and acl["default_permission"] == "deny"
    writers = {r["id"]: r["key_exprs"] for r in acl["rules"] if r["id"].startswith("write-")}
    assert [p for p, keys in writers.items() if any("monitor/assign" in k for k in keys)] == ["write-monitor"]
    assert [p for p, keys in writers.items() if any("/control/" in k for k in keys)] == ["write-gateway"]
    assert {s["id"] for s in acl["subjects"]} == {p[6:] for p in writers}
