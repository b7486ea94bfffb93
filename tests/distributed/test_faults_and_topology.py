"""Real processes over a real router on loopback: garbage on the wire, a killed agent, two linked routers."""

import json
import os
import signal
import time

import msgpack
import numpy as np

from pinswarm.engine import Engine
from pinswarm.protocol import encode
from pinswarm.record import load_run
from pinswarm.scenario import load_scenario

from .helpers import (
    assert_same_record,
    cli,
    free_port,
    kill_leftovers,
    launched,
    manifest,
    session_as,
    start_up,
    up_and_kill,
    wait_world_running,
)

SHORT = ("--duration", "8")


def _simulate(tmp_path, *extra):
    out = tmp_path / "sim"
    proc = cli("simulate", "paper-navigation", "--out", str(out), "--quiet", *SHORT, *extra)
    assert proc.returncode == 0, proc.stderr
    return out


def _garbage(run: str) -> list[tuple[str, bytes]]:
    root = f"pinswarm/{run}"
    return [
        (f"{root}/world/state", b"\x00\xffnot msgpack at all"),
        (
            f"{root}/world/state",
            msgpack.packb({"v": 1, "kind": "state", "run": run, "tick": 3, "body": {"q": 1}}),
        ),
        (f"{root}/monitor/assign", msgpack.packb([1, 2, 3])),
        (
            f"{root}/operator/0/ref",
            encode("ref", run, 5, {"operator": 99, "observed": 0, "ref": None, "events": []}),
        ),
        (f"{root}/agents/0/cmd", encode("cmd", "someone-else", 4, {"shard": 0})),
        (f"{root}/world/tick", encode("tick", run, 2, {"state": {"q": 1}, "refs": [], "tables": []})),
        (f"{root}/agents/2/cmd", encode("cmd", run, 2, {"shard": 2, "tables": {"shard": 3}})),
        (f"{root}/agents/1/cmd", encode("state", run, 1, {})),
        (f"{root}/control/world", encode("control", run, 0, {"command": 7})),
    ]


def test_garbage_on_the_run_keys_is_dropped_counted_and_changes_nothing(tmp_path):
    """Garbage from a peer the router lets write everywhere (a linked router's credentials)."""
    ref = _simulate(tmp_path)
    out = tmp_path / "up"
    sc = load_scenario("paper-navigation", overrides={"world.duration": 8.0})
    with launched(sc, out, "garbage-test") as launcher:
        session = session_as(launcher.endpoint(0), "router", launcher.credentials.passwords["router"])
        sent = 0
        deadline = time.monotonic() + 120
        while launcher.running and time.monotonic() < deadline and sent < 20000:
            for key, payload in _garbage("garbage-test"):
                session.put(key, payload)
                sent += 1
            time.sleep(0.1)
        session.close()
        code, died = launcher.supervise(timeout=300)
    assert code == 0 and died == []
    assert sent > 0
    assert_same_record(out, ref)
    _, doc = load_run(out)
    drops = doc["runtime"]["dropped_messages"]
    assert sum(drops.values()) > 0, drops
    assert drops["world"] > 0 and drops["monitor"] > 0


def test_killed_agent_process_becomes_a_failed_agent_and_its_group_gets_a_new_pin(tmp_path):
    sc = load_scenario("paper-navigation", overrides={"world.duration": 10.0})
    pin = Engine(sc).assignment.groups[0].pin
    out = tmp_path / "up"
    proc = start_up(  # one agent per process: the kill fails the pin alone
        "paper-navigation", "--out", str(out), "--port", str(free_port()), "--duration", "10",
        "--agents-per-process", "1",
    )  # fmt: skip
    pids = {}
    try:
        pids = manifest(out)["pids"]
        # Let the run get going, then kill the pin's process without warning.
        wait_world_running(out)
        time.sleep(2.0)
        os.kill(pids[f"agent-{pin}"], signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stderr[-3000:]
    assert f"agent-{pin}" in stderr
    arrays, doc = load_run(out)
    assert len(arrays["t"]) == sc.n_ticks
    died = [e for e in doc["runtime"]["process_events"] if e["kind"] == "process_died"]
    assert [e["service"] for e in died] == [f"agent-{pin}"]
    k = died[0]["tick"]
    assert 0 < k < sc.n_ticks
    assert (arrays["group"][k:, pin] == -1).all()
    failover = [e for e in doc["events"] if e["kind"] == "pin_change" and e.get("reason") == "fault"]
    assert failover and failover[0]["old"] == pin and failover[0]["tick"] <= k + 3
    new = failover[0]["new"]
    assert arrays["pin"][failover[0]["tick"], new]
    assert np.all(arrays["u"][k:, pin] == 0)
    assert kill_leftovers(pids.values()) == []


def test_two_linked_routers_give_the_single_router_result(tmp_path):
    ref = _simulate(tmp_path)
    out = tmp_path / "up2"
    proc = cli(
        "up",
        "paper-navigation",
        "--out",
        str(out),
        "--topology",
        "two-hosts",
        "--port",
        str(free_port()),
        *SHORT,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    m = json.loads((out / ".pinswarm" / "processes.json").read_text())
    assert len(m["endpoints"]) == 2 and "router-1" in m["pids"]
    assert_same_record(out, ref)
    assert kill_leftovers(m["pids"].values()) == []


def test_sigterm_saves_the_record_so_far_and_ends_every_process(tmp_path):
    out = tmp_path / "up"
    proc = start_up("paper-navigation", "--out", str(out), "--port", str(free_port()))
    pids = {}
    try:
        pids = manifest(out)["pids"]
        wait_world_running(out)
        time.sleep(2.0)
        proc.send_signal(signal.SIGTERM)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 128 + signal.SIGTERM, stderr  # interrupted: neither done (0) nor failed (1)
    assert "interrupted by SIGTERM" in stderr
    arrays, doc = load_run(out)
    assert 0 < len(arrays["t"]) < doc["runtime"]["requested_ticks"]
    assert doc["runtime"]["completed_ticks"] >= len(arrays["t"])
    assert kill_leftovers(pids.values()) == []


def test_a_dead_monitor_is_reported_by_name_and_the_record_is_kept(tmp_path):
    out = tmp_path / "up"
    code, stderr, pids = up_and_kill(out, "monitor")
    assert code == 1
    assert "monitor" in stderr
    arrays, _ = load_run(out)
    assert len(arrays["t"]) > 0
    assert kill_leftovers(pids.values()) == []
