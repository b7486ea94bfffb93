"""Mission control end to end: real uvicorn, real router, real services on loopback."""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import httpx
import pytest

from pinswarm.client import ApiError

from .conftest import ADMIN, WAIT_SCALE, start_mission, wait_for

TICK_TIMEOUT = 10.0  # the gateway's default bound on a wait for a mission's services (GatewayConfig)


def group0(st):
    return next(g for g in st.groups if g.id == 0)


def test_create_list_show(mission, admin):
    assert mission.status in ("starting", "running")
    assert mission.n_agents == 10 and mission.operators == 3 and mission.processes == 7
    assert any(m.id == "main" for m in admin.missions())
    info = admin.mission("main")
    assert info.status == "running" and info.tick is not None
    assert info.map.bounds.xmax == 30 and len(info.map.circles) == 4
    assert Path(info.record, "mission.json").exists()


def test_state_shape(mission, admin):
    st = admin.state("main")
    assert len(st.agents) == 10 and st.time == pytest.approx(st.tick * 0.02)
    assert sum(a.pin for a in st.agents) == len(st.groups) >= 1
    g = group0(st)
    assert g.path and g.waypoint is not None and g.status in ("ok", "arrived")
    assert all(st.agents[i].group == 0 for i in g.members)
    m = admin.metrics("main")
    assert m.group_count == len(st.groups) and m.connectivity.threshold == 0.4
    assert m.tracking_error is not None and m.pin_effort is not None and m.dropped_messages == 0
    # Run-wide safety figures over the ticks seen: the safe default keeps its margins.
    sf = m.safety
    assert sf.d_safe == 0.3 and sf.min_separation is not None and sf.min_separation >= 0.3 - 1e-6
    assert sf.min_separation_tick <= m.tick and len(sf.min_separation_pair) == 2
    assert sf.min_clearance is not None and sf.obstacle_penetrations == 0


def test_sse_stream_advances(gateway, mission, admin):
    with httpx.stream(
        "GET", f"{gateway.url}/api/v1/missions/main/stream", params={"rate": 10, "limit": 2}
    ) as r:
        assert r.status_code == 200 and r.headers["content-type"].startswith("text/event-stream")
    t0 = time.monotonic()
    ticks = [st.tick for st in admin.stream("main", rate=10, limit=8)]
    elapsed = time.monotonic() - t0
    assert len(ticks) == 8 and all(b > a for a, b in zip(ticks, ticks[1:], strict=False))
    # 8 states at 10/s: 0.8 s on a quiet machine. The bound is generous (a starved machine also slows the
    # real-time mission that makes the states) but still refuses a stream paced at 1/rate seconds or
    # slower (8 x 10 s).
    assert elapsed < 3.0 * WAIT_SCALE


def test_goal_takes_effect_at_the_promised_tick(mission, admin):
    before = admin.state("main")
    old_goal, old_path = group0(before).goal, group0(before).path
    target = [5.0, 12.0] if old_goal != [5.0, 12.0] else [3.0, 2.0]
    accepted = admin.set_goal("main", *target, group=0)
    at = accepted.effective_tick
    assert accepted.goal == target and at == accepted.current_tick + accepted.margin_ticks
    assert accepted.margin_ticks >= 13  # ceil(0.25 s x 50 ticks/s), more if the world runs to catch up
    samples = []

    def reached():
        st = admin.state("main")
        samples.append((st.tick, group0(st).goal, group0(st).path))
        return st.tick >= at + 2

    wait_for(reached, 15, f"tick {at}", interval=0.01)
    # The goal is in force from the promised tick; the operator's new path (references computed at k apply
    # at k+1, in both wirings) from the next one.
    for tick, goal, path in samples:
        assert goal == (target if tick >= at else old_goal), (tick, at)
        if tick > at:
            assert path[-1] == pytest.approx(target) and path != old_path, (tick, at)
        else:
            assert path == old_path, (tick, at)
    assert any(t < at for t, *_ in samples), "no sample before the effective tick"
    goals = admin.events("main", kind="goal").events
    assert any(e.tick == at and e.data == {"group": 0, "goal": target} for e in goals)
    plans = admin.events("main", kind="plan").events
    assert any(e.tick == at + 1 and e.data["group"] == 0 and e.data["goal"] == target for e in plans)


def test_swarm_goal(mission, admin):
    accepted = admin.set_goal("main", 4.0, 11.0)
    assert accepted.group is None
    wait_for(lambda: admin.state("main").tick >= accepted.effective_tick, 15, "effective tick")
    st = admin.state("main")
    assert all(g.goal == [4.0, 11.0] for g in st.groups)


def test_claim_reference_release(mission, alice, bob, admin):
    claim = alice.claim("main", 0)
    assert claim.claimant == "alice" and claim.operator == group0(admin.state("main")).operator
    assert alice.claim("main", 0).since_tick == claim.since_tick  # idempotent for the holder
    with pytest.raises(ApiError) as exc:
        bob.claim("main", 0)
    assert exc.value.status == 403
    assert [c.claimant for c in admin.claims("main").claims] == ["alice"]
    ref = alice.reference("main", 0, 6.0, 10.0)
    assert ref.reference == [6.0, 10.0]

    def external():
        g = group0(admin.state("main"))
        return g.status == "external" and g.waypoint == [6.0, 10.0] and g.claimed_by == "alice"

    wait_for(external, 10, "the RRT operator to yield to alice's reference")
    wps = [[6.0, 11.0], [7.0, 11.5]]
    assert alice.waypoints("main", 0, wps).waypoints == 2
    wait_for(lambda: group0(admin.state("main")).path == wps, 10, "claimant's waypoints as the path")
    rel = alice.release("main", 0)
    assert rel.claimant == "alice"
    assert admin.claims("main").claims == []

    def rrt_again():
        g = group0(admin.state("main"))
        return g.claimed_by is None and g.status in ("ok", "arrived")

    wait_for(rrt_again, 10, "the RRT operator to take the group back")
    kinds = [
        e.kind
        for e in admin.events("main", kind="claim").events + admin.events("main", kind="release").events
    ]
    assert "claim" in kinds and "release" in kinds


def test_pause_step_resume(mission, admin):
    assert admin.pause("main").paused

    def settled():  # the ticks in flight when the pause was sent have landed (later on a loaded machine)
        t = admin.state("main").tick
        time.sleep(0.5)
        return admin.state("main").tick == t and (t,)

    (t1,) = wait_for(settled, 10, "the world to stop at the pause")
    time.sleep(0.5)
    assert admin.state("main").tick == t1
    assert admin.mission("main").paused
    admin.step("main", 5)
    wait_for(lambda: admin.state("main").tick == t1 + 5, 10, "5 single steps")
    time.sleep(0.3)
    assert admin.state("main").tick == t1 + 5
    assert not admin.resume("main").paused
    wait_for(lambda: admin.state("main").tick > t1 + 20, 10, "the run to resume")
    with pytest.raises(ApiError) as exc:
        admin.step("main")
    assert exc.value.status == 409


@pytest.mark.parametrize(
    ("body", "status", "words"),
    [
        ({"x": 50, "y": 7}, 422, "outside the map bounds"),
        ({"x": 11, "y": 7}, 422, "inside an obstacle"),
        ({"x": 11, "y": 9.5}, 422, "r' = 0.78"),
        ({"x": "a", "y": 7}, 422, "body.x"),
        ({"x": 5}, 422, "body.y"),
        ({"x": 5, "y": 7, "z": 1}, 422, "body.z"),
        ({"x": float("nan"), "y": 7}, 422, "body"),
    ],
)
def test_invalid_goals_change_nothing(gateway, mission, admin, body, status, words):
    before = len(admin.events("main", kind="goal").events)
    goal = group0(admin.state("main")).goal
    content = json.dumps(body)  # NaN goes out as the non-standard token NaN
    r = httpx.post(
        f"{gateway.url}/api/v1/missions/main/groups/0/goal",
        content=content,
        headers={"Authorization": f"Bearer {ADMIN}", "content-type": "application/json"},
    )
    assert r.status_code == status and words in r.json()["detail"], r.text
    time.sleep(0.4)
    assert len(admin.events("main", kind="goal").events) == before
    assert group0(admin.state("main")).goal == goal


def test_not_found_and_malformed(gateway, mission, admin):
    for call, status in (
        (lambda: admin.set_goal("main", 5, 7, group=99), 404),
        (lambda: admin.state("nope"), 404),
        (lambda: admin.set_goal("nope", 5, 7), 404),
        (lambda: admin.claim("main", 42), 404),
    ):
        with pytest.raises(ApiError) as exc:
            call()
        assert exc.value.status == status
    r = httpx.post(
        f"{gateway.url}/api/v1/missions/main/goal",
        content=b"{not json",
        headers={"Authorization": f"Bearer {ADMIN}", "content-type": "application/json"},
    )
    assert r.status_code == 422 and r.json()["detail"]
    r = httpx.get(f"{gateway.url}/api/v1/missions/main/groups/x/goal")
    assert r.status_code in (404, 405)


@pytest.mark.parametrize(
    ("kw", "status", "words"),
    [
        ({"scenario": "no-such-scenario"}, 422, "unknown bundled scenario"),
        ({"scenario": "/etc/passwd"}, 422, "unknown bundled scenario"),
        ({"scenario": {"agents": {"count": 0}}}, 422, "scenario:"),
        ({"scenario": "paper-navigation", "pace": "realtime:0"}, 422, "pace"),
        ({"scenario": "paper-navigation", "overrides": {"world.dt": -1}}, 422, "world.dt"),
        ({"scenario": "showcase-60", "agents_per_process": 1}, 422, "processes"),
        ({"scenario": "paper-navigation", "id": "main"}, 409, "exists"),
    ],
)
def test_create_errors(mission, admin, kw, status, words):
    with pytest.raises(ApiError) as exc:
        admin.start_mission(**kw)
    assert exc.value.status == status and words in exc.value.detail


@pytest.mark.parametrize("mission_id", ["-x", "--help", "-"])
def test_mission_id_cannot_start_with_a_dash(gateway, mission_id):
    """Every service gets the mission id as a command-line value: a leading '-' is refused up front (the
    Python client refuses it before sending, so the request is sent raw)."""
    r = httpx.post(
        f"{gateway.url}/api/v1/missions",
        json={"scenario": "paper-navigation", "id": mission_id},
        headers={"Authorization": f"Bearer {ADMIN}"},
    )
    assert r.status_code == 422, r.text
    assert "id" in json.dumps(r.json()["detail"])
    assert httpx.get(
        f"{gateway.url}/api/v1/missions/{mission_id}", headers={"Authorization": f"Bearer {ADMIN}"}
    ).status_code in (404, 422)


INLINE = {
    "seed": 2,
    "scenario": {"name": "inline-four"},
    "agents": {"count": 4, "positions": [[1, 1], [1.9, 1], [1, 1.9], [1.9, 1.9]]},
    "world": {"bounds": {"xmin": 0, "xmax": 10, "ymin": 0, "ymax": 10}, "duration": 6},
    "goal": {"position": [8, 8]},
    "control": {"operators": 1},
}


def test_inline_mission_runs_isolated_and_finishes(gateway, mission, admin):
    main_before = admin.state("main")
    m = admin.start_mission(INLINE, pace="fast", agents_per_process=4, id="inline")
    assert m.n_agents == 4 and m.processes == 4
    wait_for(lambda: admin.mission("inline").status == "finished", 60, "the inline mission to finish")
    st = admin.state("inline")
    assert st.tick == 299 and len(st.agents) == 4 and st.status == "finished"
    main_after = admin.state("main")
    assert main_after.tick > main_before.tick and len(main_after.agents) == 10
    record = Path(admin.mission("inline").record)
    doc = json.loads((record / "run.json").read_text())
    assert doc["runtime"]["completed_ticks"] == 300
    assert json.loads((record / "mission.json").read_text())["mission"]["status"] == "finished"
    with pytest.raises(ApiError) as exc:
        admin.set_goal("inline", 5, 5)
    assert exc.value.status == 409


def test_stop_keeps_the_record(gateway, mission, admin):
    m = start_mission(
        gateway, scenario="paper-pin-selection", agents_per_process=9, duration=60, id="to-stop"
    )
    info = admin.stop_mission(m.id)
    assert info.status in ("stopping", "stopped")
    wait_for(lambda: admin.mission(m.id).status == "stopped", 15, "the mission to stop")
    assert any(x.id == m.id for x in admin.missions())
    record = Path(info.record)
    assert (record / "run.json").exists() and (record / "mission.json").exists()
    assert admin.state(m.id).status == "stopped"
    with pytest.raises(ApiError) as exc:
        admin.pause(m.id)
    assert exc.value.status == 409


def test_dead_services_answer_503(gateway, mission, admin):
    m = start_mission(gateway, scenario="paper-pin-selection", agents_per_process=9, duration=60, id="dies")
    pids = json.loads((Path(m.record) / ".pinswarm" / "processes.json").read_text())["pids"]
    os.kill(pids["monitor"], signal.SIGKILL)

    def down():
        try:
            admin.state(m.id)
        except ApiError as exc:
            return exc.status == 503
        return False

    wait_for(down, 10, "state to answer 503")
    for call in (
        lambda: admin.set_goal(m.id, 5, 1),
        lambda: admin.metrics(m.id),
        lambda: admin.claim(m.id, 0),
    ):
        t0 = time.monotonic()
        with pytest.raises(ApiError) as exc:
            call()
        assert exc.value.status == 503
        # Never a hang: answered from what the gateway knows, not after waiting out a reply that cannot
        # come (its tick_timeout, 10 s, would be the shortest such wait).
        assert time.monotonic() - t0 < TICK_TIMEOUT / 2
    wait_for(lambda: admin.mission(m.id).status == "failed", 15, "the mission to be failed")
    assert "monitor" in admin.mission(m.id).died


def test_health_and_docs(gateway, mission, admin):
    h = admin.health()
    assert h.status == "ok" and h.router_reachable
    main = next(x for x in h.missions if x.id == "main")
    assert main.ready and set(main.expected) == set(main.alive)
    assert admin.mission_health("main").ready
    assert httpx.get(gateway.url + "/docs").status_code == 200
    spec = httpx.get(gateway.url + "/openapi.json").json()
    assert "/api/v1/missions/{mission_id}/groups/{gid}/goal" in spec["paths"]
    page = httpx.get(gateway.url + "/")
    assert page.status_code == 200 and "pinswarm" in page.text
    assert httpx.get(gateway.url + "/static/app.js").status_code == 200


def test_claims_survive_a_split(gateway, mission, admin, alice):
    """alice drives group 0 along the RRT's own path; at the split she keeps the part holding the pin.

    Waits for the split itself, however long the machine takes to reach it (the mission runs as fast as
    it can): it fails only if the mission ends without one (or after a bound no real run comes near)."""
    m = start_mission(gateway, pace="fast", duration=80, id="split")
    path = group0(admin.state(m.id)).path
    alice.claim(m.id, 0)
    alice.waypoints(m.id, 0, path)

    def split_or_end():
        events = admin.events(m.id, kind="split").events
        return events or admin.mission(m.id).status not in ("starting", "running")

    wait_for(split_or_end, 100, "a split while alice holds group 0, or the mission's end", interval=0.2)
    splits = admin.events(m.id, kind="split").events
    assert splits, f"the mission ended ({admin.mission(m.id).status}) without a split"
    ev = splits[0]
    new = ev.data["new_group"]

    def both():
        st = admin.state(m.id)
        ids = {g.id for g in st.groups}
        return st if {0, new} <= ids else None

    st = wait_for(both, 10, "both groups in state")
    g0 = group0(st)
    gn = next(g for g in st.groups if g.id == new)
    assert g0.claimed_by == "alice" and g0.operator == ev.data["operator"]
    assert gn.claimed_by is None and gn.operator == ev.data["new_operator"] != g0.operator
    pin_changes = admin.events(m.id, kind="pin_change").events
    old_pin = next(e.data["old"] for e in pin_changes if e.data["group"] == 0 and e.data["reason"] == "split")
    assert old_pin in ev.data["members"]
    wait_for(
        lambda: next(g for g in admin.state(m.id).groups if g.id == new).status in ("ok", "arrived"),
        10,
        "RRT",
    )
    assert [c.group for c in admin.claims(m.id).claims] == [0]
    admin.stop_mission(m.id)


TWO_CLUSTERS = {
    "seed": 3,
    "scenario": {"name": "two-clusters"},
    "agents": {
        "count": 8,
        "positions": [[1, 1], [1.9, 1], [1, 1.9], [1.9, 1.9], [8, 1], [8.9, 1], [8, 1.9], [8.9, 1.9]],
    },
    "world": {"bounds": {"xmin": 0, "xmax": 10, "ymin": 0, "ymax": 10}, "duration": 40},
    "goal": {"position": [5, 8]},
    "control": {"operators": 2},
}


def test_merge_request_joins_two_groups(gateway, mission, admin, alice):
    m = admin.start_mission(TWO_CLUSTERS, pace="realtime", agents_per_process=8, id="merge")
    st = admin.state(m.id)
    assert sorted(g.id for g in st.groups) == [0, 1]
    for bad, status in (([0, 0], 422), ([0, 7], 404)):
        with pytest.raises(ApiError) as exc:
            admin.merge(m.id, *bad)
        assert exc.value.status == status
    with pytest.raises(ApiError) as exc:
        alice.merge(m.id, 0, 1)  # an operator must hold both groups
    assert exc.value.status == 403
    accepted = admin.merge(m.id, 1, 0)
    assert accepted.groups == [1, 0] and accepted.effective_tick > accepted.current_tick
    ev = wait_for(lambda: admin.events(m.id, kind="merge").events, 20, "the merge event", interval=0.1)[0]
    assert ev.tick == accepted.effective_tick
    assert ev.data["group"] == 0 and ev.data["merged_group"] == 1 and ev.data["reason"] == "requested"
    assert ev.data["members"] == list(range(8)) and ev.data["freed_operator"] == 1

    def one_group():
        s = admin.state(m.id)
        return s if s.tick >= ev.tick and len(s.groups) == 1 else None

    st = wait_for(one_group, 10, "one group in state")
    assert st.groups[0].id == 0 and sorted(st.groups[0].members) == list(range(8))
    assert sum(a.pin for a in st.agents) == 1
    admin.stop_mission(m.id)
