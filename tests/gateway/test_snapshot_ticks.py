"""Every field of the gateway's state and metrics is of one tick T, and claimed waypoints advance by the
core's ``WaypointFollower`` rule (hand-made protocol messages, no services)."""

from __future__ import annotations

import numpy as np
import pytest

from pinswarm.components.messages import Command, WorldState
from pinswarm.gateway.snapshot import ClaimView, MissionSnapshot
from pinswarm.protocol import encode
from pinswarm.protocol import messages as pm

from .test_units import RUN, SC, K, assign_msg, ref_msg, state_msg


def close_pair_state(k: int) -> bytes:
    """Agents 0 and 1 0.2 m apart (the other states keep them 0.9 m apart)."""
    q = np.array([[1, 1], [1.2, 1], [1, 1.9], [1.9, 1.9]], float)
    s = WorldState(k, q, np.zeros((4, 2)), np.zeros(4, bool), np.array([[0, 1], [0, 2], [2, 3]], np.int64))
    return encode("state", RUN, k, pm.state_body(s))


def cmd_msg(k: int, u_pin) -> bytes:
    cmd = Command(k, np.array([0, 1]), np.array([[0.0, 0.0], u_pin]), *(np.zeros((2, 2)),) * 3)
    return encode("cmd", RUN, k, pm.cmd_body(0, cmd))


def consistent_up_to(snap: MissionSnapshot, k: int) -> None:
    snap.ingest(f"{K}/monitor/assign", assign_msg(k))
    for op in (0, 1):
        snap.ingest(f"{K}/operator/{op}/ref", ref_msg(op, k))


def test_state_and_metrics_are_of_one_tick():
    snap = MissionSnapshot(RUN, SC, agents_per_process=2)  # the pin (agent 1) is in shard 0
    for k in (0, 1):
        snap.ingest(f"{K}/world/state", state_msg(k))
        consistent_up_to(snap, k)
    snap.ingest(f"{K}/agents/0/cmd", cmd_msg(1, [0.0, 1.0]))
    # Tick 2 arrives ahead of its assignment and references: its state, its pin command, and a claim
    # the gateway made while it was the latest tick seen.
    snap.ingest(f"{K}/world/state", close_pair_state(2))
    snap.ingest(f"{K}/agents/0/cmd", cmd_msg(2, [3.0, 4.0]))
    claims = {0: ClaimView("alice", 0, snap.last_state, waypoints=[(5.0, 8.0)], reference=(5.0, 8.0))}
    st, m = snap.state("running", False, claims), snap.metrics()
    assert st.tick == m.tick == 1
    assert st.groups[0].claimed_by is None and st.groups[0].path == []  # no plan event was sent
    assert m.pin_effort == pytest.approx(1.0)  # the command of tick 1, not of tick 2
    assert m.safety.min_separation == pytest.approx(0.9) and m.safety.min_separation_tick == 0
    consistent_up_to(snap, 2)
    st, m = snap.state("running", False, claims), snap.metrics()
    assert st.tick == m.tick == 2
    assert st.groups[0].claimed_by == "alice" and st.groups[0].path == [[5.0, 8.0]]
    assert m.pin_effort == pytest.approx(5.0)
    assert m.safety.min_separation == pytest.approx(0.2) and m.safety.min_separation_tick == 2


def test_a_claims_route_is_shown_as_noted_at_each_tick():
    c = ClaimView("alice", 0, 10, waypoints=[(0.0, 0.0), (1.0, 0.0)], reference=(0.0, 0.0))
    c.index, c.reference = 1, (1.0, 0.0)
    c.note(14)
    assert c.at(9) is None
    assert c.at(10) == c.at(13) == (((0.0, 0.0), (1.0, 0.0)), 0, (0.0, 0.0))
    assert c.at(14) == (((0.0, 0.0), (1.0, 0.0)), 1, (1.0, 0.0))


def test_claimed_waypoints_advance_past_a_waypoint_the_group_was_pushed_beyond():
    """A tracked point 1 m past waypoint 0 and 0.8 m short of waypoint 1 (neither within the 0.5 m
    radius) is served waypoint 1, not steered back to waypoint 0 (the gateway's own rule advanced only
    within the acceptance radius)."""
    wps = [(0.0, 0.0), (1.8, 0.0), (3.6, 0.0), (5.4, 0.0)]
    c = ClaimView("alice", 0, 0, waypoints=wps, reference=wps[0])
    assert c.advance((1.0, 0.0), default_radius=0.5)
    assert c.index == 1 and c.reference == wps[1]
    assert not c.advance((1.0, 0.0), default_radius=0.5)  # nothing changed
    c2 = ClaimView("alice", 0, 0, waypoints=wps, reference=wps[0], acceptance_radius=0.5)
    assert c2.advance((3.0, 0.3), default_radius=10.0)  # its own radius, not the default
    assert c2.index == 2
    assert not ClaimView("bob", 0, 0, reference=(1.0, 1.0)).advance((1.0, 1.0), 0.5)  # no waypoints
