"""Measures of one run on hand-made arrays."""

import numpy as np
import pytest

from pinswarm.experiments import metrics


def _arrays():
    # Two rows, three agents. Row 0: everyone in group 0, agent 0 is the pin, waypoint (1, 1).
    # Row 1: agent 2 failed (group -1), agent 1 is the pin, waypoint (0, 0).
    q = np.array([[[0.0, 0.0], [2.0, 0.0], [1.0, 3.0]], [[3.0, 4.0], [2.0, 0.0], [9.0, 9.0]]])
    nan = np.nan
    q_ref = np.full((2, 3, 2), nan)
    q_ref[0, 0] = [1.0, 1.0]
    q_ref[1, 1] = [0.0, 0.0]
    u = np.zeros((2, 3, 2))
    u[0, 0] = [3.0, 4.0]
    u[1, 1] = [0.0, 2.0]
    return {
        "t": np.array([0.0, 0.02]),
        "tick": np.array([0, 1]),
        "q": q,
        "u": u,
        "q_ref": q_ref,
        "group": np.array([[0, 0, 0], [0, 0, -1]]),
        "pin": np.array([[True, False, False], [False, True, False]]),
        "minimal": np.array([[True, True, True], [True, True, False]]),
        "q_vn": np.array([[[1.0, 1.0]] * 3, [[2.5, 2.0], [2.5, 2.0], [nan, nan]]]),
    }


def test_lead_pin():
    assert metrics.lead_pin(np.array([[False, True, True], [False, False, False]])).tolist() == [1, -1]


def test_centroid_and_tracking_error():
    a = _arrays()
    np.testing.assert_allclose(metrics.pin_group_centroid(a), [[1.0, 1.0], [2.5, 2.0]])
    # Row 0: centroid (1, 1) on the waypoint -> 0. Row 1: centroid of live members (2.5, 2) to (0, 0).
    np.testing.assert_allclose(metrics.tracking_error(a), [0.0, np.hypot(2.5, 2.0)])
    assert metrics.rms(metrics.tracking_error(a)) == pytest.approx(np.sqrt((2.5**2 + 2.0**2) / 2))


def test_pin_effort():
    np.testing.assert_allclose(metrics.pin_effort(_arrays()), [5.0, 2.0])


def test_distance_travelled():
    q = np.array([[[0.0, 0.0], [1.0, 1.0]], [[3.0, 4.0], [1.0, 1.0]], [[3.0, 5.0], [1.0, 2.0]]])
    np.testing.assert_allclose(metrics.distance_travelled(q), [6.0, 1.0])


def test_spread_and_vn_error():
    a = _arrays()
    mean, mx = metrics.spread(a)
    d0 = np.linalg.norm(a["q"][0] - [1.0, 1.0], axis=1)
    assert mean[0] == pytest.approx(d0.mean()) and mx[0] == pytest.approx(d0.max())
    assert mean[1] == pytest.approx(np.hypot(0.5, 2.0))  # both live members are 2.06 m from (2.5, 2)
    np.testing.assert_allclose(metrics.vn_estimate_error(a), [0.0, 0.0])


def test_network_edges_and_components():
    q = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [5.0, 0.0]])
    live = np.ones(4, dtype=bool)
    assert metrics.network_edges(q, live, 1.3).tolist() == [[0, 1], [1, 2]]
    assert metrics.graph_components(q, live, 1.3)[0] == 2
    count, labels = metrics.graph_components(q, live, 1.3, broken=np.array([[1, 2]]))
    assert count == 3 and labels[0] == labels[1] != labels[2]
    live[3] = False
    count, labels = metrics.graph_components(q, live, 1.3)
    assert count == 1 and labels[3] == -1


def test_broken_edges_by_row():
    events = [{"tick": 2, "kind": "split", "broken_edges": [[3, 1]]}, {"tick": 0, "kind": "plan"}]
    rows = metrics.broken_edges_by_row(events, np.array([0, 1, 2, 3]))
    assert [r.tolist() for r in rows] == [[], [], [[1, 3]], [[1, 3]]]


def test_centroid_progress():
    a = _arrays()
    # Centroid (1, 1) -> (2.5, 2); goal (5, 5): distance 5.657 -> 3.905.
    assert metrics.centroid_progress(a, (5.0, 5.0)) == pytest.approx(np.hypot(4, 4) - np.hypot(2.5, 3.0))
