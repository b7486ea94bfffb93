"""Peak memory of a long run: the record kept in memory (studies; ``simulate`` before chunking) against
the record streamed to disk in chunks (``simulate`` and the world service of ``up`` now).

Each measurement is a child process (one run, then the record written to a temporary folder); its peak
RSS is the kernel's ``ru_maxrss`` of that child. Run::

    python -m pinswarm.bench.record_memory --durations 150 600 [--scenario paper-navigation]

and read the table: the in-memory peak grows with the mission's length, the streamed one stays flat.
``--up`` measures the world service of ``pinswarm up`` instead (its peak RSS, sampled from /proc).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import tempfile
import time


def _child(mode: str, scenario: str, duration: float, out: str) -> None:
    from pinswarm.engine import Engine
    from pinswarm.record import content_run_id, write_run
    from pinswarm.scenario import load_scenario

    sc = load_scenario(scenario, overrides={"world.duration": duration})
    if mode == "memory":
        result = Engine(sc).run()
        write_run(out, result.arrays, result.document())
    else:
        engine = Engine(sc, out=out, run_id=content_run_id(sc.to_dict()))
        engine.write_record(engine.run().document())
    print(json.dumps({"ticks": sc.n_ticks, "agents": sc.n_agents}))


def measure(mode: str, scenario: str, duration: float) -> dict:
    """One child run; its peak RSS (MiB), wall and CPU time (s) and record size."""
    with tempfile.TemporaryDirectory(prefix="pinswarm-rss-") as out:
        argv = [sys.executable, "-m", "pinswarm.bench.record_memory", "--child", mode]
        argv += ["--scenario", scenario, "--durations", str(duration), "--out", out]
        started = time.perf_counter()
        proc = subprocess.Popen(argv, stdout=subprocess.PIPE, text=True)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - started
        info = json.loads(proc.stdout.read())
        proc.stdout.close()
        if os.waitstatus_to_exitcode(status) != 0:
            raise RuntimeError(f"{mode} run failed")
        size = os.path.getsize(os.path.join(out, "run.npz"))
    return {
        "mode": mode,
        "duration_s": duration,
        **info,
        "peak_rss_mib": usage.ru_maxrss / 1024,
        "wall_s": wall,
        "cpu_s": usage.ru_utime + usage.ru_stime,
        "record_mib": size / 2**20,
    }


def _vm_hwm_mib(pid: int) -> float | None:
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        return None
    return None


def measure_world(scenario: str, duration: float) -> dict:
    """One ``pinswarm up`` run; the peak RSS of its world service (VmHWM, sampled while it runs)."""
    with tempfile.TemporaryDirectory(prefix="pinswarm-rss-up-") as out:
        argv = [sys.executable, "-m", "pinswarm.cli.main", "up", scenario, "--duration", str(duration)]
        started = time.perf_counter()
        proc = subprocess.Popen([*argv, "--out", out], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        manifest = os.path.join(out, ".pinswarm", "processes.json")
        peak, world = 0.0, None
        while proc.poll() is None:
            if world is None and os.path.exists(manifest):
                with contextlib.suppress(ValueError, OSError):
                    world = json.loads(open(manifest).read())["pids"]["world"]
            if world is not None:
                peak = max(peak, _vm_hwm_mib(world) or 0.0)
            time.sleep(0.2)
        wall = time.perf_counter() - started
        if proc.returncode != 0:
            raise RuntimeError(f"up failed with {proc.returncode}")
        size = os.path.getsize(os.path.join(out, "run.npz"))
    return {
        "mode": "up world",
        "duration_s": duration,
        "peak_rss_mib": peak,
        "wall_s": wall,
        "record_mib": size / 2**20,
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", default="paper-navigation")
    p.add_argument("--durations", type=float, nargs="+", default=[150.0, 600.0], help="mission lengths (s)")
    p.add_argument("--up", action="store_true", help="measure the world service of `pinswarm up` instead")
    p.add_argument("--child", choices=("memory", "stream"), help=argparse.SUPPRESS)
    p.add_argument("--out", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.child:
        _child(args.child, args.scenario, args.durations[0], args.out)
        return 0
    if args.up:
        for duration in args.durations:
            r = measure_world(args.scenario, duration)
            print(
                f"up world {duration:>6.0f}s: peak RSS {r['peak_rss_mib']:.0f} MiB, run.npz "
                f"{r['record_mib']:.0f} MiB, wall {r['wall_s']:.1f}s",
                flush=True,
            )
        return 0
    print(
        f"{'record':>8} {'duration':>9} {'ticks':>7} {'peak RSS':>10} {'run.npz':>9} {'CPU':>7} {'wall':>7}"
    )
    for duration in args.durations:
        for mode in ("memory", "stream"):
            r = measure(mode, args.scenario, duration)
            print(
                f"{mode:>8} {duration:>8.0f}s {r['ticks']:>7} {r['peak_rss_mib']:>7.0f} MiB "
                f"{r['record_mib']:>5.0f} MiB {r['cpu_s']:>6.1f}s {r['wall_s']:>6.1f}s",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
