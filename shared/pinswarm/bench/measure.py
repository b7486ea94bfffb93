"""In-process benchmarks (pure computation, timed): engine scaling, pin selection, planning.

Each entry returns a dict with its parameters, ``median``/``min``/``max`` over repeats, and for paired
entries the ratio measured in the same run. Figures are wall-clock seconds on this machine.
"""

from __future__ import annotations

import math
import statistics
import time
import tracemalloc

import numpy as np

from pinswarm.bench.synthetic import open_field


def stats(values: list[float]) -> dict:
    return {
        "median": statistics.median(values),
        "min": min(values),
        "max": max(values),
        "repeats": len(values),
    }


def engine_scaling(
    sizes=(10, 100, 1000, 10_000, 100_000), *, repeats: int = 3, ticks: int | None = None
) -> dict:
    """Agent-steps/s of the in-process engine with full monitoring every tick, at constant density.

    Each repeat times the safe default and the literal paper model back to back on the same start, so
    ``safe_cost_ratio`` (time per tick, safe / paper, one ratio per repeat) is measured side by side.
    """
    from pinswarm.engine import Engine

    def rate(n: int, t: int, seed: int, model: str) -> float:
        engine = Engine(open_field(n, ticks=t + 1, seed=seed, model=model), record=False)
        engine.step()  # warm-up tick (first-touch allocations)
        t0 = time.perf_counter()
        for _ in range(t):
            engine.step()
        return n * t / (time.perf_counter() - t0)

    rows = []
    for n in sizes:
        t = ticks or max(10, min(400, 200_000 // n))
        rates, paper_rates = [], []
        for r in range(repeats):
            rates.append(rate(n, t, r, "safe"))
            paper_rates.append(rate(n, t, r, "paper"))
        # Peak memory in a separate, untimed run: tracemalloc slows allocation down several-fold.
        tracemalloc.start()
        engine = Engine(open_field(n, ticks=11, seed=0), record=False)
        for _ in range(10):
            engine.step()
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        del engine
        rows.append(
            {
                "n": n,
                "ticks": t,
                "agent_steps_per_s": stats(rates),
                "paper_agent_steps_per_s": stats(paper_rates),
                "safe_cost_ratio": stats([p / s for p, s in zip(paper_rates, rates, strict=True)]),
                "peak_traced_mb": peak / 2**20,
            }
        )
    # Fitted exponent of cost per tick against N (log-log least squares, N >= 100).
    big = [r for r in rows if r["n"] >= 100]
    exponent = None
    if len(big) >= 2:
        x = np.log([r["n"] for r in big])
        y = np.log([r["n"] / r["agent_steps_per_s"]["median"] for r in big])
        exponent = float(np.polyfit(x, y, 1)[0])
    return {
        "sizes": list(sizes),
        "rows": rows,
        "cost_exponent": exponent,
        "note": "peak_traced_mb: tracemalloc peak of an untimed 10-tick run (Python allocations incl. numpy)",
    }


def pin_selection(sizes=(10, 100, 1000), *, repeats: int = 5) -> dict:
    """Gramian pin selection (eq 12, T = |S|) on random geometric graphs at unit density."""
    from pinswarm.network import proximity_edges, select_pin_in_graph

    rows = []
    for s in sizes:
        side = math.sqrt(s)
        rng = np.random.default_rng(s)
        q = rng.uniform(0, side, size=(s, 2))
        edges = proximity_edges(q, 1.3)
        members = np.arange(s)
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            select_pin_in_graph("gramian", members, edges)
            times.append(time.perf_counter() - t0)
        rows.append({"size": s, "edges": int(len(edges)), "seconds": stats(times)})
    return {"rows": rows}


def planning(*, seeds=range(10)) -> dict:
    """Our planners against OMPL's RRTConnect and RRT* on the same maps and seeds, in both settings.

    "plain": Algorithm 1's first solution and the vertex shortcut (what operators use by default);
    "refined": :func:`pinswarm.planning.planner.refined` (our RRT's informed refinement; the same
    tightening post-processing for both backends).
    """
    from pinswarm.planning.benchmark import run_benchmark

    rows = run_benchmark(seeds=seeds)
    out = [
        {
            "backend": r.backend,
            "planner": r.planner,
            "setting": r.setting,
            "runs": r.runs,
            "solved": r.solved,
            "median_ms": r.median_ms,
            "median_length": r.median_length,
            "mean_length": r.mean_length,
        }
        for r in rows
    ]
    by = {(r["backend"], r["planner"], r["setting"]): r for r in out}
    ratios = {}
    for ours, theirs in (
        (("numpy", "rrt", "refined"), ("ompl", "rrtconnect", "refined")),
        (("numpy", "rrt", "plain"), ("ompl", "rrtconnect", "plain")),
        (("numpy", "rrtconnect", "plain"), ("ompl", "rrtconnect", "plain")),
        (("numpy", "rrtstar", "plain"), ("ompl", "rrtstar", "plain")),
    ):
        a, b = by.get(ours), by.get(theirs)
        if a and b:
            ratios[f"{'-'.join(ours)}/{'-'.join(theirs)}"] = {
                "time_ratio": a["median_ms"] / b["median_ms"],
                "length_ratio": a["median_length"] / b["median_length"],
                "mean_length_ratio": a["mean_length"] / b["mean_length"],
            }
    return {"rows": out, "ratios": ratios}
