"""Hop delays (eq 14, docs/model.md §3): j's state reaches i exactly h_ij * c ticks late, by message
passing."""

import numpy as np
import pytest

from pinswarm.components import AgentController, Assignment, GroupInfo, WorldState, sense
from pinswarm.engine import DelayLine
from pinswarm.geometry import ObstacleSet
from pinswarm.network import proximity_edges
from pinswarm.params import Params

PARAMS = Params()


def _assignment(n: int, tick: int) -> Assignment:
    members = tuple(range(n))
    return Assignment(
        tick=tick,
        group=np.zeros(n, dtype=np.int64),
        pin=np.eye(1, n, 0, dtype=bool)[0],
        minimal=np.ones(n, dtype=bool),
        broken=np.zeros((0, 2), dtype=np.int64),
        groups=(GroupInfo(0, members, 0, True, 0, (0.0, 0.0)),),
    )


def _state(q: np.ndarray, tick: int) -> WorldState:
    p = np.zeros_like(q)
    return WorldState(tick, q, p, np.zeros(len(q), bool), proximity_edges(q, PARAMS.r))


@pytest.mark.parametrize("c", [1, 2, 3])
@pytest.mark.parametrize("shard_size", [1, 5])
def test_path_graph_delays_are_hops_times_c(c, shard_size):
    # Path 0-1-2-3-4 with unit spacing: neighbours only at distance 1 (< r = 1.3), hop count = |i - j|.
    n = 5
    shards = [list(range(s, min(s + shard_size, n))) for s in range(0, n, shard_size)]
    ctrls = [AgentController(ids, n, PARAMS, delay_ticks=c, dt=0.02) for ids in shards]
    bus = DelayLine(c)
    ticks = 4 * c + 6
    for k in range(ticks):
        # A tiny tick-dependent drift keeps the graph fixed and makes every state unique.
        q = np.column_stack([np.arange(n) * 1.0 + 1e-4 * k, np.zeros(n)])
        state = _state(q, k)
        inbox = bus.deliver(k)
        for ctrl in ctrls:
            frame = sense(state, ctrl.ids, ObstacleSet(), PARAMS)
            _, out = ctrl.step(frame, _assignment(n, k), {}, inbox)
            bus.send(out)
    k_last = ticks - 1
    holder = next(ctrl for ctrl in ctrls if 0 in ctrl.ids)
    stamps = holder.tables.stamps_of(0)
    for j in range(n):
        assert stamps[j] == k_last - j * c, (j, stamps)


def test_virtual_node_is_mean_of_delayed_states():
    # Two agents 1 m apart, c = 2: agent 0 knows agent 1's state from 2 ticks ago (eq 14).
    n, c = 2, 2
    ctrl = AgentController([0, 1], n, PARAMS, delay_ticks=c, dt=0.02)
    bus = DelayLine(c)
    cmds = []
    for k in range(6):
        q = np.array([[0.0, 0.0], [1.0 + 0.01 * k, 0.0]])
        state = _state(q, k)
        frame = sense(state, ctrl.ids, ObstacleSet(), PARAMS)
        cmd, out = ctrl.step(frame, _assignment(n, k), {}, bus.deliver(k))
        bus.send(out)
        cmds.append(cmd)
    # At tick 5 agent 0 holds its own state (0, 0) and agent 1's state of tick 3: x = 1.03.
    np.testing.assert_allclose(cmds[5].q_vn[0], [(0.0 + 1.03) / 2, 0.0], atol=1e-15)
    # At tick 1 nothing has arrived yet: the estimate is the agent itself.
    np.testing.assert_allclose(cmds[1].q_vn[0], [0.0, 0.0], atol=1e-15)
