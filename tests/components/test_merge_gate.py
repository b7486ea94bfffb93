"""The safe model merges only groups that can stop at their goal as one (components/monitor.py)."""

import numpy as np
import pytest

from pinswarm.components import WorldState
from pinswarm.components.monitor import MERGE_REST_SPEED, NetworkMonitor, _Group
from pinswarm.network import proximity_edges
from pinswarm.params import Params
from pinswarm.planning.drive import group_deceleration

PARAMS = Params()
GOAL = (0.0, 0.0)
# Two groups of 4 side by side on the x axis, their members within r of each other across the seam.
Q = np.array([[x, y] for x in (1.0, 1.8, 2.6, 3.4) for y in (0.0, 0.8)])


def _monitor(q: np.ndarray) -> NetworkMonitor:
    monitor = NetworkMonitor(len(q), 2, PARAMS, seed=1, goal=GOAL)
    monitor.initial(WorldState(0, q, np.zeros_like(q), np.zeros(len(q), bool), proximity_edges(q, PARAMS.r)))
    monitor.groups = {
        0: _Group(gid=0, members=np.arange(4), pin=0, operator=0, goal=GOAL),
        1: _Group(gid=1, members=np.arange(4, 8), pin=4, operator=1, goal=GOAL),
    }
    monitor.next_gid = 2
    return monitor


def _merges(speed: float, ticks: int = 30) -> list:
    monitor = _monitor(Q)
    p = np.tile([-speed, 0.0], (len(Q), 1))  # all heading for the goal at the same speed
    merges = []
    for k in range(1, ticks + 1):
        state = WorldState(k, Q, p, np.zeros(len(Q), bool), proximity_edges(Q, PARAMS.r))
        merges += [e for e in monitor.step(state).events if e.kind == "merge"]
    return merges


def test_the_stopping_bound_is_the_drives_deceleration_over_the_distance_left():
    distance = float(np.hypot(*Q.mean(axis=0)))
    a = group_deceleration(8, PARAMS.u_max)
    limit = np.sqrt(2 * a * distance + MERGE_REST_SPEED**2)
    # 8 agents 2.2 m from the goal: a = 0.3·3/8 m/s², so the merged group stops from ~1.3 m/s.
    assert limit == pytest.approx(np.sqrt(2 * 0.1125 * distance + 0.01))
    assert len(_merges(0.95 * limit)) == 1
    assert _merges(1.05 * limit) == []


def test_groups_at_rest_beside_their_goal_merge_and_fast_ones_do_not():
    assert len(_merges(0.0)) == 1
    assert _merges(2.0) == []
