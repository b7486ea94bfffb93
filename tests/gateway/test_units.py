"""Pure parts of the gateway: snapshot (messages -> state), tokens, goal validation, pace, SSE format."""

from __future__ import annotations

import asyncio
import json

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from pinswarm.components.messages import Assignment, Command, GroupInfo, Reference, WorldState
from pinswarm.gateway.auth import ENV_ADMIN, ENV_OPERATORS, TokenError, TokenStore
from pinswarm.gateway.missions import ApiError, build_scenario, check_point
from pinswarm.gateway.models import MissionCreate, parse_pace
from pinswarm.gateway.snapshot import ClaimView, MissionSnapshot
from pinswarm.gateway.sse import format_event, state_events
from pinswarm.protocol import encode
from pinswarm.protocol import messages as pm
from pinswarm.scenario import load_scenario, parse_scenario

RUN = "unit"
SC = parse_scenario(
    {
        "agents": {"count": 4, "positions": [[1, 1], [1.9, 1], [1, 1.9], [1.9, 1.9]]},
        "world": {"bounds": {"xmin": 0, "xmax": 10, "ymin": 0, "ymax": 10}, "duration": 1},
        "goal": {"position": [8, 8]},
        "control": {"operators": 2},
        "obstacles": {"circle": [{"center": [5, 5], "radius": 1}]},
    }
)
K = f"pinswarm/{RUN}"


def state_msg(k: int) -> bytes:
    q = np.array([[1, 1], [1.9, 1], [1, 1.9], [1.9, 1.9]], float) + 0.01 * k
    s = WorldState(
        k, q, np.zeros((4, 2)), np.zeros(4, bool), np.array([[0, 1], [0, 2], [1, 3], [2, 3]], np.int64)
    )
    return encode("state", RUN, k, pm.state_body(s))


def assign_msg(k: int, goal=(8.0, 8.0), events=()) -> bytes:
    g = GroupInfo(0, (0, 1, 2, 3), 1, False, 0, goal)
    a = Assignment(
        k,
        np.zeros(4, np.int64),
        np.array([0, 1, 0, 0], bool),
        np.zeros(4, bool),
        np.zeros((0, 2), np.int64),
        (g,),
    )
    observed = k - 1
    metric = np.array([0.1, 0.3, np.nan, 0.2]) if observed >= 0 else None
    stranded = np.zeros(4, bool) if observed >= 0 else None
    return encode("assign", RUN, k, pm.assign_body(a, observed, metric, stranded, list(events)))


def ref_msg(op: int, k: int, events=()) -> bytes:
    ref = Reference(k, op, 0, (3.0, 3.0), (0.0, 0.0), 1, "ok") if op == 0 else None
    return encode("ref", RUN, k, pm.ref_body(op, k - 1, ref, list(events)))


def test_snapshot_shows_only_consistent_ticks_and_orders_events():
    snap = MissionSnapshot(RUN, SC, agents_per_process=2)
    assert snap.tick is None and snap.state("starting", False) is None
    plan = {"tick": 0, "kind": "plan", "operator": 0, "group": 0, "waypoints": [[1.4, 1.4], [3, 3], [8, 8]]}
    snap.ingest(f"{K}/world/state", state_msg(0))
    snap.ingest(f"{K}/operator/0/ref", ref_msg(0, 0, [plan]))  # before the assignment it follows
    snap.ingest(
        f"{K}/monitor/assign", assign_msg(0, events=[{"tick": 0, "kind": "group_created", "group": 0}])
    )
    assert snap.tick is None  # operator 1 has not spoken for tick 0
    snap.ingest(f"{K}/operator/1/ref", ref_msg(1, 0))
    assert snap.tick == 0
    assert [(e.kind, e.source) for e in snap.events] == [("group_created", "monitor"), ("plan", "operator-0")]
    for k in (1, 2):
        snap.ingest(f"{K}/world/state", state_msg(k), now=k * 0.02)
    snap.ingest(f"{K}/monitor/assign", assign_msg(1))
    assert snap.tick == 0  # state 1 is in, its references are not
    snap.ingest(f"{K}/operator/0/ref", ref_msg(0, 1))
    snap.ingest(f"{K}/operator/1/ref", ref_msg(1, 1))
    st = snap.state("running", False)
    assert st.tick == 1 and st.time == pytest.approx(0.02)
    g = st.groups[0]
    assert (
        g.path == [[1.4, 1.4], [3.0, 3.0], [8.0, 8.0]] and g.waypoint == [3.0, 3.0] and g.waypoint_index == 1
    )
    assert [a.pin for a in st.agents] == [False, True, False, False]
    assert st.agents[0].q == pytest.approx([1.01, 1.01])
    # A claim replaces the path by the claimant's waypoints.
    claims = {0: ClaimView("alice", 0, 1, waypoints=[(5.0, 8.0)], reference=(5.0, 8.0))}
    assert snap.state("running", False, claims).groups[0].claimed_by == "alice"
    assert snap.state("running", False, claims).groups[0].path == [[5.0, 8.0]]


def test_snapshot_metrics_and_pin_effort():
    snap = MissionSnapshot(RUN, SC, agents_per_process=2)
    snap.ingest(f"{K}/world/state", state_msg(0))
    snap.ingest(f"{K}/monitor/assign", assign_msg(0))
    snap.ingest(f"{K}/world/state", state_msg(1))
    snap.ingest(f"{K}/monitor/assign", assign_msg(1))
    for op in (0, 1):
        snap.ingest(f"{K}/operator/{op}/ref", ref_msg(op, 0))
        snap.ingest(f"{K}/operator/{op}/ref", ref_msg(op, 1))
    cmd = Command(1, np.array([0, 1]), np.array([[0.0, 0.0], [3.0, 4.0]]), *(np.zeros((2, 2)),) * 3)
    snap.ingest(f"{K}/agents/0/cmd", encode("cmd", RUN, 1, pm.cmd_body(0, cmd)))  # shard 0 holds the pin
    snap.ingest(f"{K}/agents/1/cmd", b"not decoded: no pin in shard 1")
    m = snap.metrics()
    assert m.group_count == 1 and m.pin_effort == pytest.approx(5.0)
    assert m.connectivity.max == pytest.approx(0.3) and m.connectivity.mean == pytest.approx(0.2)
    centroid = np.array([1.46, 1.46])
    assert m.tracking_error == pytest.approx(float(np.hypot(*(centroid - 3.0))))
    assert m.dropped_messages == 0


@pytest.mark.parametrize(
    ("key", "payload", "reason"),
    [
        (f"{K}/world/state", b"\xc1garbage", "payload"),
        (f"{K}/world/state", encode("state", "other-run", 0, {}), "envelope.run"),
        (f"{K}/monitor/assign", encode("assign", RUN, 0, {"assignment": 3}), "assign.assignment"),
        (f"{K}/operator/0/ref", ref_msg(1, 0), "ref.operator"),
        (f"{K}/operator/7/ref", encode("ref", RUN, 0, {"operator": 7}), "ref.operator"),
        ("pinswarm/other/world/state", state_msg(0), "foreign key"),
    ],
)
def test_malformed_messages_are_dropped_and_counted(key, payload, reason):
    snap = MissionSnapshot(RUN, SC)
    snap.ingest(key, payload)
    assert snap.dropped == 1 and reason in snap.drops
    assert snap.tick is None


def test_tokens(tmp_path):
    f = tmp_path / "t.json"
    f.write_text(json.dumps({"admin": "a" * 10, "operators": {"alice": "b" * 10}}))
    s = TokenStore.from_sources(f, env={})
    assert s.identify("a" * 10).is_admin and s.identify("b" * 10).name == "alice"
    assert s.identify("c" * 10) is None and s.identify("") is None and not s.generated
    t = tmp_path / "t.toml"
    t.write_text('admin = "adminadmin"\n[operators]\nbob = "bobbobbob"\n')
    s = TokenStore.from_sources(t, env={ENV_OPERATORS: "carol=carolcarol"})
    assert {s.identify("bobbobbob").name, s.identify("carolcarol").name} == {"bob", "carol"}
    s = TokenStore.from_sources(None, env={ENV_ADMIN: "envadmin1"})
    assert s.identify("envadmin1").is_admin and not s.generated
    g = TokenStore.from_sources(None, env={})
    assert g.generated and len(g.admin) >= 24 and g.identify(g.admin).is_admin
    for bad in ({"admin": "short"}, {"operators": {"admin": "x" * 10}}, {"colour": 1}, [1]):
        f.write_text(json.dumps(bad))
        with pytest.raises(TokenError):
            TokenStore.from_sources(f, env={})
    with pytest.raises(TokenError):
        TokenStore.from_sources(None, env={ENV_OPERATORS: "nobody"})
    with pytest.raises(TokenError):
        TokenStore.from_sources(None, env={ENV_ADMIN: "same-token", ENV_OPERATORS: "x=same-token"})
    with pytest.raises(TokenError):
        TokenStore.from_sources(tmp_path / "missing.json", env={})


def test_goal_validation():
    sc = load_scenario("paper-navigation")
    check_point(sc, 5, 12)
    for x, y, words in [
        (50, 7, "outside"),
        (11, 7, "inside an obstacle"),
        (11, 9.5, "r' = 0.78"),
        (-1, 0, "outside"),
    ]:
        with pytest.raises(ApiError) as exc:
            check_point(sc, x, y)
        assert exc.value.status == 422 and words in exc.value.detail


def test_parse_pace():
    assert parse_pace("fast") is None and parse_pace("realtime") == 1.0 and parse_pace("realtime:2.5") == 2.5
    for bad in ("realtime:0", "realtime:", "slow", "realtime:-1"):
        with pytest.raises(ValueError):
            parse_pace(bad)


def test_sse_format_and_stream_ends():
    assert format_event("state", '{"a":1}', "7") == 'event: state\nid: 7\ndata: {"a":1}\n\n'
    states = iter([(1, "{}"), (1, "{}"), (2, "{}")])
    live = iter([True, True, False])

    async def collect():
        gen = state_events(lambda: next(states), lambda: next(live), lambda: "finished", 50.0, None)
        return [chunk async for chunk in gen]

    chunks = asyncio.run(collect())
    assert chunks[0].startswith("retry:") and sum(c.startswith("event: state") for c in chunks) == 2
    assert chunks[-1].startswith("event: end") and '"finished"' in chunks[-1]


_json = st.recursive(
    st.none() | st.booleans() | st.integers(-5, 50) | st.floats(-100, 100) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=20,
)
_keys = st.sampled_from(["agents", "world", "goal", "control", "obstacles", "params", "seed", "agents.count"])


@given(
    scenario=st.dictionaries(_keys, _json, max_size=6),
    overrides=st.dictionaries(
        st.sampled_from(["world.duration", "agents", "seed", "params.r", "x.y"]), _json
    ),
)
def test_any_inline_scenario_is_a_scenario_or_a_422(scenario, overrides):
    try:
        sc = build_scenario(MissionCreate(scenario=scenario, overrides=overrides))
    except ApiError as exc:
        assert exc.status == 422 and exc.detail
    else:
        assert sc.n_agents >= 1
