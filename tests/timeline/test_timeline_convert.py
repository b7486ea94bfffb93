"""The pure conversion (record -> columns) and the entity table."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from pinswarm.geometry import Circle, ObstacleSet, Wall
from pinswarm.network import proximity_edges
from pinswarm.timeline import convert as cv
from pinswarm.timeline import entities as ent

DOC = Path(__file__).resolve().parents[2] / "docs" / "rerun.md"


def _random_rows(seed=0, t=30, n=14):
    rng = np.random.default_rng(seed)
    q = rng.uniform(0, 4, size=(t, n, 2))
    group = rng.integers(0, 3, size=(t, n))
    group[t // 2 :, 3] = -1  # agent 3 fails half-way
    return q, group, np.arange(100, 100 + t)


def _split_events(n):
    return [
        {"tick": 105, "kind": "split", "broken_edges": [[0, 1], [2, 5], [7, 4]]},
        {"tick": 120, "kind": "split", "broken_edges": [[1, 0], [9, 10]]},
        {"tick": 124, "kind": "merge", "members": [2, 3, 5, 6]},  # restores 2-5, not 4-7
    ]


@pytest.mark.parametrize("dense", [True, False])
def test_edges_equal_proximity_minus_broken(dense, monkeypatch):
    if not dense:
        monkeypatch.setattr(cv, "DENSE_PAIR_LIMIT", 0)
    q, group, ticks = _random_rows()
    n = q.shape[1]
    keys, since, until = cv.broken_schedule(_split_events(n), n)
    assert keys.tolist() == [0 * n + 1, 2 * n + 5, 4 * n + 7, 9 * n + 10]
    assert since.tolist() == [105, 105, 105, 120]  # the first split that broke an edge counts
    assert until.tolist() == [cv.NO_TICK, 124, cv.NO_TICK, cv.NO_TICK]  # the merge restored 2-5
    frames = cv.edge_frames(q, group, ticks, 1.3, (keys, since, until))
    for k, tick in enumerate(ticks.tolist()):
        live = group[k] >= 0
        prox = {tuple(e) for e in proximity_edges(q[k], 1.3, live).tolist()}
        gone = {
            (int(key) // n, int(key) % n)
            for key, s, u in zip(keys, since, until, strict=True)
            if s <= tick < u
        }
        active = frames.active.row(k)
        pairs_a = {tuple(p) for p in cv.Ragged(frames.active_pairs, frames.active.lengths).row(k).tolist()}
        pairs_b = {tuple(p) for p in cv.Ragged(frames.broken_pairs, frames.broken.lengths).row(k).tolist()}
        assert pairs_a == prox - gone
        assert pairs_b == prox & gone
        ends = {(tuple(s[0]), tuple(s[1])) for s in active.tolist()}
        assert ends == {(tuple(q[k, i]), tuple(q[k, j])) for i, j in pairs_a}
        d = [
            np.linalg.norm(q[k, i] - q[k, j])
            for i in range(n)
            for j in range(i + 1, n)
            if live[i] and live[j]
        ]
        np.testing.assert_allclose(frames.min_distance[k], min(d), rtol=1e-12)


def test_dense_and_sparse_agree(monkeypatch):
    q, group, ticks = _random_rows(seed=3, t=12, n=25)
    broken = cv.broken_schedule(_split_events(25), 25)
    dense = cv.edge_frames(q, group, ticks, 1.3, broken)
    monkeypatch.setattr(cv, "DENSE_PAIR_LIMIT", 0)
    sparse = cv.edge_frames(q, group, ticks, 1.3, broken)
    for a, b in ((dense.active, sparse.active), (dense.broken, sparse.broken)):
        assert np.array_equal(a.lengths, b.lengths) and np.array_equal(a.values, b.values)
    np.testing.assert_array_equal(dense.min_distance, sparse.min_distance)


def test_single_and_no_live_agents_give_nan_distance():
    q = np.zeros((2, 3, 2))
    q[:, :, 0] = [0.0, 1.0, 2.0]
    group = np.array([[0, -1, -1], [-1, -1, -1]])
    f = cv.edge_frames(q, group, np.array([0, 1]), 1.3, cv.broken_schedule([], 3))
    assert np.isnan(f.min_distance).all() and f.active.lengths.tolist() == [0, 0]
    assert cv.group_count(group).tolist() == [1, 0]


def test_group_count_and_series():
    group = np.array([[0, 0, 1, -1], [2, 2, 2, 2], [-1, -1, -1, -1], [5, 0, 5, 0]])
    assert cv.group_count(group).tolist() == [2, 1, 0, 2]
    q = np.arange(32, dtype=float).reshape(4, 4, 2)
    pin = np.array([[1, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0], [0, 1, 1, 0]], dtype=bool)
    q_ref = np.full((4, 4, 2), np.nan)
    q_ref[pin] = 0.0
    u = np.ones((4, 4, 2))
    s = cv.group_series(group, pin, q, u, q_ref)
    assert sorted(s) == [0, 1, 2, 5]
    assert s[0].rows.tolist() == [0, 3]
    np.testing.assert_allclose(s[0].tracking_error[0], np.linalg.norm(q[0, :2].mean(axis=0)))
    assert np.isnan(s[2].tracking_error[0]) and np.isnan(s[2].pin_effort[0])  # no pin in group 2
    np.testing.assert_allclose(s[5].pin_effort, [np.sqrt(2)])


def test_clearance_masks_failed_agents():
    obs = ObstacleSet(circles=(Circle((0.0, 0.0), 1.0),), walls=(Wall((5.0, -1.0), (5.0, 1.0)),))
    q = np.array([[[0.5, 0.0], [3.0, 0.0]], [[4.0, 0.0], [2.0, 0.0]]])
    group = np.array([[-1, 0], [0, 0]])
    np.testing.assert_allclose(cv.min_clearance(q, group, obs), [2.0, 1.0])
    assert cv.min_clearance(q, group, ObstacleSet()) is None


def test_labels_and_colours():
    assert cv.agent_labels(
        np.array([1, -1, 0]), np.array([True, False, False]), np.array([False, False, True])
    ) == [
        "0:g1 pin",
        "1 failed",
        "2:g0 stranded",
    ]
    c = cv.group_rgba(np.array([0, 10, -1]))
    assert c[0] == c[1] and c[2] == cv.FAILED_RGBA
    group = np.array([[0, 0], [0, 0], [0, 1], [0, 1]])
    pin = np.zeros((4, 2), dtype=bool)
    rows, last = cv.label_change_rows(group, pin, pin)
    assert rows.tolist() == [0, 2]
    assert cv.label_change_rows(group[2:], pin[2:], pin[2:], last)[0].tolist() == []
    assert cv.label_change_rows(group[2:], pin[2:], pin[2:], None)[0].tolist() == [0]


def test_goal_tracker_is_incremental():
    events = [
        {"tick": 0, "kind": "group_created", "group": 0},
        {"tick": 50, "kind": "split", "group": 0, "new_group": 1},
        {"tick": 80, "kind": "goal", "group": 1, "goal": [3.0, 4.0]},
        {"tick": 90, "kind": "group_removed", "group": 0},
    ]
    batch = cv.goal_frames(events, (1.0, 2.0))
    tracker = cv.GoalTracker((1.0, 2.0))
    live = [f for e in events for f in tracker.frames([e])]
    assert [f[0] for f in batch] == [0, 80, 90]
    assert [(t, p.tolist(), lab) for t, p, lab in batch] == [(t, p.tolist(), lab) for t, p, lab in live]
    assert batch[1][1].tolist() == [[1.0, 2.0], [3.0, 4.0]] and batch[1][2] == ["goal g0", "goal g1"]
    assert batch[2][1].tolist() == [[3.0, 4.0]]


def test_every_event_kind_has_text():
    kinds = [
        {
            "kind": "split",
            "group": 0,
            "new_group": 1,
            "members": [0],
            "new_members": [1],
            "broken_edges": [[0, 1]],
        },
        {"kind": "pin_change", "group": 0, "old": 1, "new": 2, "reason": "split", "method": "gramian"},
        {"kind": "group_created", "group": 0, "members": [0, 1], "pin": 0, "operator": 0, "method": "random"},
        {"kind": "plan", "operator": 0, "group": 0, "status": "ok", "waypoints": [[0, 0]], "length": 1.5},
        {"kind": "plan", "operator": 0, "group": 0, "status": "ok", "source": "scenario", "waypoints": []},
        {"kind": "fault", "agent": 3, "group": 0, "was_pin": True},
        {"kind": "fault_injected", "agent": 3},
        {"kind": "goal", "group": 0, "goal": [1.0, 2.0]},
        {"kind": "fragmented", "group": 0},
        {"kind": "operator_idle", "operator": 1, "group": 2},
        {"kind": "something_new", "x": 1.23456},
    ]
    for e in kinds:
        text, level = cv.event_text({"tick": 7, **e})
        assert text.startswith(e["kind"]) and level in ("INFO", "WARN", "ERROR", "DEBUG")
    assert cv.event_text({"tick": 0, **kinds[5]})[1] == "ERROR"
    assert "x 1.235" in cv.event_text({"tick": 0, **kinds[-1]})[0]
    frames = cv.plan_frames([{"tick": 3, **kinds[3]}, {"tick": 9, **kinds[9]}])
    assert [(f.tick, f.operator, len(f.waypoints)) for f in frames] == [(3, 0, 1), (9, 1, 0)]


def test_sim_time_is_tick_times_dt_in_ns():
    assert cv.sim_time_ns(np.array([0, 1, 4000]), 0.02).tolist() == [0, 20_000_000, 80_000_000_000]


def test_entity_table_templates_and_docs():
    assert ent.template_of("/plots/metric/agent_12") == ent.METRIC
    assert ent.template_of("events/pin_change") == ent.EVENT
    assert ent.template_of("world/plans/operator_2") == ent.PLAN
    assert ent.template_of("world/agents/extra") is None
    assert ent.event_path("a b/c") == "events/a_b_c"
    paths = [e.path for e in ent.ENTITIES]
    assert len(paths) == len(set(paths))
    doc = DOC.read_text()
    documented = set(re.findall(r"^\| `([^`]+)` \| [A-Z][A-Za-z0-9]+ \|", doc, flags=re.M))
    assert documented == set(paths), "docs/rerun.md's entity table must list exactly entities.ENTITIES"
    assert f"`{ent.TICK}`" in doc and f"`{ent.SIM_TIME}`" in doc
