"""Distributed benchmarks with real processes on loopback: `pinswarm up` ticks/s beside the bare barrier."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pinswarm.bench.measure import stats
from pinswarm.bench.synthetic import open_field
from pinswarm.services.launcher import Launcher, free_port, wait_port


def up_tick_rate(n: int, per_process: int, ticks: int) -> dict:
    """Run the open-field scenario with ``pinswarm up``'s launcher; ticks/s from the world's tick latency."""
    sc = open_field(n, ticks=ticks, operators=2)
    with tempfile.TemporaryDirectory(prefix="pinswarm-bench-") as tmp:
        launcher = Launcher(sc, Path(tmp) / "run", agents_per_process=per_process)
        try:
            launcher.start_routers()
            launcher.start_services()
            code, died = launcher.supervise(timeout=600)
        finally:
            launcher.shutdown()
        runtime = json.loads((Path(tmp) / "run" / "runtime.json").read_text())
    lat = runtime["tick_latency_s"][5:]  # skip the first ticks (connection warm-up)
    processes = len(launcher.children)
    agent_processes = -(-n // per_process)
    return {
        "n": n,
        "agents_per_process": per_process,
        "ticks": len(lat),
        "processes": processes + 1,
        "agent_processes": agent_processes,
        "ticks_per_s": len(lat) / sum(lat),
        "exit": code,
    }


def barrier_rate(repliers: int, ticks: int) -> dict:
    """The bare barrier with ``repliers`` replying processes through one router."""
    port = free_port()
    py = sys.executable
    procs = [
        subprocess.Popen(
            [py, "-m", "pinswarm.services.router", "--listen", f"tcp/127.0.0.1:{port}"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    try:
        wait_port(port)
        ep = f"tcp/127.0.0.1:{port}"
        run = f"b{port}"
        for i in range(repliers):
            procs.append(
                subprocess.Popen(
                    [
                        py,
                        "-m",
                        "pinswarm.services.barrier",
                        "replier",
                        "--connect",
                        ep,
                        "--run",
                        run,
                        "--index",
                        str(i),
                    ],
                    stdout=subprocess.DEVNULL,
                )
            )
        out = subprocess.run(
            [
                py,
                "-m",
                "pinswarm.services.barrier",
                "driver",
                "--connect",
                ep,
                "--run",
                run,
                "--n",
                str(repliers),
                "--ticks",
                str(ticks),
            ],
            capture_output=True,
            text=True,
            timeout=300,
        )
        result = json.loads(out.stdout.strip().splitlines()[-1])
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
    result["processes"] = repliers + 2
    return result


def distributed_tick(sizes=(10, 20, 40), per_process=(1, 5), *, ticks: int = 300, repeats: int = 3) -> dict:
    """``pinswarm up`` ticks/s beside the bare barrier with the same process count, back to back.

    Each repeat runs ``up``, then the barrier with as many processes in all (router + driver + repliers
    = router + world + monitor + operators + agent shards), then the barrier with one replier per agent
    shard; the ratios are taken within a repeat and their median is reported.
    """
    rows = []
    for n in sizes:
        for k in per_process:
            ups, same, shards, ratios, ratios_shards = [], [], [], [], []
            for _ in range(repeats):
                up = up_tick_rate(n, k, ticks)
                time.sleep(0.5)
                bare = barrier_rate(up["processes"] - 2, ticks)
                time.sleep(0.5)
                bare_shards = barrier_rate(up["agent_processes"], ticks)
                ups.append(up["ticks_per_s"])
                same.append(bare["ticks_per_s"])
                shards.append(bare_shards["ticks_per_s"])
                ratios.append(up["ticks_per_s"] / bare["ticks_per_s"])
                ratios_shards.append(up["ticks_per_s"] / bare_shards["ticks_per_s"])
            rows.append(
                {
                    "n": n,
                    "agents_per_process": k,
                    "processes": up["processes"],
                    "up_ticks_per_s": stats(ups),
                    "barrier_same_processes_ticks_per_s": stats(same),
                    "barrier_one_replier_per_shard_ticks_per_s": stats(shards),
                    "ratio": stats(ratios),
                    "ratio_vs_one_replier_per_shard": stats(ratios_shards),
                }
            )
    return {
        "rows": rows,
        "note": "ratio: up / barrier with the same process count (the issue's yardstick), per repeat",
    }
