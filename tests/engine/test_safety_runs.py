"""End to end: whole runs under the safe default keep their margins where the paper model does not.

Each case runs the in-process engine over a scenario built here and judges the whole run with the
summary's safety figures (pinswarm.engine.safety_figures).
"""

from __future__ import annotations

import numpy as np
import pytest

from pinswarm.components import AgentController, Assignment, GroupInfo, Reference, World, sense
from pinswarm.engine import DelayLine, Engine
from pinswarm.engine.safety_figures import TOLERANCE
from pinswarm.geometry import ObstacleSet, Wall
from pinswarm.params import Params
from pinswarm.scenario import load_scenario, parse_scenario

D_SAFE = 0.3
DT = 0.02


def _cluster(cx: float, cy: float, rows: int, cols: int, spacing: float = 1.0) -> list[list[float]]:
    return [[cx + spacing * c, cy + spacing * r] for r in range(rows) for c in range(cols)]


def _scenario(
    positions, goal, *, model, duration, operators, bounds=(0.0, 20.0, 0.0, 14.0), walls=(), velocity=None
):
    spec = {
        "seed": 0,
        "agents": {"count": len(positions), "positions": positions},
        "world": {
            "bounds": dict(zip(("xmin", "xmax", "ymin", "ymax"), bounds, strict=True)),
            "duration": duration,
        },
        "goal": {"position": list(goal)},
        "control": {"operators": operators},
        "params": {"model": model},
    }
    if velocity is not None:
        spec["agents"]["velocity"] = velocity
    if walls:
        spec["obstacles"] = {"wall": [{"start": list(a), "end": list(b)} for a, b in walls]}
    return parse_scenario(spec, source="<test>")


def _crossing(model, seconds: float = 12.0):
    """Two groups of three whose every cross edge a split has broken, led head-on along one line.

    World and controllers only (no monitor): the assignment is fixed, the pins 0 and 3 get the
    other group's start as their reference.
    """
    params = Params(model=model)
    q0 = np.array([[0.0, 0.0], [-0.9, 0.5], [-0.9, -0.5], [8.0, 0.1], [8.9, 0.6], [8.9, -0.4]])
    world = World(q0, np.zeros_like(q0), ObstacleSet(), params, DT)
    ctrl = AgentController(range(6), 6, params, 1, dt=DT)
    broken = np.array([[i, j] for i in range(3) for j in range(3, 6)])
    groups = (
        GroupInfo(0, (0, 1, 2), 0, False, 0, (9.0, 0.0)),
        GroupInfo(1, (3, 4, 5), 3, False, 1, (-1.0, 0.0)),
    )
    pin = np.zeros(6, dtype=bool)
    pin[[0, 3]] = True
    assignment = Assignment(1, np.array([0, 0, 0, 1, 1, 1]), pin, np.zeros(6, dtype=bool), broken, groups)
    refs = {g.gid: Reference(0, g.operator, g.gid, g.goal, (0.0, 0.0), 0, "ok") for g in groups}
    bus = DelayLine(1)
    positions = []
    for k in range(int(seconds / DT)):
        state = world.state()
        positions.append(state.q)
        cmd, out = ctrl.step(sense(state, ctrl.ids, ObstacleSet(), params), assignment, refs, bus.deliver(k))
        bus.send(out)
        world.step(cmd.u)
    q = np.array(positions)
    between = np.linalg.norm(q[:, :3, None, :] - q[:, None, 3:, :], axis=3)
    return between.min(), q


def _same_goal(model):
    # Paper §4.1: the split leaves two groups that are led to one goal (the pins met 0.8 mm apart).
    return Engine(load_scenario("paper-navigation").replace(params={"model": model})).run()


def _minimal(model):
    # Paper §4.2's group with one operator (N_min = 9: minimal) from the paper model's random start, where
    # two agents begin 9.5 cm apart (the safe model's own random start is a hard core, so it is given
    # that start explicitly): eq 15 pulls every member towards the centre.
    paper = load_scenario("paper-pin-selection", overrides={"params.model": "paper"})
    sc = paper if model == "paper" else paper.replace(params={"model": model}, initial_q=paper.initial_q)
    return Engine(sc).run()


def _near_wall(model):
    # Agent 0 starts at rest 1 mm from a wall that stands between the group and its goal.
    positions = [[4.999, 5.0], [4.0, 5.0], [4.0, 6.0], [3.0, 5.5], [4.0, 4.0], [3.0, 4.5]]
    sc = _scenario(
        positions,
        (10.0, 12.0),
        model=model,
        duration=25.0,
        operators=1,
        walls=[((5.0, 1.0), (5.0, 9.0))],
    )
    return Engine(sc).run()


def test_safe_default_keeps_d_safe_where_the_paper_model_does_not():
    safe, paper = _same_goal("safe").summary, _same_goal("paper").summary
    assert safe["model"] == "safe" and paper["model"] == "paper"
    assert safe["min_separation"] >= D_SAFE - TOLERANCE
    assert safe["agent_ticks_below_d_safe"] == 0
    assert not safe["unsafe"]
    assert paper["min_separation"] < D_SAFE and paper["unsafe"]


def test_minimal_group_under_cohesion_recovers_its_margin_and_keeps_it():
    safe, paper = _minimal("safe"), _minimal("paper")
    start = safe.summary["start_min_separation"]
    assert start < D_SAFE  # the paper's uniform start puts two agents inside the margin
    assert safe.summary["min_separation"] >= start - TOLERANCE and not safe.summary["unsafe"]
    q = safe.arrays["q"][safe.arrays["t"] >= 1.0]
    gaps = np.linalg.norm(q[:, :, None, :] - q[:, None, :, :], axis=3)
    gaps[:, np.arange(9), np.arange(9)] = np.inf
    assert gaps.min() >= D_SAFE - TOLERANCE  # out to d_safe within a second, and kept
    assert paper.summary["min_separation"] < 0.01 and paper.summary["unsafe"]


def test_split_groups_that_cross_still_avoid_each_other():
    safe, q_safe = _crossing("safe")
    paper, q_paper = _crossing("paper")
    assert paper < D_SAFE  # no α term across a broken edge: the paper's groups run into each other
    assert safe >= D_SAFE - TOLERANCE
    # ... and the safe groups do get past each other rather than stopping.
    assert q_safe[-1, 0, 0] > 6.0 and q_safe[-1, 3, 0] < 2.0


def test_paper_navigation_still_splits_and_arrives_under_the_safe_default():
    res = _same_goal("safe")
    s = res.summary
    assert [e["reason"] for e in res.events if e["kind"] == "split"] == ["stretched"]
    assert s["splits"] >= 1 and s["min_group_size"] >= 3  # never below N_min = 3
    assert s["arrival_time"] is not None
    assert s["min_obstacle_clearance"] >= 0.1 - TOLERANCE


def test_agent_started_next_to_a_wall_never_enters_it():
    res = _near_wall("safe")
    s = res.summary
    assert s["wall_crossings"] == 0
    assert s["obstacle_penetrations"] == 0
    assert s["min_obstacle_clearance"] == pytest.approx(0.001, abs=1e-9)  # the start, never below
    t = res.arrays["t"]
    later = res.arrays["q"][t >= 1.0]
    clearance = ObstacleSet(walls=(Wall((5.0, 1.0), (5.0, 9.0)),)).clearance(later.reshape(-1, 2))
    assert clearance.min() >= 0.1 - TOLERANCE  # out to the clearance margin within a second
