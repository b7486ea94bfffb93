"""``pinswarm bench --only multihost_tick``: ticks/s of one run split over three hosts, beside one host.

Figures (from the world's tick latencies, warm-up skipped), for paper-navigation with K = 3 (4 shards):

- ``single_host``: ``pinswarm up`` (one router, loopback, authenticated, no TLS);
- ``loopback_tcp`` and ``loopback_tls``: three "hosts" of ``pinswarm up --deploy`` on this machine's
  loopback, their routers linked by plaintext ``tcp/`` or by mutual TLS: the cost of TLS alone;
- ``namespaces_tls``: three network-namespace hosts over mutual TLS (root only; elsewhere the entry says
  why not). Plaintext is not measured across namespaces: a deployment refuses ``tcp/`` between hosts.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path

SCENARIO = "paper-navigation"  # 10 agents: 4 shards of K = 3, as netns_lab.three_host_deployment places


def _ticks_per_s(run_dir: Path) -> tuple[int, float]:
    lat = json.loads((run_dir / "runtime.json").read_text())["tick_latency_s"][5:]  # skip the warm-up
    return len(lat), len(lat) / sum(lat)


def _single_host(duration: float, tmp: Path) -> tuple[int, float]:
    from pinswarm.scenario import load_scenario
    from pinswarm.services.launcher import Launcher

    sc = load_scenario(SCENARIO, overrides={"world.duration": duration})
    launcher = Launcher(sc, tmp / "single", agents_per_process=3)
    try:
        launcher.start_routers()
        launcher.start_services()
        code, _ = launcher.supervise(timeout=600)
    finally:
        launcher.shutdown()
    if code != 0:
        raise RuntimeError(f"the single-host run failed (world exit code {code})")
    return _ticks_per_s(tmp / "single")


def _three_hosts(duration: float, tmp: Path, protocol: str, namespaces: bool) -> float:
    from pinswarm.services.launcher import free_port
    from pinswarm.services.netns_lab import THREE_HOSTS, namespace_lab, start_host, three_host_deployment

    tag = f"{protocol}-{'ns' if namespaces else 'lo'}"
    work = tmp / tag
    work.mkdir()
    addresses = None if namespaces else {h: f"127.0.0.1:{free_port()}" for h in THREE_HOSTS}
    deploy = three_host_deployment(
        work / "deploy.toml", f"bench-{tag}-{os.getpid()}", protocol=protocol, addresses=addresses
    )
    here = contextlib.nullcontext({h: None for h in THREE_HOSTS})
    with namespace_lab(THREE_HOSTS) if namespaces else here as ns:
        procs = {}
        try:
            for h in ("a", "b", "control"):
                out = work / f"out-{h}"
                procs[h] = start_host(ns[h], h, SCENARIO, deploy, out, "--duration", str(duration))
            codes = {h: p.wait(timeout=900) for h, p in procs.items()}
        finally:
            for p in procs.values():  # a host still up after a failure: ended by PID
                if p.poll() is None:
                    p.kill()
                    p.wait(timeout=30)
    if codes["control"] != 0:
        log = (work / "control.log").read_text()[-2000:]
        raise RuntimeError(f"the {tag} run failed: {codes}\n{log}")
    return _ticks_per_s(work / "out-control")[1]


def multihost_tick(duration: float) -> dict:
    """ticks/s on one host, over three loopback "hosts" (tcp, TLS) and three namespace hosts (TLS)."""
    from pinswarm.services.netns_lab import netns_unavailable

    with tempfile.TemporaryDirectory(prefix="pinswarm-bench-") as name:
        tmp = Path(name)
        ticks, single = _single_host(duration, tmp)
        row = {"scenario": SCENARIO, "duration_s": duration, "agents_per_process": 3, "ticks": ticks}
        row["single_host_ticks_per_s"] = single
        row["loopback_tcp_ticks_per_s"] = _three_hosts(duration, tmp, "tcp", namespaces=False)
        row["loopback_tls_ticks_per_s"] = _three_hosts(duration, tmp, "tls", namespaces=False)
        row["tls_over_tcp"] = row["loopback_tls_ticks_per_s"] / row["loopback_tcp_ticks_per_s"]
        why = netns_unavailable()
        if why is not None:
            return {**row, "namespaces_skipped": why}
        across = _three_hosts(duration, tmp, "tls", namespaces=True)
        return {**row, "hosts": 3, "namespaces_tls_ticks_per_s": across, "ratio": across / single}
