"""Hop delays (eq 14, docs/model.md §3): j's state reaches i exactly h_ij * c ticks late, by message
passing."""

import numpy as np
import pytest

from pinswarm.components import AgentController, Assignment, GroupInfo, Reference, WorldState, sense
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


def _run_path(c: int, shard_size: int, references=lambda k: {}, visit=None) -> tuple[list, int]:
    """Run the path 0-1-2-3-4 (unit spacing: neighbours only at distance 1 < r = 1.3, so the hop count
    is |i - j|) as one minimal group with pin 0, in shards of ``shard_size`` with link delay c. A tiny
    tick-dependent drift keeps the graph fixed and makes every state unique. ``visit(k, ctrl, cmd)``
    sees every step. Returns the controllers and the last tick."""
    n = 5
    shards = [list(range(s, min(s + shard_size, n))) for s in range(0, n, shard_size)]
    ctrls = [AgentController(ids, n, PARAMS, delay_ticks=c, dt=0.02) for ids in shards]
    bus = DelayLine(c)
    ticks = 4 * c + 6
    for k in range(ticks):
        q = np.column_stack([np.arange(n) * 1.0 + 1e-4 * k, np.zeros(n)])
        inbox = bus.deliver(k)
        for ctrl in ctrls:
            frame = sense(_state(q, k), ctrl.ids, ObstacleSet(), PARAMS)
            cmd, out = ctrl.step(frame, _assignment(n, k), references(k), inbox)
            bus.send(out)
            if visit is not None:
                visit(k, ctrl, cmd)
    return ctrls, ticks - 1


@pytest.mark.parametrize("c", [1, 2, 3])
@pytest.mark.parametrize("shard_size", [1, 5])
def test_path_graph_delays_are_hops_times_c(c, shard_size):
    ctrls, k_last = _run_path(c, shard_size)
    holder = next(ctrl for ctrl in ctrls if 0 in ctrl.ids)
    stamps = holder.tables.stamps_of(0)
    for j in range(5):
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


def _reference(k: int) -> dict[int, Reference]:
    # A reference unique to its tick: x = 100 + k.
    return {0: Reference(k, 0, 0, (100.0 + k, 0.0), (0.5, 0.0), 0, "ok")}


@pytest.mark.parametrize("c", [1, 2])
@pytest.mark.parametrize("shard_size", [1, 5])
def test_the_pins_reference_reaches_member_j_after_hops_times_c_and_steers_its_virtual_node(c, shard_size):
    # Safe model, the minimal group of _run_path: the goal reaches agent j through its neighbours,
    # j * c ticks after the pin wrote it, and every member that knows it steers its own virtual-node
    # estimate by it (eq 16, first case); the others get no navigation term yet.
    def visit(k, ctrl, cmd):
        for r, agent in enumerate(ctrl.ids):
            known = ctrl.tables.references_of(np.array([agent]), np.zeros(5, dtype=np.int64))[0]
            gamma = ctrl.last_terms.gamma[r]
            if k < agent * c:
                assert np.isnan(known).all() and not gamma.any(), (k, agent)
                continue
            x = 100.0 + k - agent * c
            np.testing.assert_array_equal(known, [x, 0.0, 0.5, 0.0])
            expected = PARAMS.c1_gamma * (np.array([x, 0.0]) - cmd.q_vn[r]) + PARAMS.c2_gamma * (
                np.array([0.5, 0.0]) - cmd.p_vn[r]
            )
            np.testing.assert_allclose(gamma, expected, rtol=1e-12)
            # Only the pin records the operator's reference (the others' is relayed).
            assert np.isfinite(cmd.q_ref[r]).all() == (agent == 0)

    _run_path(c, shard_size, _reference, visit)


def test_a_relayed_reference_of_another_group_is_not_taken():
    # Agents 0 and 1 share group 0 (pin 0) until a split at tick 3 puts agent 1 in group 1, which has no
    # reference yet: agent 1 drops group 0's reference it held, and ignores the one still in flight.
    n, c = 2, 2
    ctrl = AgentController([0, 1], n, PARAMS, delay_ticks=c, dt=0.02)
    bus = DelayLine(c)
    together = (GroupInfo(0, (0, 1), 0, True, 0, (0.0, 0.0)),)
    apart = (GroupInfo(0, (0,), 0, True, 0, (0.0, 0.0)), GroupInfo(1, (1,), 1, True, 1, (0.0, 0.0)))
    for k in range(7):
        split = k >= 3
        assignment = Assignment(
            tick=k,
            group=np.array([0, 1 if split else 0]),
            pin=np.array([True, False]),
            minimal=np.ones(2, dtype=bool),
            broken=np.zeros((0, 2), dtype=np.int64),
            groups=apart if split else together,
        )
        q = np.array([[0.0, 0.0], [1.0, 0.0]])
        frame = sense(_state(q, k), ctrl.ids, ObstacleSet(), PARAMS)
        _, out = ctrl.step(frame, assignment, _reference(k), bus.deliver(k))
        bus.send(out)
        known = ctrl.tables.references_of(np.array([1]), assignment.group)[0]
        if k in (2,):
            np.testing.assert_array_equal(known, [100.0, 0.0, 0.5, 0.0])  # written at 0, here at 2
            assert ctrl.last_terms.gamma[1].any()
        if split:
            assert np.isnan(known).all(), k
            assert not ctrl.last_terms.gamma[1].any(), k
