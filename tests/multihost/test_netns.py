"""A run across Linux network namespaces: three "hosts", each with its own network stack and zenoh router.

The test makes a LAN namespace holding a bridge and three host namespaces joined to it by veth pairs
(10.77.0.1-3/24, addresses it assigns), writes a deployment file (control: world, monitor, operators;
a and b: agent shards), and starts ``pinswarm up --deploy FILE --host NAME`` inside each with
``ip netns exec``. Checked: the run equals ``pinswarm simulate`` bit for bit; every process of host b
killed mid-run gives a completed run with the failover logged and no process left in any namespace.
Everything it made is removed at the end, also on failure; no traffic leaves its namespaces.

Needs root (``ip netns``): skipped with a message elsewhere, a failure in CI (``CI=true``).
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pinswarm.record import load_run
from pinswarm.scenario import load_scenario
from tests.distributed.helpers import assert_same_record

PINSWARM = str(Path(sys.executable).with_name("pinswarm"))
HOSTS = {"control": 1, "a": 2, "b": 3}  # host -> last octet in 10.77.0.0/24


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30, check=check)


def _netns_allowed() -> str | None:
    """None if this process may create network namespaces, else why not."""
    probe = f"psprobe{os.getpid()}"
    try:
        r = _ip("netns", "add", probe, check=False)
    except (FileNotFoundError, subprocess.TimeoutExpired) as exc:
        return f"`ip` unusable: {exc}"
    if r.returncode != 0:
        return f"`ip netns add` not permitted: {r.stderr.strip()}"
    _ip("netns", "del", probe, check=False)
    return None


def _ns_pids(ns: str) -> list[int]:
    r = _ip("netns", "pids", ns, check=False)
    return [int(p) for p in r.stdout.split()] if r.returncode == 0 else []


def _kill_ns(ns: str) -> None:
    for pid in _ns_pids(ns):
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)


@pytest.fixture
def lan():
    """The namespaces and veths (names unique to this test process); torn down whatever happens."""
    why = _netns_allowed()
    if why is not None:
        if os.environ.get("CI") == "true":
            pytest.fail(f"network namespaces are required in CI: {why}")
        pytest.skip(f"network-namespace tests need root (ip netns): {why}")
    tag = f"{os.getpid() % 100000}"
    names = {h: f"ps{tag}{h[0]}" for h in HOSTS}
    lan_ns = f"ps{tag}lan"
    made: list[str] = []
    try:
        _ip("netns", "add", lan_ns)
        made.append(lan_ns)
        _ip("-n", lan_ns, "link", "add", "br0", "type", "bridge")
        _ip("-n", lan_ns, "link", "set", "br0", "up")
        for h, octet in HOSTS.items():
            ns = names[h]
            _ip("netns", "add", ns)
            made.append(ns)
            _ip("link", "add", "eth0", "netns", ns, "type", "veth", "peer", "name", f"v{h}", "netns", lan_ns)
            _ip("-n", lan_ns, "link", "set", f"v{h}", "master", "br0", "up")
            _ip("-n", ns, "addr", "add", f"10.77.0.{octet}/24", "dev", "eth0")
            _ip("-n", ns, "link", "set", "eth0", "up")
            _ip("-n", ns, "link", "set", "lo", "up")
        yield names
    finally:
        for ns in made:
            _kill_ns(ns)
        for ns in made:  # deleting a namespace removes its veth ends (and their peers)
            _ip("netns", "del", ns, check=False)


def _deployment(path: Path, run_id: str, start_timeout: float = 240) -> Path:
    path.write_text(
        f'run_id = "{run_id}"\nagents_per_process = 3\nstart_timeout = {start_timeout}\n'
        '[hosts.control]\nrouter = "tcp/10.77.0.1:7447"\nservices = ["world", "monitor", "operators"]\n'
        '[hosts.a]\nrouter = "tcp/10.77.0.2:7447"\nshards = 2\n'
        '[hosts.b]\nrouter = "tcp/10.77.0.3:7447"\nshard_ranges = ["2-3"]\n'
    )
    return path


def _start(ns: str, host: str, deploy: Path, out: Path, *extra: str) -> subprocess.Popen:
    argv = ["ip", "netns", "exec", ns, PINSWARM, "up", "paper-navigation", *extra]
    argv += ["--deploy", str(deploy), "--host", host, "--out", str(out)]
    log = open(out.parent / f"{host}.log", "wb")  # noqa: SIM115 - closed after the process ends
    return subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)


def _finish(procs: dict[str, subprocess.Popen], timeout: float) -> dict[str, int]:
    deadline = time.monotonic() + timeout
    codes = {}
    for h, p in procs.items():
        try:
            codes[h] = p.wait(timeout=max(1.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            codes[h] = p.wait(timeout=10)
    return codes


def _logs(tmp: Path) -> str:
    return "\n".join(f"--- {p.name}\n{p.read_text()[-3000:]}" for p in sorted(tmp.glob("*.log")))


def test_run_across_namespaces_equals_simulate(lan, tmp_path):
    deploy = _deployment(tmp_path / "deploy.toml", f"ns-{os.getpid()}")
    args = ["--duration", "4"]
    procs = {h: _start(lan[h], h, deploy, tmp_path / f"out-{h}", *args) for h in ("a", "b", "control")}
    codes = _finish(procs, timeout=420)
    assert codes == {"a": 0, "b": 0, "control": 0}, _logs(tmp_path)
    sim = tmp_path / "sim"
    subprocess.run(
        [PINSWARM, "simulate", "paper-navigation", *args, "--out", str(sim)], check=True, timeout=300
    )
    assert_same_record(sim, tmp_path / "out-control")
    assert "ticks over 3 hosts" in (tmp_path / "control.log").read_text()
    assert all(not _ns_pids(ns) for ns in lan.values()), "processes left in a namespace"


def test_whole_host_killed_mid_run_fails_over(lan, tmp_path):
    deploy = _deployment(tmp_path / "deploy.toml", f"nsk-{os.getpid()}")
    args = ["--duration", "30", "--tick-timeout", "5"]
    procs = {h: _start(lan[h], h, deploy, tmp_path / f"out-{h}", *args) for h in ("a", "b", "control")}
    world_log = tmp_path / "out-control" / ".pinswarm" / "world.log"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and "world: running" not in (
        world_log.read_text() if world_log.exists() else ""
    ):
        assert procs["control"].poll() is None, _logs(tmp_path)
        time.sleep(0.5)
    assert "world: running" in world_log.read_text(), _logs(tmp_path)
    time.sleep(2)
    killed = _ns_pids(lan["b"])
    assert killed, "host b has no processes to kill"
    _kill_ns(lan["b"])  # the whole host: its launcher, router and agent shards
    codes = _finish(procs, timeout=600)
    assert codes["control"] == 0 and codes["a"] == 0, _logs(tmp_path)
    arrays, doc = load_run(tmp_path / "out-control")
    assert len(arrays["t"]) == load_scenario("paper-navigation", overrides={"world.duration": 30}).n_ticks
    died = {e["service"] for e in doc["runtime"]["process_events"] if e["kind"] == "process_died"}
    assert died == {"agent-2", "agent-3"}, doc["runtime"]
    failed = {e["agent"] for e in doc["events"] if e["kind"] == "fault"}
    assert failed == {6, 7, 8, 9}  # host b's agents (shards 2, 3 of K = 3), failed over by the world
    assert "failed over: agent-2 (host b" in (tmp_path / "control.log").read_text()
    assert all(not _ns_pids(ns) for ns in lan.values()), "orphans left in a namespace"


def test_missing_host_is_a_clear_error_after_a_bounded_wait(lan, tmp_path):
    deploy = _deployment(tmp_path / "deploy.toml", f"nsm-{os.getpid()}", start_timeout=25)
    procs = {h: _start(lan[h], h, deploy, tmp_path / f"out-{h}", "--duration", "4") for h in ("a", "control")}
    started = time.monotonic()
    codes = _finish(procs, timeout=200)  # host b never starts
    assert codes["control"] == 1, _logs(tmp_path)
    log = (tmp_path / "control.log").read_text()
    assert "host b (tcp/10.77.0.3:7447): agent-2, agent-3 not up after 25 s" in log, log
    assert "host a" not in log.split("pinswarm up: host control:")[-1]
    assert time.monotonic() - started < 200
    assert all(not _ns_pids(ns) for ns in lan.values()), "processes left in a namespace"
