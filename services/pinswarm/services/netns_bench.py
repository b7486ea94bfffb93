"""``pinswarm bench --only multihost_tick``: ticks/s of one run across three network-namespace hosts,
beside the same run on one host (loopback, one router). Root only; elsewhere the entry says why not."""

from __future__ import annotations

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


def _three_namespaces(duration: float, tmp: Path) -> tuple[int, float]:
    from pinswarm.services.netns_lab import THREE_HOSTS, namespace_lab, start_host, three_host_deployment

    deploy = three_host_deployment(tmp / "deploy.toml", f"bench-{os.getpid()}")
    with namespace_lab(THREE_HOSTS) as ns:
        procs = {
            h: start_host(ns[h], h, SCENARIO, deploy, tmp / f"out-{h}", "--duration", str(duration))
            for h in ("a", "b", "control")
        }
        codes = {h: p.wait(timeout=900) for h, p in procs.items()}
    if codes["control"] != 0:
        log = (tmp / "control.log").read_text()[-2000:]
        raise RuntimeError(f"the run across namespaces failed: {codes}\n{log}")
    return _ticks_per_s(tmp / "out-control")


def multihost_tick(duration: float) -> dict:
    """ticks/s (from the world's tick latencies) on one host and across three namespace hosts."""
    from pinswarm.services.netns_lab import netns_unavailable

    with tempfile.TemporaryDirectory(prefix="pinswarm-bench-") as name:
        tmp = Path(name)
        ticks, single = _single_host(duration, tmp)
        why = netns_unavailable()
        row = {"scenario": SCENARIO, "duration_s": duration, "agents_per_process": 3, "ticks": ticks}
        row["single_host_ticks_per_s"] = single
        if why is not None:
            return {**row, "namespaces_skipped": why}
        _, across = _three_namespaces(duration, tmp)
        return {**row, "hosts": 3, "namespaces_ticks_per_s": across, "ratio": across / single}
