"""Line of sight under the safe model: a pair an obstacle separates is no α-edge and no relay link, but
keeps its repulsion, its safety row and its edge in the monitor's logical network; the paper model keeps
every pair (components/world.py ``sense``, controller.py ``alpha_neighbour_mask``). A pin cut off from
the largest piece of its group is found (components/pieces.py ``pin_cut_off``)."""

import numpy as np
import pytest

from pinswarm.components import NetworkMonitor
from pinswarm.components.controller import alpha_neighbour_mask, compute_terms, safety_rows
from pinswarm.components.messages import WorldState
from pinswarm.components.pieces import pin_cut_off
from pinswarm.components.world import sense
from pinswarm.geometry import ObstacleSet, Wall
from pinswarm.network import proximity_edges
from pinswarm.params import Params

WALL = ObstacleSet(walls=(Wall((0.0, -5.0), (0.0, 5.0)),))
# Agent 0 left of the wall, 1 right of it (1.2 m apart: the α-term attracts beyond d = 1), and agent 2
# above the wall's end, in sight of both.
Q = np.array([[-0.6, 0.0], [0.6, 0.0], [0.0, 5.9]])


def _state(q):
    q = np.asarray(q, dtype=float)
    n = len(q)
    failed = np.zeros(n, dtype=bool)
    return WorldState(0, q, np.zeros_like(q), failed, proximity_edges(q, Params().r, ~failed))


@pytest.mark.parametrize("model", ["safe", "paper"])
def test_a_wall_between_two_agents_cuts_their_alpha_edge_under_the_safe_model_only(model):
    params = Params(model=model)
    state = _state(Q[:2])
    frame = sense(state, np.arange(2), WALL, params)
    monitor = NetworkMonitor(2, 2, params, 0, (5.0, 0.0), obstacles=WALL)
    assignment, _ = monitor.initial(state)
    assert len(assignment.groups) == 1
    mask = alpha_neighbour_mask(frame, assignment, 2)
    terms = compute_terms(
        frame,
        assignment,
        np.zeros((2, 2)),
        np.zeros((2, 2)),
        np.zeros(2),
        np.full((2, 2), np.nan),
        np.full((2, 2), np.nan),
        params,
        2,
    )
    graph = monitor._graph(state)
    if model == "safe":
        assert frame.nbr_visible.tolist() == [False, False]
        assert not mask.any()
        # beyond d there is no repulsion, so nothing pulls the pair through the wall
        np.testing.assert_array_equal(terms.alpha, 0.0)
        # the pair keeps its safety rows: each agent has one towards the other beside the wall's own
        rows = safety_rows(frame, params, 0.02)
        for owner, towards in ((0, 1.0), (1, -1.0)):
            along = (rows.owner == owner) & np.isclose(rows.g[:, 0], towards) & np.isclose(rows.g[:, 1], 0.0)
            assert np.count_nonzero(along) == 2
    else:
        assert frame.nbr_visible is None and mask.all()
        assert terms.alpha[0, 0] > 0 and terms.alpha[1, 0] < 0  # attraction through the wall
    assert len(graph) == 1  # the logical network (splits, merges, pins) is the proximity graph


def test_a_pair_above_the_wall_end_stays_in_sight():
    params = Params()
    q = np.array([[-0.6, 5.3], [0.6, 5.3]])  # both above the wall's end at y = 5
    frame = sense(_state(q), np.arange(2), WALL, params)
    assert frame.nbr_visible.tolist() == [True, True]


def test_sight_is_computed_per_shard_as_for_the_whole_swarm():
    params = Params()
    q = np.array([[-0.6, 0.0], [0.6, 0.0], [0.6, 1.0], [-0.6, 1.0]])
    state = _state(q)
    whole = sense(state, np.arange(4), WALL, params)
    pairs = {
        (int(whole.ids[o]), int(j)): bool(v)
        for o, j, v in zip(whole.nbr_owner, whole.nbr_id, whole.nbr_visible, strict=True)
    }
    for shard in (np.array([0, 2]), np.array([1, 3])):
        part = sense(state, shard, WALL, params)
        for o, j, v in zip(part.nbr_owner, part.nbr_id, part.nbr_visible, strict=True):
            assert pairs[(int(shard[o]), int(j))] == bool(v)


def test_a_pin_cut_off_from_the_largest_piece_is_found_and_a_leading_piece_of_equal_size_is_not():
    q = np.array([[-0.6, 0.0], [0.6, 0.0], [0.6, 1.0], [1.4, 0.5]])
    members = np.arange(4)
    main, pin_piece = pin_cut_off(q, members, 0, 1.3, WALL)
    assert main.tolist() == [1, 2, 3] and pin_piece.tolist() == [0]
    assert pin_cut_off(q, members, 1, 1.3, WALL) is None  # the pin is in the largest piece
    assert pin_cut_off(q, members, 0, 1.3) is None  # no obstacle: one piece
    assert pin_cut_off(q[:2], members[:2], 0, 1.3, WALL) is None  # two pieces of one: a tie
    assert pin_cut_off(q, members, 7, 1.3, WALL) is None  # not a member


def _monitor_run(q_of_tick, ticks: int):
    """Step a safe-model monitor over positions ``q_of_tick(k)``; returns its events and final groups."""
    params = Params()
    q0 = q_of_tick(0)
    monitor = NetworkMonitor(len(q0), 1, params, 0, (20.0, 0.0), obstacles=WALL, split=False)
    monitor.initial(_state(q0))
    # make the agent left of the wall the pin, as if it had led the group there
    monitor.groups[0].pin = 0
    events = []
    for k in range(ticks):
        s = _state(q_of_tick(k))
        out = monitor.step(WorldState(k, s.q, s.p, s.failed, s.edges))
        events.extend(out.events)
    return events, monitor.groups


def test_a_pin_cut_off_behind_a_wall_is_replaced_by_one_of_the_largest_piece_after_four_seconds():
    q = np.array([[-0.6, 0.0], [0.6, 0.0], [0.6, 1.0], [1.4, 0.5], [1.5, -0.5]])
    events, groups = _monitor_run(lambda k: q, 260)
    changes = [e for e in events if e.kind == "pin_change" and e.data["reason"] == "cut off"]
    assert len(changes) == 1 and changes[0].data["old"] == 0
    assert changes[0].data["new"] in (1, 2, 3, 4) and groups[0].pin == changes[0].data["new"]
    assert changes[0].tick - 1 >= round(4.0 / 0.02)  # not before PIN_CUT_SECONDS


def test_a_cut_off_pin_that_closes_in_is_kept():
    def q_of_tick(k):  # the pin and agent 5 behind the wall; the pin comes towards the rest at 0.4 m/s
        q = np.array([[-1.7, 0.5], [0.3, 0.0], [0.6, 1.0], [1.4, 0.5], [1.5, -0.5], [-0.9, 0.0]])
        q[0, 0] = min(-1.7 + 0.02 * 0.4 * k, -0.3)
        return q

    # checked every 0.5 s, it has closed 1 m at 3 s, then only 0.4 m: at 5 s (< 3 s + 4 s) it is still the pin
    events, groups = _monitor_run(q_of_tick, 250)
    assert not [e for e in events if e.kind == "pin_change"] and groups[0].pin == 0
    events, groups = _monitor_run(q_of_tick, 380)  # from 3 s on it does not close in by 1 m: 7 s
    assert [e.data["reason"] for e in events if e.kind == "pin_change"] == ["cut off"]


@pytest.mark.parametrize("model", ["safe", "paper"])
def test_cohesion_across_a_wall_keeps_only_its_velocity_part_under_the_safe_model(model):
    # Three agents of a minimal group: 0 left of the wall, 1 and 2 right of it. Each one's virtual-node
    # estimate is the centre; 0's line to it crosses the wall, 2's does not (both on the right).
    params = Params(model=model)
    q = np.array([[-0.6, 0.0], [0.6, 0.0], [1.4, 0.3]])
    state = _state(q)
    frame = sense(state, np.arange(3), WALL, params)
    monitor = NetworkMonitor(3, 1, params, 0, (5.0, 0.0), obstacles=WALL)
    assignment, _ = monitor.initial(state)
    assert assignment.minimal.all()
    q_vn = np.tile(q.mean(axis=0), (3, 1))
    p_vn = np.tile([0.2, -0.1], (3, 1))

    def cohesion(obstacles):
        return compute_terms(
            frame,
            assignment,
            np.zeros((3, 2)),
            np.zeros((3, 2)),
            np.zeros(3),
            q_vn,
            p_vn,
            params,
            3,
            obstacles=obstacles,
        ).cohesion

    whole = params.c1_vn * (q_vn - q) + params.c2_vn * p_vn  # eq 15 (the agents are at rest)
    np.testing.assert_allclose(cohesion(None), whole)
    got = cohesion(WALL)
    if model == "safe":
        np.testing.assert_allclose(got[0], params.c2_vn * p_vn[0])  # behind the wall: velocity part only
        np.testing.assert_allclose(got[1:], whole[1:])
    else:
        np.testing.assert_allclose(got, whole)
