"""How far a run got (pinswarm.engine.progress_figures), on recorded rows built by hand."""

import numpy as np
import pytest

from pinswarm.engine.progress_figures import STALL_SECONDS, goals_in_force, no_route_goals, progress_figures


def _rows(t, centre_of_t, n=4):
    offsets = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])[:n] - 0.5
    return np.stack([centre_of_t(tk) + offsets for tk in t])


def test_a_group_that_stopped_short_is_stalled_with_its_distance_left():
    t = np.arange(0, 30.0, 0.1)
    q = _rows(t, lambda tk: np.array([min(tk, 10.0), 0.0]))  # moves 10 m in 10 s, then stops
    group = np.zeros((len(t), 4), dtype=int)
    fig = progress_figures(t, q, group, [], (20.0, 0.0), 1.0)
    assert fig["distance_left"] == pytest.approx(10.0)
    (g,) = fig["final_groups_detail"]
    assert not g["arrived"] and g["centre"] == pytest.approx([10.0, 0.0])
    # The centre was last more than 0.5 m from its end point at t = 9.4 s: still since 9.5 s.
    assert g["stalled_for"] == pytest.approx(t[-1] - 9.5, abs=1e-6)
    assert fig["stalled_groups"] == [
        {"group": 0, "agents": 4, "distance_left": g["distance_left"], "stalled_for": g["stalled_for"]}
    ]


def test_an_arrived_or_moving_group_is_not_stalled():
    t = np.arange(0, 30.0, 0.1)
    moving = _rows(t, lambda tk: np.array([0.5 * tk, 0.0]))
    group = np.zeros((len(t), 4), dtype=int)
    assert progress_figures(t, moving, group, [], (40.0, 0.0), 1.0)["stalled_groups"] == []
    arrived = _rows(t, lambda tk: np.array([min(tk, 10.0), 0.0]))
    fig = progress_figures(t, arrived, group, [], (10.5, 0.0), 1.0)
    assert fig["final_groups_detail"][0]["arrived"] and fig["stalled_groups"] == []
    assert fig["final_groups_detail"][0]["stalled_for"] > STALL_SECONDS


def test_split_groups_inherit_their_goal_and_goal_events_change_it():
    events = [
        {"tick": 0, "kind": "group_created", "group": 0},
        {"tick": 5, "kind": "split", "group": 0, "new_group": 1},
        {"tick": 9, "kind": "goal", "group": 0, "goal": [3.0, 4.0]},
        {"tick": 9, "kind": "regroup", "group": 0, "new_group": 2},
    ]
    assert goals_in_force(events, (10.0, 0.0)) == {0: (3.0, 4.0), 1: (10.0, 0.0), 2: (3.0, 4.0)}
    t = np.array([0.0, 1.0])
    q = np.zeros((2, 4, 2))
    group = np.array([[0, 0, 0, 0], [0, 0, 1, 1]])
    fig = progress_figures(t, q, group, events, (10.0, 0.0), 1.0)
    assert [g["goal"] for g in fig["final_groups_detail"]] == [[3.0, 4.0], [10.0, 0.0]]
    assert fig["distance_left"] == pytest.approx(10.0)


def test_no_route_goals_once_per_group_and_goal():
    events = [
        {"tick": 1, "kind": "plan", "group": 0, "goal": [5.0, 5.0], "status": "no_path", "message": "m"},
        {"tick": 1, "kind": "no_route", "group": 0, "goal": [5.0, 5.0], "message": "m"},
        {"tick": 90, "kind": "plan", "group": 0, "goal": [5.0, 5.0], "status": "no_path", "message": "m"},
        {"tick": 95, "kind": "plan", "group": 0, "goal": [6.0, 5.0], "status": "ok", "message": ""},
        {
            "tick": 99,
            "kind": "plan",
            "group": 1,
            "goal": [5.0, 5.0],
            "status": "goal_invalid",
            "message": "x",
        },
    ]
    assert no_route_goals(events) == [
        {"group": 0, "goal": [5.0, 5.0], "tick": 1, "message": "m"},
        {"group": 1, "goal": [5.0, 5.0], "tick": 99, "message": "x"},
    ]
