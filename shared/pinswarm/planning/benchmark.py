"""Backend benchmark: the same maps and seeds through every backend x planner (pure; returns text).

Maps: 20 x 20 m, ``n_circles`` circles (radius 0.8-1.8 m) placed uniformly at random, rejecting
circles that make the start (1, 1) or goal (19, 19) invalid and maps whose straight start-goal segment
is free (so every run really searches). Every run is a whole :func:`.planner.plan` call with the
request's defaults, so each backend's path goes through the same post-processing (tightening,
resampling) and the time includes it. Usage::

    from pinswarm.planning.benchmark import run_benchmark, format_table
    print(format_table(run_benchmark()))
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass

from pinswarm.geometry import Bounds, Circle, ObstacleSet

from .collision import CollisionChecker
from .planner import PlanRequest, plan, refined
from .sampling import UniformStream, make_generator

__all__ = [
    "BENCH_BOUNDS",
    "BENCH_GOAL",
    "BENCH_START",
    "BenchRow",
    "benchmark_maps",
    "format_table",
    "run_benchmark",
]

BENCH_BOUNDS = Bounds(0.0, 20.0, 0.0, 20.0)
BENCH_START = (1.0, 1.0)
BENCH_GOAL = (19.0, 19.0)


@dataclass(frozen=True)
class BenchRow:
    backend: str
    planner: str
    setting: str  # "plain" (Algorithm 1 + vertex shortcut) or "refined" (see planner.refined)
    runs: int
    solved: int
    median_ms: float
    median_raw_length: float
    median_length: float
    median_iterations: float
    mean_length: float


def benchmark_maps(n_maps: int = 5, n_circles: int = 8, seed: int = 2024, inflate: float = 0.78):
    """``n_maps`` reproducible random maps (ObstacleSet) as described in the module docstring."""
    stream = UniformStream(make_generator(seed), 3)
    maps = []
    while len(maps) < n_maps:
        circles: list[Circle] = []
        while len(circles) < n_circles:
            u = stream.next_row()
            c = Circle((2.0 + 16.0 * float(u[0]), 2.0 + 16.0 * float(u[1])), 0.8 + 1.0 * float(u[2]))
            chk = CollisionChecker(ObstacleSet(circles=(c,)), BENCH_BOUNDS, inflate)
            if chk.point_valid(BENCH_START) and chk.point_valid(BENCH_GOAL):
                circles.append(c)
        obs = ObstacleSet(circles=tuple(circles))
        if not CollisionChecker(obs, BENCH_BOUNDS, inflate).segment_valid(BENCH_START, BENCH_GOAL):
            maps.append(obs)
    return maps


def run_benchmark(
    maps=None,
    seeds=range(10),
    combos=(
        ("numpy", "rrt", "plain"),
        ("numpy", "rrt", "refined"),
        ("numpy", "rrtconnect", "plain"),
        ("numpy", "rrtstar", "plain"),
        ("ompl", "rrt", "plain"),
        ("ompl", "rrtconnect", "plain"),
        ("ompl", "rrtconnect", "refined"),
        ("ompl", "rrtstar", "plain"),
    ),
    inflate: float = 0.78,
) -> list[BenchRow]:
    """Time :func:`plan` for every combo on every (map, seed); medians (and the mean final length)
    over the solved runs."""
    maps = benchmark_maps(inflate=inflate) if maps is None else maps
    rows = []
    for backend, planner, setting in combos:
        times, raw_lengths, lengths, iters = [], [], [], []
        runs = 0
        for obs in maps:
            for seed in seeds:
                req = PlanRequest(
                    BENCH_START, BENCH_GOAL, obs, BENCH_BOUNDS, inflate, planner, seed, backend=backend
                )
                if setting == "refined":
                    req = refined(req)
                t0 = time.perf_counter()
                res = plan(req)
                dt = time.perf_counter() - t0
                runs += 1
                if res.ok:
                    times.append(dt * 1e3)
                    lengths.append(res.length)
                    seg = res.raw_path[1:] - res.raw_path[:-1]
                    raw_lengths.append(float(((seg**2).sum(axis=1) ** 0.5).sum()))
                    iters.append(res.iterations)
        med = statistics.median if times else (lambda _v: float("nan"))
        mean = statistics.fmean if times else (lambda _v: float("nan"))
        rows.append(
            BenchRow(
                backend,
                planner,
                setting,
                runs,
                len(times),
                med(times),
                med(raw_lengths),
                med(lengths),
                med(iters),
                mean(lengths),
            )
        )
    return rows


def format_table(rows) -> str:
    """Fixed-width text table of :class:`BenchRow`s."""
    head = (
        f"{'backend':8} {'planner':11} {'setting':8} {'solved':>7} {'median ms':>10} "
        f"{'raw len m':>10} {'final len m':>12} {'mean len m':>11} {'iters':>7}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(
            f"{r.backend:8} {r.planner:11} {r.setting:8} {r.solved:>3}/{r.runs:<3} {r.median_ms:>10.2f} "
            f"{r.median_raw_length:>10.2f} {r.median_length:>12.2f} {r.mean_length:>11.2f} "
            f"{r.median_iterations:>7.0f}"
        )
    return "\n".join(lines)
