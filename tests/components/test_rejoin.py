"""Stranded pieces and the routes that lead them back (safe model; components/pieces.py, rejoin.py)."""

import json
import subprocess
import sys

import numpy as np
import pytest

from pinswarm.components import Reference
from pinswarm.components.pieces import group_pieces, sight_blocked
from pinswarm.geometry import Circle, ObstacleSet, Wall
from pinswarm.model import gamma_term
from pinswarm.protocol import ProtocolError
from pinswarm.protocol import messages as pm
from pinswarm.scenario import load_scenario

SCENARIO = "tests/scenarios/straggler-behind-wall.toml"
WALL = ObstacleSet(walls=(Wall((6.0, 0.0), (6.0, 7.0)),))


def test_sight_is_blocked_by_a_crossed_wall_or_a_circle_only():
    a = np.array([[5.5, 2.0], [5.5, 8.0], [0.0, 0.0], [0.0, 0.0]])
    b = np.array([[6.5, 2.0], [6.5, 8.0], [4.0, 0.0], [0.0, 3.0]])
    obstacles = ObstacleSet(circles=(Circle((2.0, 0.5), 1.0),), walls=WALL.walls)
    # across the wall; above its end; through the circle (closest approach 0.5 < 1); beside it (2 > 1)
    assert sight_blocked(a, b, obstacles).tolist() == [True, False, True, False]
    assert sight_blocked(a, b, ObstacleSet()).tolist() == [False] * 4


def test_a_member_behind_a_wall_is_its_own_piece_even_within_r():
    q = np.array([[5.5, 2.5], [6.6, 2.5], [7.5, 2.0], [7.2, 3.2]])
    members = np.arange(4)
    whole = group_pieces(q, members, pin=2, r=1.3)
    assert whole.whole  # through the wall all are within r
    cut = group_pieces(q, members, pin=2, r=1.3, obstacles=WALL)
    assert cut.stranded.tolist() == [0] and cut.main.tolist() == [1, 2, 3]
    assert cut.start == (5.5, 2.5)
    np.testing.assert_allclose(cut.target, q[1:].mean(axis=0))
    np.testing.assert_allclose(cut.gap, np.hypot(*(q[0] - q[1:].mean(axis=0))))


def test_a_pin_that_leads_alone_is_not_a_stranded_piece():
    q = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.8], [4.0, 0.0]])
    assert group_pieces(q, np.arange(4), pin=3, r=1.3).whole
    far = group_pieces(q, np.arange(4), pin=0, r=1.3)
    assert far.stranded.tolist() == [3] and far.main.tolist() == [0, 1, 2]


def test_every_cut_off_piece_is_listed_largest_first():
    # Main piece of 3 (with the pin) left of x = 6; behind the wall a pair and, lower, a single member.
    q = np.array([[4.0, 2.0], [4.5, 3.0], [5.0, 2.0], [7.0, 5.0], [7.5, 5.8], [7.0, 1.0]])
    pieces = group_pieces(q, np.arange(6), pin=0, r=1.3, obstacles=WALL)
    assert pieces.main.tolist() == [0, 1, 2]
    assert [p.tolist() for p in pieces.others] == [[3, 4], [5]]
    assert pieces.stranded.tolist() == [3, 4]


def _guide_world():
    """A group whose main piece stands left of a wall at x = 6, with a pair behind the wall and a
    member shut in a box of walls (no route out)."""
    from pinswarm.components.operator import OperatorConfig
    from pinswarm.geometry import Bounds

    box = (
        Wall((8.0, 10.0), (12.0, 10.0)),
        Wall((12.0, 10.0), (12.0, 14.0)),
        Wall((12.0, 14.0), (8.0, 14.0)),
        Wall((8.0, 14.0), (8.0, 10.0)),
    )
    obstacles = ObstacleSet(walls=(*WALL.walls, *box))
    config = OperatorConfig(obstacles=obstacles, bounds=Bounds(0.0, 16.0, -4.0, 16.0), inflate=0.78, seed=3)
    q = np.array([[3.0, 2.0], [3.5, 3.0], [4.0, 2.0], [8.0, 3.0], [8.5, 3.8], [10.0, 12.0]])
    return config, q


def test_pieces_are_led_back_at_once_and_one_without_a_route_does_not_hold_up_the_others():
    from pinswarm.components import GroupInfo, WorldState
    from pinswarm.components.rejoin import REJOIN_SECONDS, RejoinGuide

    config, q = _guide_world()
    info = GroupInfo(0, tuple(range(6)), 0, True, 0, (3.0, 2.0))
    guide = RejoinGuide(0, config)
    events, entries = [], ()
    for k in range(int(REJOIN_SECONDS / config.dt) + 2 * 25):
        state = WorldState(k, q, np.zeros_like(q), np.zeros(6, dtype=bool), np.zeros((0, 2), dtype=np.int64))
        entries = guide.step(k, k + 1, state, info, events)
    kinds = [(e.kind, tuple(e.data["members"])) for e in events]
    assert ("rejoin", (3, 4)) in kinds and ("rejoin_no_route", (5,)) in kinds
    assert sorted(a for a, _, _ in entries) == [3, 4]  # the pair is led; the boxed member is not
    route = guide.routes[0]
    assert route.members == (3, 4)
    # The pair's route leaves from its centre and ends at the main piece's centre, round the wall.
    np.testing.assert_allclose(route.waypoints[0], q[[3, 4]].mean(axis=0), atol=1e-9)
    np.testing.assert_allclose(route.waypoints[-1], q[:3].mean(axis=0), atol=1e-9)
    assert route.waypoints[:, 1].max() > 7.0 + 0.78 - 1e-9  # over the wall's end (y = 7) at r' clearance


def test_the_rejoin_entries_cross_the_wire_and_bad_ones_are_refused():
    ref = Reference(7, 0, 2, (1.0, 2.0), (0.0, 0.0), 3, "ok", ((5, 4.25, -1.5), (9, 0.1, 0.2)))
    body = pm.ref_body(0, 6, ref, [])
    _, _, back, _ = pm.ref_from({"tick": 7, "body": body}, operators=1)
    assert back == ref
    for bad in ([[5, 1.0]], [[True, 1.0, 2.0]], [[-1, 1.0, 2.0]], [[5, float("nan"), 2.0]], "x"):
        body["ref"]["rejoin"] = bad
        with pytest.raises(ProtocolError, match="rejoin"):
            pm.ref_from({"tick": 7, "body": body}, operators=1)


def test_a_led_member_gets_eq16_towards_its_waypoint_in_place_of_cohesion():
    from pinswarm.engine import Engine

    scenario = load_scenario(SCENARIO)
    engine = Engine(scenario)
    for _ in range(200):  # the straggler is cut off from tick 0; its route comes at 3 s (150 ticks)
        engine.step()
    assert [r.members for r in engine.operators[0].rejoin.routes] == [(5,)]
    state, refs = engine.world.state(), dict(engine.references)
    engine.step()  # tick k = state.tick, under refs
    [(agent, x, y)] = refs[0].rejoin
    assert agent == 5
    terms = engine.controller.last_terms
    assert terms.cohesion[5].tolist() == [0.0, 0.0]
    assert np.abs(terms.cohesion[:5]).sum() > 0  # the others keep eq 15
    expected = gamma_term(state.q[[5]], state.p[[5]], np.array([[x, y]]), np.zeros((1, 2)), scenario.params)
    np.testing.assert_array_equal(terms.gamma[5], expected[0])


@pytest.mark.slow
def test_the_straggler_is_led_round_the_wall_and_the_swarm_arrives(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, "-m", "pinswarm.cli.main", "simulate", SCENARIO, "--out", str(out), "--quiet"],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "run.json").read_text())
    kinds = [(e["kind"], e.get("members")) for e in doc["events"]]
    assert ("rejoin", [5]) in kinds and ("rejoined", [5]) in kinds
    s = doc["summary"]
    assert s["arrival_time"] is not None and not s["unsafe"] and s["wall_crossings"] == 0
