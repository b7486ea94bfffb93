"""A run across Linux network namespaces: three "hosts", each with its own network stack and zenoh router.

The test makes a LAN namespace holding a bridge and three host namespaces joined to it by veth pairs
(10.77.0.1-3/24, addresses it assigns), writes a deployment file (control: world, monitor, operators;
a and b: agent shards) with ``tls/`` endpoints and its certificates (``pinswarm deploy certs``), and
starts ``pinswarm up --deploy FILE --host NAME`` inside each with ``ip netns exec``. Checked, over mutual
TLS between the hosts: the run equals ``pinswarm simulate`` bit for bit; every process of host b killed
mid-run gives a completed run with the failover logged and no process left in any namespace; a client
without a valid certificate, a plaintext client and a plaintext peer are refused by another host's
router; an agent of shard 1 whose credentials are stolen cannot publish shard 2's commands (its router
refuses them) and the run stays identical to ``simulate``.
Everything it made is removed at the end, also on failure; no traffic leaves its namespaces.

Needs root (``ip netns``): skipped with a message elsewhere, a failure in CI (``CI=true``).
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pinswarm.record import load_run
from pinswarm.scenario import load_scenario
from pinswarm.services.certs import load_host_bundle
from pinswarm.services.netns_lab import (
    PINSWARM,
    THREE_HOSTS,
    kill_ns,
    namespace_lab,
    netns_unavailable,
    ns_pids,
    start_host,
    three_host_deployment,
)
from tests.distributed.helpers import assert_same_record
from tests.multihost.tls_helpers import foreign_identity

PROBE = str(Path(__file__).with_name("probe.py"))
ALLOWED, FORGED = 444_444, 777_777  # envelope ticks no run reaches


@pytest.fixture
def lan():
    """The namespaces and veths (names unique to this test process); torn down whatever happens."""
    why = netns_unavailable()
    if why is not None:
        if os.environ.get("CI") == "true":
            pytest.fail(f"network namespaces are required in CI: {why}")
        pytest.skip(f"network-namespace tests need root (ip netns): {why}")
    with namespace_lab(THREE_HOSTS) as names:
        yield names


def _start(ns: str, host: str, deploy: Path, out: Path, *extra: str) -> subprocess.Popen:
    return start_host(ns, host, "paper-navigation", deploy, out, *extra)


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
    deploy = three_host_deployment(tmp_path / "deploy.toml", f"ns-{os.getpid()}")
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
    assert "links between hosts: mutual TLS on tls/10.77.0.2:7447" in (tmp_path / "a.log").read_text()
    assert all(not ns_pids(ns) for ns in lan.values()), "processes left in a namespace"


def _service_argv(out: Path, service: str, timeout: float = 240) -> dict[str, str]:
    """A running service's ``--connect`` and ``--zenoh-identity``, read from /proc as a thief would."""
    manifest = out / ".pinswarm" / "processes.json"
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not manifest.exists():
        time.sleep(0.2)
    pid = json.loads(manifest.read_text())["pids"][service]
    argv = Path(f"/proc/{pid}/cmdline").read_bytes().decode().split("\0")
    return {flag: argv[argv.index(flag) + 1] for flag in ("--connect", "--zenoh-identity")}


def _probe(ns: str, *argv: str, timeout: float = 120) -> dict:
    r = subprocess.run(
        ["ip", "netns", "exec", ns, sys.executable, PROBE, *argv],
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_strangers_are_refused_and_a_stolen_agent_identity_cannot_command_another_shard(lan, tmp_path):
    deploy = three_host_deployment(tmp_path / "deploy.toml", f"nsf-{os.getpid()}")
    run_id = f"nsf-{os.getpid()}"
    args = ["--duration", "10", "--pace", "realtime"]
    procs = {h: _start(lan[h], h, deploy, tmp_path / f"out-{h}", *args) for h in ("a", "b", "control")}
    stop, ready = tmp_path / "observer.stop", tmp_path / "observer.ready"
    observer = None
    try:
        monitor = _service_argv(tmp_path / "out-control", "monitor")
        observer = subprocess.Popen(  # on the world host, with the monitor's credentials: reads only
            ["ip", "netns", "exec", lan["control"], sys.executable, PROBE, "observe"]
            + ["--connect", monitor["--connect"], "--identity", monitor["--zenoh-identity"], "--run", run_id]
            + ["--ticks", f"{ALLOWED},{FORGED}", "--ready", str(ready), "--stop", str(stop)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not ready.exists():
            assert observer.poll() is None, observer.stderr.read()
            time.sleep(0.1)
        # strangers on host b's side of the LAN, at the world host's TLS endpoint
        b = load_host_bundle(deploy.parent / "certs", "b")
        cert, key = foreign_identity(tmp_path / "impostor", "10.77.0.3")
        refusals = _probe(
            lan["b"],
            "refuse",
            *("--endpoint", "tls/10.77.0.1:7447", "--bundle", str(b.folder), "--user", b.user),
            *("--password", b.password, "--impostor-cert", str(cert), "--impostor-key", str(key)),
        )
        # agent-1's identity, stolen on host a, replaying shard 2's command (and, allowed, its own)
        agent = _service_argv(tmp_path / "out-a", "agent-1")
        forged = _probe(
            lan["a"],
            "forge",
            *("--identity", agent["--zenoh-identity"], "--connect", agent["--connect"], "--run", run_id),
            *("--own", "1", "--other", "2", "--allowed", str(ALLOWED), "--forged", str(FORGED)),
        )
        codes = _finish(procs, timeout=420)
    finally:
        stop.write_text("stop")
        if observer is not None:
            out, err = observer.communicate(timeout=60)
    assert codes == {"a": 0, "b": 0, "control": 0}, _logs(tmp_path)
    for name in ("no_certificate", "foreign_ca", "plaintext_client", "plaintext_peer"):
        assert refusals[name], f"{name} was admitted by the world host's router"
    assert refusals["valid"] is None, refusals  # the same probe with host b's real material gets in
    assert forged == {"captured": [1, 2], "published": [2, 1]}, forged
    seen = json.loads(out.strip().splitlines()[-1])
    assert seen[str(ALLOWED)] == 3, (seen, err[-2000:])  # agent-1's own key crosses both routers
    assert seen[str(FORGED)] == 0, "a router passed shard 2's command from agent-1"
    sim = tmp_path / "sim"
    subprocess.run(
        [PINSWARM, "simulate", "paper-navigation", "--duration", "10", "--out", str(sim)], check=True
    )
    assert_same_record(sim, tmp_path / "out-control")
    assert all(not ns_pids(ns) for ns in lan.values()), "processes left in a namespace"


def test_whole_host_killed_mid_run_fails_over(lan, tmp_path):
    deploy = three_host_deployment(tmp_path / "deploy.toml", f"nsk-{os.getpid()}")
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
    killed = ns_pids(lan["b"])
    assert killed, "host b has no processes to kill"
    kill_ns(lan["b"])  # the whole host: its launcher, router and agent shards
    codes = _finish(procs, timeout=600)
    assert codes["control"] == 0 and codes["a"] == 0, _logs(tmp_path)
    arrays, doc = load_run(tmp_path / "out-control")
    assert len(arrays["t"]) == load_scenario("paper-navigation", overrides={"world.duration": 30}).n_ticks
    died = {e["service"] for e in doc["runtime"]["process_events"] if e["kind"] == "process_died"}
    assert died == {"agent-2", "agent-3"}, doc["runtime"]
    failed = {e["agent"] for e in doc["events"] if e["kind"] == "fault"}
    assert failed == {6, 7, 8, 9}  # host b's agents (shards 2, 3 of K = 3), failed over by the world
    failed_over = [ln for ln in (tmp_path / "control.log").read_text().splitlines() if "failed over:" in ln]
    # (the two shards may miss their tick timeout at different ticks on a loaded machine: either order)
    assert failed_over and "agent-2 (host b" in failed_over[0] and "agent-3 (host b" in failed_over[0]
    assert all(not ns_pids(ns) for ns in lan.values()), "orphans left in a namespace"


def test_missing_host_is_a_clear_error_after_a_bounded_wait(lan, tmp_path):
    deploy = three_host_deployment(tmp_path / "deploy.toml", f"nsm-{os.getpid()}", start_timeout=40)
    procs = {h: _start(lan[h], h, deploy, tmp_path / f"out-{h}", "--duration", "4") for h in ("a", "control")}
    started = time.monotonic()
    codes = _finish(procs, timeout=200)  # host b never starts
    assert codes["control"] == 1, _logs(tmp_path)
    log = (tmp_path / "control.log").read_text()
    # (on a loaded machine host a or the world host may be named too: the bound is what is checked)
    assert "host b (tls/10.77.0.3:7447): agent-2, agent-3 not up after 40 s" in log, log
    assert time.monotonic() - started < 200
    assert all(not ns_pids(ns) for ns in lan.values()), "processes left in a namespace"


def test_study_on_a_dask_cluster_across_namespaces(lan, tmp_path):
    """A scheduler on host control, one worker on each of hosts a and b: --cluster equals --jobs 1."""
    dask = str(Path(PINSWARM).with_name("dask"))
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    logs = []

    def spawn(ns: str, name: str, *argv: str) -> subprocess.Popen:
        log = open(tmp_path / f"{name}.log", "wb")  # noqa: SIM115 - closed at the end of the test
        logs.append(log)
        return subprocess.Popen(
            ["ip", "netns", "exec", ns, *argv], stdout=log, stderr=subprocess.STDOUT, env=env
        )

    study = [
        "experiment",
        "navigation",
        "--runs",
        "3",
        "--duration",
        "4",
        "--quiet",
        "--out",
        str(tmp_path / "o"),
    ]
    try:
        spawn(
            lan["control"],
            "scheduler",
            dask,
            "scheduler",
            "--host",
            "10.77.0.1",
            "--port",
            "8786",
            "--no-dashboard",
        )
        for h, octet in (("a", 2), ("b", 3)):
            argv = [dask, "worker", "tcp://10.77.0.1:8786", "--nthreads", "1", "--nworkers", "1"]
            spawn(lan[h], f"worker-{h}", *argv, "--host", f"10.77.0.{octet}", "--no-dashboard")
        subprocess.run([PINSWARM, *study, "--jobs", "1"], check=True, timeout=300, capture_output=True)
        alone = (tmp_path / "o" / "results.json").read_bytes()
        (tmp_path / "o" / "results.json").unlink()
        r = subprocess.run(
            ["ip", "netns", "exec", lan["control"], PINSWARM, *study, "--cluster", "tcp://10.77.0.1:8786"],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert r.returncode == 0, r.stderr[-3000:] + _logs(tmp_path)
        assert "--cluster tcp://10.77.0.1:8786" in r.stdout
        assert (tmp_path / "o" / "results.json").read_bytes() == alone
    finally:
        for ns in lan.values():
            kill_ns(ns)
        for log in logs:
            log.close()


def test_gateway_runs_a_mission_across_namespace_hosts(lan, tmp_path):
    """``pinswarm serve --deploy`` on host control, ``--deploy-host a|b`` on the others: a mission started
    through the REST API runs its shards on hosts a and b over TLS and equals ``simulate``."""
    deploy = three_host_deployment(tmp_path / "deploy.toml", f"nsg-{os.getpid()}")
    token = tmp_path / "token"
    token.write_text("admin-token-for-the-namespace-test-0123456789")
    token.chmod(0o600)
    env = {**os.environ, "PINSWARM_ADMIN_TOKEN": token.read_text()}
    data = tmp_path / "data"
    logs, procs = [], {}
    try:
        for h in ("a", "b", "control"):
            log = open(tmp_path / f"serve-{h}.log", "wb")  # noqa: SIM115 - closed at the end of the test
            logs.append(log)
            argv = ["ip", "netns", "exec", lan[h], PINSWARM, "serve", "--deploy", str(deploy)]
            argv += ["--data-dir", str(data), "--port", "18080"]
            argv += [] if h == "control" else ["--deploy-host", h]
            procs[h] = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, env=env)
        mission = [
            "ip",
            "netns",
            "exec",
            lan["control"],
            PINSWARM,
            "mission",
            "--url",
            "http://127.0.0.1:18080",
        ]
        mission += ["--token-file", str(token)]
        deadline = time.monotonic() + 240
        ready = False
        while time.monotonic() < deadline and not ready:  # the gateway and both shard hosts are up
            up = [(tmp_path / f"serve-{h}.log").read_text() for h in ("a", "b", "control")]
            ready = all("of every mission" in t for t in up[:2]) and "mission control on" in up[2]
            assert all(p.poll() is None for p in procs.values()), _logs(tmp_path)
            time.sleep(0.5)
        assert ready, _logs(tmp_path)
        r = subprocess.run(
            [*mission, "start", "paper-navigation", "--duration", "4", "--pace", "fast", "--timeout", "240"],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert r.returncode == 0, r.stderr + _logs(tmp_path)
        mid = r.stdout.strip().splitlines()[-1]
        record = data / mid / "mission.json"
        deadline = time.monotonic() + 300
        status = None
        while time.monotonic() < deadline and status not in ("finished", "failed", "stopped"):
            time.sleep(0.5)
            with contextlib.suppress(OSError, ValueError):
                status = json.loads(record.read_text())["mission"]["status"]
        assert status == "finished", (status, _logs(tmp_path))
        for h in ("a", "b"):
            assert f"mission {mid}: started agent-" in (tmp_path / f"serve-{h}.log").read_text()
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.terminate()
        for p in procs.values():
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=10)
        for log in logs:
            log.close()
    sim = tmp_path / "sim"
    subprocess.run(
        [PINSWARM, "simulate", "paper-navigation", "--duration", "4", "--out", str(sim)], check=True
    )
    assert_same_record(sim, data / mid)
    assert all(not ns_pids(ns) for ns in lan.values()), "processes left in a namespace"
