"""The router of a run admits only its services, each within its ACL, and services obey only valid control.

Real routers and real service processes on loopback (issue 14, "the router is a back door")."""

import math
import time

import msgpack
import pytest

from pinswarm.protocol import encode
from pinswarm.record import load_run
from pinswarm.scenario import load_scenario
from pinswarm.services.credentials import ZenohCredentials, run_principals
from pinswarm.services.launcher import Launcher

from .helpers import (
    assert_same_record,
    cli,
    kill_leftovers,
    launched,
    session_as,
    up_and_kill,
    wait_world_running,
)

FORGED_TICK = 777_777  # envelopes of messages the router must refuse
BAD_TICK = 555_555  # envelopes of messages the router passes and the services must drop


def test_routers_refuse_sessions_without_valid_credentials(tmp_path):
    sc = load_scenario("paper-navigation")
    creds = ZenohCredentials(run_principals(sc.operators, 10), run="auth-test")
    launcher = Launcher(sc, tmp_path / "run", run_id="auth-test", topology="two-hosts", credentials=creds)
    try:
        launcher.start_routers()
        for which in (0, 1):
            ep = launcher.endpoint(which)
            for user, password in ((None, None), ("world", "wrong"), ("eve", "anything")):
                with pytest.raises(Exception, match="connect"):
                    session_as(ep, user, password)
            session_as(ep, "world", creds.passwords["world"]).close()
        files = sorted(creds.folder.iterdir())
        assert files and all((f.stat().st_mode & 0o777) == 0o600 for f in files)
        assert (creds.folder.stat().st_mode & 0o777) == 0o700
        argv = " ".join(" ".join(c.proc.args) for c in launcher.routers)
        assert not any(pw in argv for pw in creds.passwords.values())
    finally:
        launcher.shutdown()
        creds.remove()


def _control(run: str, tick: int, command: str, args: dict) -> bytes:
    return encode("control", run, tick, {"command": command, "args": args})


def test_forged_writes_are_refused_by_the_router_and_bad_controls_dropped_by_the_services(tmp_path):
    run = "acl-test"
    root = f"pinswarm/{run}"
    sc = load_scenario("paper-navigation", overrides={"world.duration": 8.0})
    ref = tmp_path / "sim"
    proc = cli("simulate", "paper-navigation", "--out", str(ref), "--quiet", "--duration", "8")
    assert proc.returncode == 0, proc.stderr
    obstacle = [float(c) for c in sc.obstacles.circles[0].center]
    nan = math.nan
    goal = [float(sc.goal[0]), float(sc.goal[1])]
    bad = {  # target -> (command, args) that a service must drop: each would change the run if obeyed
        "monitor": [
            ("goal", {"group": None, "goal": [nan, 1.0], "at": 0}),
            ("goal", {"group": None, "goal": [1e9, 0.0], "at": 0}),
            ("goal", {"group": None, "goal": obstacle, "at": 0}),
            ("goal", {"group": None, "goal": [True, 1.0], "at": 0}),
            ("goal", {"group": True, "goal": goal, "at": 0}),
            ("goal", {"group": None, "goal": goal, "at": -5}),
            ("merge", {"groups": [0, 0], "at": 0}),
            ("teleport", {}),
        ],
        "world": [
            ("step", {"ticks": True}),
            ("pace", {"factor": nan}),
            ("pace", {"factor": -1.0}),
            ("explode", {}),
        ],
        "operator-0": [
            ("reference", {"q_ref": [nan, 0.0]}),
            ("reference", {"q_ref": [1e9, 0.0]}),
            ("reference", {"q_ref": {"x": True}}),
            ("claim", {"claimant": "x" * 1000}),
        ],
    }
    forged = [  # well-formed messages an agent shard is not allowed to write
        (f"{root}/control/world", _control(run, FORGED_TICK, "stop", {})),
        (f"{root}/control/monitor", _control(run, FORGED_TICK, "goal", {"group": None, "goal": obstacle})),
        (f"{root}/agents/1/cmd", encode("cmd", run, FORGED_TICK, {"shard": 1})),
        (f"{root}/monitor/assign", encode("assign", run, FORGED_TICK, {})),
        (f"{root}/world/state", encode("state", run, FORGED_TICK, {})),
        (f"{root}/**", encode("control", run, FORGED_TICK, {"command": "stop", "args": {}})),
    ]
    seen: dict[int, int] = {}

    def observe(sample):
        try:
            tick = msgpack.unpackb(bytes(sample.payload), raw=False, strict_map_key=False).get("tick")
        except Exception:
            return
        if tick in (FORGED_TICK, BAD_TICK):
            seen[tick] = seen.get(tick, 0) + 1

    out = tmp_path / "up"
    with launched(sc, out, run, pace_factor=1.0) as launcher:
        pw = launcher.credentials.passwords
        ep = launcher.endpoint(0)
        observer = session_as(ep, "recorder", pw["recorder"])
        sub = observer.declare_subscriber(f"{root}/**", observe)
        wait_world_running(out)
        agent = session_as(ep, "agent-0", pw["agent-0"])
        for key, payload in forged:
            agent.put(key, payload)
        token = agent.liveliness().declare_token(f"{root}/alive/world")  # not its token to declare
        gateway = session_as(ep, "gateway", pw["gateway"])
        for target, commands in bad.items():
            for command, args in commands:
                gateway.put(f"{root}/control/{target}", _control(run, BAD_TICK, command, args))
        time.sleep(1.0)
        token.undeclare()
        code, died = launcher.supervise(timeout=120)
        for s in (agent, gateway):
            s.close()
        sub.undeclare()
        observer.close()
    assert code == 0 and died == []
    assert seen.get(FORGED_TICK, 0) == 0, "the router passed a write outside the agent's ACL"
    assert seen.get(BAD_TICK, 0) == sum(len(c) for c in bad.values())  # the router passed the gateway's
    assert_same_record(out, ref)  # nothing forged or invalid took effect
    _, doc = load_run(out)
    drops = doc["runtime"]["dropped_messages"]
    for target, commands in bad.items():
        assert drops[target] == len(commands), (target, drops)
    assert not [e for e in doc["events"] if e["kind"] == "goal"]


def test_a_router_death_is_reported_as_the_router_dying_not_as_every_agent_dying(tmp_path):
    out = tmp_path / "up"
    code, stderr, pids = up_and_kill(out, "router-0", "--pace", "realtime")
    assert code == 1
    assert "the zenoh router died (router-0)" in stderr, stderr[-2000:]
    arrays, doc = load_run(out)
    assert doc["runtime"]["router_lost"] is True
    assert 0 < len(arrays["t"]) < doc["runtime"]["requested_ticks"]
    assert [e for e in doc["runtime"]["process_events"] if e["kind"] == "process_died"] == []
    assert kill_leftovers(pids.values()) == []
