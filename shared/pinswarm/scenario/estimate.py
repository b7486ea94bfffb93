"""A run's ticks and memory, estimated from its scenario before it starts, and refused when too large.

The figures (``pinswarm scenarios check FILE`` prints them; ``simulate`` and ``up`` refuse with exit 2
and the estimate when a limit is passed):

* ``n_ticks = round(duration / dt)``, at most :data:`MAX_TICKS`;
* the record: ``rows = n_ticks // record_every + 1`` rows of :data:`RECORD_BYTES_PER_AGENT` bytes per
  agent plus 16 per row (the arrays of :mod:`pinswarm.record`; a test checks the figure against a real
  run), held in memory as one array per name and row (``ROW_OVERHEAD`` bytes each) and copied once
  when the run ends;
* the freshest-state tables of eq 14 (:mod:`pinswarm.components.state_table`): with a delay
  (``delay_ticks >= 1``) every relaying agent keeps a row over all ``N`` agents, and the merge of the
  tables it receives expands them per neighbour: :data:`TABLE_BYTES_PER_PAIR` bytes per agent pair,
  measured (one operator, 200 and 400 agents: 21 and 71 MB). Every agent may relay (a single operator
  makes the whole swarm one minimal group), so it is ``N^2`` pairs;
* each tick's graph (neighbour pairs within ``r``, from the start's density) and agent-obstacle
  distances;
* the planner: a plan of a route ``PLAN_DETOUR`` times the map's diagonal resampled at
  ``waypoint_spacing`` (at most :data:`MAX_PLAN_WAYPOINTS` waypoints), a tree of
  ``planner_max_iterations`` nodes, and ``planner_max_iterations x (obstacles + 1)`` collision tests
  per plan (at most :data:`MAX_PLANNER_WORK`).

The machine's limit is :data:`MEMORY_SHARE` of ``MemAvailable`` (``/proc/meminfo``). The estimate is an
upper bound of the order of magnitude, not a promise: it refuses what cannot fit, it does not tune.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from pinswarm.scenario.schema import Scenario, ScenarioError

MAX_TICKS = 5_000_000  # one day at dt = 0.02 s is 4.32 million
RECORD_BYTES_PER_AGENT = (
    7 * 16 + 2 * 8 + 1 + 3
)  # q p u u_nominal q_ref q_vn p_vn; metric group; safety; flags
RECORD_ARRAYS = 15
ROW_OVERHEAD = 112 + 8  # a numpy array object and its list slot
TABLE_BYTES_PER_PAIR = 500
EDGE_BYTES = 200  # per neighbour pair per tick: edge lists, differences, α terms
OBSTACLE_PAIR_BYTES = 64  # per agent-obstacle pair per tick
BASE_BYTES = 150 * 2**20  # the interpreter, numpy, scipy
PLAN_DETOUR = 3.0
MAX_PLAN_WAYPOINTS = 1_000_000
TREE_NODE_BYTES = 64
MAX_PLANNER_WORK = 2_000_000_000
MEMORY_SHARE = 0.8


@dataclass(frozen=True)
class Estimate:
    n_ticks: int
    record_rows: int
    record_bytes: int  # the arrays as written
    record_memory: int  # held while the run goes, with the copy at the end
    table_bytes: int
    graph_bytes: int
    planner_waypoints: int
    planner_work: int
    planner_bytes: int
    memory_bytes: int
    agent_steps: int

    def summary(self) -> str:
        return (
            f"{self.n_ticks:,} ticks, {self.agent_steps:,} agent-steps; memory ~{_size(self.memory_bytes)} "
            f"(record {_size(self.record_memory)}, delay tables {_size(self.table_bytes)}, graph "
            f"{_size(self.graph_bytes)}, planner {_size(self.planner_bytes)}); record on disk "
            f"~{_size(self.record_bytes)}; {self.planner_waypoints:,} waypoints and "
            f"{self.planner_work:.3g} collision tests per plan at most"
        )


def _size(n: float) -> str:
    for unit in ("B", "KB", "MB", "GB", "TB"):
        if abs(n) < 1024 or unit == "TB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} TB"


def available_memory() -> int:
    """``MemAvailable`` of ``/proc/meminfo`` in bytes (else physical memory from sysconf)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return 4 * 2**30


def _pairs(scenario: Scenario) -> float:
    n = scenario.n_agents
    q = scenario.initial_q
    r = scenario.params.r
    span = q.max(axis=0) - q.min(axis=0) if n else [0.0, 0.0]
    area = max(float(span[0]), r) * max(float(span[1]), r)
    return min(n * (n - 1) / 2.0, n * n * math.pi * r * r / (2.0 * area))


def estimate(scenario: Scenario) -> Estimate:
    """The estimate of one run of ``scenario`` (see the module docstring)."""
    n = scenario.n_agents
    ticks = scenario.n_ticks
    rows = ticks // scenario.record_every + 1
    record = rows * (n * RECORD_BYTES_PER_AGENT + 16)
    record_memory = 2 * record + rows * RECORD_ARRAYS * ROW_OVERHEAD
    table = TABLE_BYTES_PER_PAIR * n * n if scenario.delay_ticks >= 1 and n > 1 else 0
    n_obstacles = scenario.obstacles.n_circles + scenario.obstacles.n_walls
    graph = int(EDGE_BYTES * _pairs(scenario) + OBSTACLE_PAIR_BYTES * n * n_obstacles)
    b = scenario.bounds
    diagonal = math.hypot(b.xmax - b.xmin, b.ymax - b.ymin)
    waypoints = int(PLAN_DETOUR * diagonal / scenario.waypoint_spacing) + 2
    if scenario.explicit_waypoints is not None:
        waypoints = len(scenario.explicit_waypoints)
    work = scenario.planner_max_iterations * (n_obstacles + 1)
    planner = scenario.operators * 16 * waypoints + TREE_NODE_BYTES * scenario.planner_max_iterations
    memory = BASE_BYTES + record_memory + table + graph + planner
    return Estimate(
        n_ticks=ticks,
        record_rows=rows,
        record_bytes=record,
        record_memory=record_memory,
        table_bytes=table,
        graph_bytes=graph,
        planner_waypoints=waypoints,
        planner_work=work,
        planner_bytes=planner,
        memory_bytes=memory,
        agent_steps=n * ticks,
    )


def check_resources(scenario: Scenario, *, memory_limit: int | None = None) -> Estimate:
    """The estimate, or :class:`ScenarioError` naming the field that drives the excess, with the estimate.

    ``memory_limit`` defaults to ``MEMORY_SHARE`` of the available memory.
    """
    est = estimate(scenario)
    limit = int(MEMORY_SHARE * available_memory()) if memory_limit is None else memory_limit
    problems = []
    if est.n_ticks > MAX_TICKS:
        problems.append(("world.duration", f"{est.n_ticks:,} ticks is above the limit of {MAX_TICKS:,}"))
    if est.planner_waypoints > MAX_PLAN_WAYPOINTS:
        problems.append(
            (
                "control.waypoint_spacing",
                f"a plan across this map would hold ~{est.planner_waypoints:,} waypoints "
                f"(limit {MAX_PLAN_WAYPOINTS:,}); raise the spacing",
            )
        )
    if est.planner_work > MAX_PLANNER_WORK:
        problems.append(
            (
                "control.planner_max_iterations",
                f"{est.planner_work:.3g} collision tests per plan (iterations x obstacles) is above "
                f"{MAX_PLANNER_WORK:.0e}",
            )
        )
    if est.memory_bytes > limit:
        parts = {
            "world.duration": est.record_memory,
            "agents.count": est.table_bytes + est.graph_bytes,
            "control.waypoint_spacing": est.planner_bytes,
        }
        culprit = max(parts, key=parts.get)
        if culprit == "agents.count" and est.table_bytes > est.graph_bytes:
            why = (
                f"{scenario.n_agents} agents with a delay keep {scenario.n_agents}x{scenario.n_agents} "
                f"freshest-state tables (eq 14); set world.comm_delay = 0 or use fewer agents"
            )
        elif culprit == "world.duration":
            why = "the record is held in memory; shorten the run or raise world.record_every"
        else:
            why = "lower it"
        problems.append(
            (culprit, f"the run needs ~{_size(est.memory_bytes)}, above the limit of {_size(limit)}: {why}")
        )
    if problems:
        where, message = problems[0]
        problems[0] = (where, f"{message} [estimate: {est.summary()}]")
        raise ScenarioError.of(problems)
    return est


def checked(scenario: Scenario) -> Scenario:
    """``scenario`` itself once :func:`check_resources` passes (for use in an expression)."""
    check_resources(scenario)
    return scenario
