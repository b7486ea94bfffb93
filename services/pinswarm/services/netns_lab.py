"""Hosts made of Linux network namespaces, for tests and benchmarks of multi-host runs (root only).

:func:`namespace_lab` makes a LAN namespace holding a bridge and one namespace per host, joined to the
bridge by a veth pair, with the addresses ``10.77.0.<octet>/24`` it assigns; every namespace (and with it
its veths) is removed on exit, after the processes still in it are killed by PID. No traffic leaves these
namespaces. :func:`start_host` runs ``pinswarm up --deploy FILE --host NAME`` inside a host namespace.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

SUBNET = "10.77.0"
PINSWARM = str(Path(sys.executable).with_name("pinswarm"))


def ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30, check=check)


def netns_unavailable() -> str | None:
    """None if this process may create network namespaces, else why not."""
    probe = f"psprobe{os.getpid()}"
    try:
        r = ip("netns", "add", probe, check=False)
    except (FileNotFoundError, subprocess.TimeoutExpired) as exc:
        return f"`ip` unusable: {exc}"
    if r.returncode != 0:
        return f"`ip netns add` not permitted: {r.stderr.strip()}"
    ip("netns", "del", probe, check=False)
    return None


def ns_pids(ns: str) -> list[int]:
    """The processes running in namespace ``ns``."""
    r = ip("netns", "pids", ns, check=False)
    return [int(p) for p in r.stdout.split()] if r.returncode == 0 else []


def kill_ns(ns: str) -> list[int]:
    """SIGKILL every process of namespace ``ns``, by PID; the PIDs killed."""
    pids = ns_pids(ns)
    for pid in pids:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)
    return pids


@contextlib.contextmanager
def namespace_lab(hosts: dict[str, int]) -> Iterator[dict[str, str]]:
    """Host name -> its namespace, each at ``10.77.0.<hosts[name]>`` on one bridge; removed on exit."""
    tag = f"{os.getpid() % 100000}"
    names = {h: f"ps{tag}{h[:4]}" for h in hosts}
    lan = f"ps{tag}lan"
    made: list[str] = []
    try:
        ip("netns", "add", lan)
        made.append(lan)
        ip("-n", lan, "link", "add", "br0", "type", "bridge")
        ip("-n", lan, "link", "set", "br0", "up")
        for i, (h, octet) in enumerate(hosts.items()):
            ns = names[h]
            ip("netns", "add", ns)
            made.append(ns)
            ip("link", "add", "eth0", "netns", ns, "type", "veth", "peer", "name", f"v{i}", "netns", lan)
            ip("-n", lan, "link", "set", f"v{i}", "master", "br0", "up")
            ip("-n", ns, "addr", "add", f"{SUBNET}.{octet}/24", "dev", "eth0")
            ip("-n", ns, "link", "set", "eth0", "up")
            ip("-n", ns, "link", "set", "lo", "up")
        yield names
    finally:
        for ns in made:
            kill_ns(ns)
        for ns in made:  # deleting a namespace removes its veth ends (and their peers)
            ip("netns", "del", ns, check=False)


def start_host(
    ns: str | None, host: str, scenario: str, deploy: Path, out: Path, *extra: str
) -> subprocess.Popen:
    """``pinswarm up SCENARIO --deploy FILE --host HOST --out OUT`` in namespace ``ns`` (None: this one);
    its output goes to ``OUT/../HOST.log``."""
    argv = (["ip", "netns", "exec", ns] if ns else []) + [PINSWARM, "up", scenario, *extra]
    argv += ["--deploy", str(deploy), "--host", host, "--out", str(out)]
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out.parent / f"{host}.log", "wb") as log:
        return subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)


def three_host_deployment(
    path: Path,
    run_id: str,
    *,
    agents_per_process: int = 3,
    start_timeout=240,
    protocol: str = "tls",
    addresses: dict[str, str] | None = None,
) -> Path:
    """control (10.77.0.1: world, monitor, operators), a (10.77.0.2: shards 0, 1 by count), b (10.77.0.3:
    shards 2, 3 by range): a scenario of 4 shards, e.g. paper-navigation (10 agents) with K = 3.
    ``addresses``: host -> ADDRESS:PORT instead (e.g. loopback ports); the certificates are made beside the
    file (``pinswarm deploy certs``)."""
    at = addresses or {h: f"{SUBNET}.{octet}:7447" for h, octet in THREE_HOSTS.items()}
    path.write_text(
        f'run_id = "{run_id}"\nagents_per_process = {agents_per_process}\nstart_timeout = {start_timeout}\n'
        f'[hosts.control]\nrouter = "{protocol}/{at["control"]}"\n'
        'services = ["world", "monitor", "operators"]\n'
        f'[hosts.a]\nrouter = "{protocol}/{at["a"]}"\nshards = 2\n'
        f'[hosts.b]\nrouter = "{protocol}/{at["b"]}"\nshard_ranges = ["2-3"]\n'
    )
    make_certs(path)
    return path


def make_certs(deploy: Path) -> Path:
    """The deployment's certificates and router secrets in its ``certs`` folder (as ``deploy certs``)."""
    from pinswarm.services.certs import write_bundle
    from pinswarm.services.deployment import load_deployment

    dep = load_deployment(deploy)
    write_bundle(dep, dep.certs)
    return dep.certs


THREE_HOSTS = {"control": 1, "a": 2, "b": 3}
