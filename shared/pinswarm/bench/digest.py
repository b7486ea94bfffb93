"""Digests of whole runs: one SHA-256 per run over every recorded array and the event log.

A refactor or a compiled kernel that must leave every run bit for bit is checked by comparing these
digests before and after (``python -m pinswarm.bench.digest --json before.json`` on each tree). The
workloads are the bundled scenarios under both models and a deterministic slice of the mission
benchmark's generator (every family, N from 10 to 60, 1-4 operators, both starts; the one-operator
missions, whose swarm is one minimal group, also with 3-tick hops), cut to ``--seconds``.
Only APIs present since the baseline commit 0a2b0aa are used, so the same module can digest the
baseline tree (put its folders first on PYTHONPATH).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time


def run_digest(result) -> str:
    """SHA-256 over the run's arrays (name, dtype, shape, bytes; names sorted) and its events."""
    h = hashlib.sha256()
    for name in sorted(result.arrays):
        a = result.arrays[name]
        h.update(name.encode())
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    h.update(json.dumps(result.events, sort_keys=True, default=str).encode())
    return h.hexdigest()


def workloads(seconds: float, missions: int):
    """(label, Scenario) pairs: the bundled scenarios and the first ``missions`` mission designs."""
    from pinswarm.experiments import missions as ms
    from pinswarm.scenario import load_scenario

    for name in ("paper-navigation", "paper-pin-selection", "showcase-60"):
        for model in ("safe", "paper"):
            sc = load_scenario(name, overrides={"params.model": model})
            yield f"{name}/{model}", sc.replace(duration=min(sc.duration, seconds))
    designs = ms.design(ms.Config(runs=missions))
    for d in designs:
        mission = ms.make_mission(d)
        for model in ("safe", "paper"):
            task = ms.Task(
                d.i, model, d.family, d.n_agents, min(mission.duration, seconds), 0.0, mission.scenario, False
            )
            sc = ms.scenario_for(task)
            label = f"mission-{d.i}-{d.family}-n{d.n_agents}-op{d.operators}"
            yield f"{label}/{model}", sc
            if d.operators == 1:  # one minimal group: its tables over 3-tick hops too
                yield f"{label}-delay3/{model}", sc.replace(delay_ticks=3)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m pinswarm.bench.digest", description=__doc__)
    p.add_argument("--seconds", type=float, default=40.0, help="simulated seconds per run (cap)")
    p.add_argument("--missions", type=int, default=12, help="mission designs to digest")
    p.add_argument("--json", dest="json_out", default=None, help="write {label: digest} here")
    p.add_argument("--against", default=None, help="compare with this JSON; exit 1 on any difference")
    args = p.parse_args(argv)
    from pinswarm.engine.inprocess import Engine

    out = {}
    for label, sc in workloads(args.seconds, args.missions):
        t0 = time.perf_counter()
        res = Engine(sc).run()
        out[label] = run_digest(res)
        print(f"{out[label][:16]}  {time.perf_counter() - t0:6.2f} s  {label}", flush=True)
    if args.json_out:
        with open(args.json_out, "w") as f:
            json.dump(out, f, indent=1, sort_keys=True)
    if args.against:
        with open(args.against) as f:
            ref = json.load(f)
        diff = sorted(k for k in ref.keys() | out.keys() if ref.get(k) != out.get(k))
        for k in diff:
            print(f"DIFFERENT: {k}", file=sys.stderr)
        print(f"{len(out) - len(diff)}/{len(out)} runs identical to {args.against}")
        return 1 if diff else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
