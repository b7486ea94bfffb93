"""Study ``fragmentation``: the paper's central claim — active splitting reduces swarm fragmentation —
measured over random obstacle fields and random starts.

Run ``i`` draws an obstacle field from ``child_rng(seed, "fragmentation", "field", i)`` (circles between the
start region and the goal of the base scenario, ``paper-navigation`` unless ``--scenario`` names another,
kept clear of both, redrawn until the planner finds a path) and a random connected start from the scenario
seed ``iteration_seed(seed, "fragmentation", i)``.
The same field and start are run by three methods:

* ``proposed`` — the paper's method: pinning, active splitting (§3.2), new pins and paths per group,
  minimal groups with the virtual node;
* ``plain`` — plain pinning, no active splitting (``control.split = false``): one pin, one operator;
* ``informed`` — flocking with every agent informed (``control.informed = true``, no splitting): every
  agent gets the navigation term towards the group's current waypoint (Olfati-Saber's flocking with a
  γ-agent for everyone; one operator path).

Measures per run: stranded agents (live agents in a network component that holds no pin, the ``stranded``
record), network components (proximity graph minus split-broken edges), goal arrival (all live agents within
the arrival radius of the goal) and its time, obstacle penetrations (agent-ticks inside an obstacle), the
operators used (most groups at once) and the agents that receive the reference.
"""

from __future__ import annotations

import copy
import functools
from dataclasses import dataclass

import numpy as np

from pinswarm.experiments import fragmentation_report, metrics, stats
from pinswarm.experiments.common import (
    PAPER_MODEL,
    Study,
    StudyConfig,
    StudyOutput,
    fmt,
    fmt_ci,
    fmt_p,
    iteration_seed,
    omit_default,
)

STUDY = "fragmentation"
BASE_SCENARIO = "paper-navigation"
METHODS = ("proposed", "plain", "informed")
METHOD_CONTROL = {
    "proposed": {"split": True, "informed": False},
    "plain": {"split": False, "informed": False},
    "informed": {"split": False, "informed": True},
}
LABELS = {
    "proposed": "proposed (active splitting)",
    "plain": "plain pinning (no splitting)",
    "informed": "informed flocking (every agent)",
}
# Obstacle field: circles with centres in FIELD_X x FIELD_Y, radii in RADIUS, COUNT of them. The box is
# paper-navigation's (between its start region and its goal); on another base scenario (--scenario) the
# centres range over its map shrunk by FIELD_MARGIN on every side.
FIELD_X = (8.0, 24.0)
FIELD_Y = (1.5, 12.5)
FIELD_MARGIN = 1.5  # m
RADIUS = (0.7, 2.0)
COUNT = (4, 7)
START_MARGIN = 1.0  # m of free space around the start region
GOAL_MARGIN = 1.5  # m of free space around the goal
MAX_FIELD_DRAWS = 200
NEAR_GOAL = 4.0  # m: a looser arrival test, every live agent this close to the goal at the end
N_EXAMPLES = 2


@dataclass(frozen=True)
class Config(StudyConfig):
    study = STUDY
    runs: int = 100
    seed: int = 0
    duration: float | None = None  # None: the base scenario's (paper-navigation: 80 s)
    scenario: str = omit_default(BASE_SCENARIO)  # the base scenario: map, start region, goal, agents

    def announce(self) -> str:
        return (
            f"{STUDY}: {self.runs} obstacle fields x {len(METHODS)} methods ({', '.join(METHODS)}) = "
            f"{self.runs * len(METHODS)} simulations"
        )


@dataclass(frozen=True)
class Task:
    i: int
    seed: int
    field_seed: tuple[int, int]  # (study seed, i) of the field stream
    method: str
    duration: float | None
    keep: bool
    scenario: str = BASE_SCENARIO


@functools.lru_cache(maxsize=4)
def _base(name: str = BASE_SCENARIO):
    from pinswarm.scenario import load_scenario

    return load_scenario(name)


def field_box(name: str = BASE_SCENARIO) -> tuple[tuple[float, float], tuple[float, float]]:
    """(x range, y range) of the circle centres on base scenario ``name`` (see FIELD_X)."""
    if name == BASE_SCENARIO:
        return FIELD_X, FIELD_Y
    b = _base(name).bounds
    return (b.xmin + FIELD_MARGIN, b.xmax - FIELD_MARGIN), (b.ymin + FIELD_MARGIN, b.ymax - FIELD_MARGIN)


def random_field(study_seed: int, i: int, scenario: str = BASE_SCENARIO) -> tuple[list[dict], int]:
    """The circles of field ``i`` and the number of draws it took (deterministic in ``(seed, i)``)."""
    circles, draws = _random_field(int(study_seed), int(i), scenario)
    return copy.deepcopy(circles), draws


@functools.lru_cache(maxsize=256)
def _random_field(study_seed: int, i: int, scenario: str = BASE_SCENARIO) -> tuple[list[dict], int]:
    from pinswarm.geometry import Circle, ObstacleSet
    from pinswarm.planning import PlanRequest, plan
    from pinswarm.seeding import child_rng, child_seed

    base = _base(scenario)
    (x0, x1), (y0, y1) = field_box(scenario)
    region = base.spec["agents"]["region"]
    goal = np.asarray(base.goal)
    rng = child_rng(study_seed, "fragmentation", "field", i)
    lo = np.array([region["xmin"], region["ymin"]]) - START_MARGIN
    hi = np.array([region["xmax"], region["ymax"]]) + START_MARGIN
    start = (lo + hi) / 2
    for draw in range(1, MAX_FIELD_DRAWS + 1):
        k = int(rng.integers(COUNT[0], COUNT[1] + 1))
        circles = []
        while len(circles) < k:
            c = rng.uniform([x0, y0], [x1, y1])
            rad = float(rng.uniform(*RADIUS))
            nearest = np.clip(c, lo, hi)  # closest point of the (inflated) start region
            if np.linalg.norm(c - nearest) <= rad or np.linalg.norm(c - goal) <= rad + GOAL_MARGIN:
                continue
            circles.append({"center": [float(c[0]), float(c[1])], "radius": rad})
        obstacles = ObstacleSet(circles=tuple(Circle(tuple(c["center"]), c["radius"]) for c in circles))
        res = plan(
            PlanRequest(
                start=tuple(start),
                goal=tuple(goal),
                obstacles=obstacles,
                bounds=base.bounds,
                inflate=base.params.r_prime,
                planner=base.planner,
                seed=child_seed(study_seed, "fragmentation", "field-check", i, draw),
                max_iterations=base.planner_max_iterations,
            )
        )
        if res.status == "ok":
            return circles, draw
    raise RuntimeError(f"no feasible obstacle field in {MAX_FIELD_DRAWS} draws for run {i}")


def scenario_for(task: Task):
    from pinswarm.scenario import parse_scenario

    base = _base(task.scenario)
    circles, _ = random_field(*task.field_seed, task.scenario)
    spec = {k: v for k, v in base.spec.items() if k not in ("resolved",)}
    spec = {**spec}
    spec["seed"] = task.seed
    spec["scenario"] = {
        "name": f"fragmentation-{task.i}-{task.method}",
        "description": f"fragmentation study run {task.i}, method {task.method}",
    }
    spec["agents"] = {
        "count": base.n_agents,
        "region": dict(base.spec["agents"]["region"]),
        "start": "random-connected",
    }
    spec["obstacles"] = {"circle": circles}
    world = dict(base.spec["world"])
    if task.duration is not None:
        world["duration"] = float(task.duration)
    spec["world"] = world
    spec["control"] = {**base.spec.get("control", {}), **METHOD_CONTROL[task.method]}
    spec["params"] = {**base.spec.get("params", {}), "model": PAPER_MODEL["params.model"]}
    return parse_scenario(spec, source=f"<fragmentation:{task.i}>")


def batch_key(task: Task) -> tuple:
    """Tasks that may share a batch: one method (split and informed flags) and one duration."""
    return (task.method, task.duration)


def measure(task: Task, scenario, res) -> dict:
    """The study's measures of one finished run."""
    a, ev, s = res.arrays, res.events, res.summary
    dt_row = scenario.dt * scenario.record_every
    stranded = a["stranded"]
    broken = metrics.broken_edges_by_row(ev, a["tick"])
    live = a["group"] >= 0
    r = scenario.params.r
    comps = np.array(
        [metrics.graph_components(a["q"][k], live[k], r, broken[k])[0] for k in range(len(a["t"]))]
    )
    physical_final = metrics.graph_components(a["q"][-1], live[-1], r, None)[0]
    informed = scenario.n_agents if scenario.informed else int(a["pin"].sum(axis=1).max())
    out = {
        "i": task.i,
        "seed": task.seed,
        "method": task.method,
        "start": fingerprint(scenario.initial_q),
        "stranded_any": bool(stranded.any()),
        "stranded_final": bool(stranded[-1].any()),
        "stranded_final_count": int(stranded[-1].sum()),
        "max_stranded": int(stranded.sum(axis=1).max()),
        "stranded_agent_seconds": float(stranded.sum() * dt_row),
        "components_max": int(comps.max()),
        "components_final": int(comps[-1]),
        "physical_components_final": int(physical_final),
        "arrived": s["arrival_time"] is not None,
        "near_goal_final": s["max_final_distance_to_goal"] is not None
        and s["max_final_distance_to_goal"] <= NEAR_GOAL,
        "arrival_time": s["arrival_time"],
        "max_final_distance_to_goal": s["max_final_distance_to_goal"],
        "obstacle_penetrations": int(s["obstacle_penetrations"]),
        "penetrated": s["obstacle_penetrations"] > 0,
        "min_obstacle_clearance": s["min_obstacle_clearance"],
        "operators_used": int(s["max_groups"]),
        "splits": int(s["splits"]),
        "informed_agents": int(informed),
        "fragmented": any(e["kind"] == "fragmented" for e in ev),
        "no_path_plans": sum(1 for e in ev if e["kind"] == "plan" and e.get("status") not in ("ok", None)),
    }
    if task.keep:
        from pinswarm.experiments.navigation import snapshot

        row = len(a["t"]) - 1
        snap = snapshot(a, ev, scenario, row, broken, "", trail_rows=None)
        out["snap"] = snap
    return out


def fingerprint(q) -> str:
    from pinswarm.experiments.pin_selection import fingerprint as fp

    return fp(np.asarray(q))


def build_tasks(config: Config) -> list[Task]:
    return [
        Task(
            i,
            iteration_seed(config.seed, STUDY, i),
            (config.seed, i),
            m,
            config.duration,
            keep=i < N_EXAMPLES,
            scenario=config.scenario,
        )
        for i in range(config.runs)
        for m in METHODS
    ]


# -------------------------------------------------------------------------------------------- analysis

RATES = ("stranded_any", "stranded_final", "arrived", "near_goal_final", "penetrated", "fragmented")
MEASURES = (
    "stranded_agent_seconds",
    "max_stranded",
    "components_max",
    "components_final",
    "physical_components_final",
    "arrival_time",
    "max_final_distance_to_goal",
    "obstacle_penetrations",
    "min_obstacle_clearance",
    "operators_used",
    "splits",
    "informed_agents",
)


def _num(v) -> float:
    return float("nan") if v is None else float(v)


def analyse(config: Config, rows: list[dict], out: str | None) -> StudyOutput:
    n = config.runs
    by = {m: sorted((r for r in rows if r["method"] == m), key=lambda r: r["i"]) for m in METHODS}
    for m in METHODS:
        for a, b in zip(by["proposed"], by[m], strict=True):
            if a["start"] != b["start"]:
                raise AssertionError(f"run {a['i']}: {m} did not start from the same positions")
    examples = []
    for i in range(min(N_EXAMPLES, n)):
        circles, _ = random_field(config.seed, i, config.scenario)
        runs = []
        for m in METHODS:
            r = by[m][i]
            snap = r.pop("snap")
            runs.append(
                {
                    "snap": snap,
                    "title": f"run {i}, {LABELS[m]}: stranded {r['max_stranded']} max, "
                    f"{'arrived' if r['arrived'] else 'not arrived'}",
                }
            )
        examples.append(
            {"obstacles": {"circle": circles}, "goal": list(_base(config.scenario).goal), "runs": runs}
        )
    summary: dict = {}
    for mi, m in enumerate(METHODS):
        summary[m] = {
            "label": LABELS[m],
            "rates": {k: stats.rate([r[k] for r in by[m]]) for k in RATES},
            "measures": {
                k: stats.describe([_num(r[k]) for r in by[m]], study.bootstrap_seed(config.seed, mi, j))
                for j, k in enumerate(MEASURES)
            },
        }
    paired: dict = {}
    for ci, other in enumerate(("plain", "informed")):
        key = f"proposed_vs_{other}"
        paired[key] = {
            k: stats.paired_rate_difference(
                [r[k] for r in by["proposed"]],
                [r[k] for r in by[other]],
                study.bootstrap_seed(config.seed, 10, ci, j),
            )
            for j, k in enumerate(RATES)
        }
        for j, k in enumerate(("stranded_agent_seconds", "components_max", "max_stranded")):
            paired[key][k] = stats.paired_comparison(
                [_num(r[k]) for r in by["proposed"]],
                [_num(r[k]) for r in by[other]],
                study.bootstrap_seed(config.seed, 11, ci, j),
                against=other,
            )
    from pinswarm.arrival import arrival_radius

    base = _base(config.scenario)
    fields = [random_field(config.seed, i, config.scenario) for i in range(n)]
    box_x, box_y = field_box(config.scenario)
    results = {
        "study": STUDY,
        "command": config.command(out),
        "config": {"runs": n, "seed": config.seed, "duration": config.duration, "scenario": config.scenario},
        "protocol": {
            "base_scenario": config.scenario,
            "methods": {m: {"label": LABELS[m], **METHOD_CONTROL[m]} for m in METHODS},
            "field": {
                "circles": list(COUNT),
                "radius_m": list(RADIUS),
                "centre_x": list(box_x),
                "centre_y": list(box_y),
                "start_margin_m": START_MARGIN,
                "goal_margin_m": GOAL_MARGIN,
                "feasibility": "redrawn until the scenario's planner finds a path from the start region's "
                "centre to the goal (inflated by r')",
            },
            "start": f"random-connected in {config.scenario}'s start region, from the run's scenario seed",
            "arrival": "every live agent within the arrival radius of the goal, "
            f"max(2 m, 0.6 d √N + 0.5 m) = {arrival_radius(base.n_agents, base.params.d):.1f} m",
            "n_agents": base.n_agents,
            "operators": base.operators,
            "n_min": base.n_min,
            "stranded": "live agent in a component of the network graph (proximity minus split-broken edges) "
            "that holds no pin",
            "duration_s": config.duration if config.duration is not None else _base(config.scenario).duration,
        },
        "runs": [
            {
                "i": i,
                "seed": by["proposed"][i]["seed"],
                "field_draws": fields[i][1],
                "obstacles": fields[i][0],
                **{
                    m: {k: v for k, v in by[m][i].items() if k not in ("i", "seed", "method")}
                    for m in METHODS
                },
            }
            for i in range(n)
        ],
        **summary,
        "paired": paired,
        "verdict": verdict(paired["proposed_vs_plain"]["stranded_any"]),
    }
    output = StudyOutput(results=results)
    from pinswarm.experiments import plots

    bounds = _base(config.scenario).to_dict()["world"]["bounds"]
    r_prime = _base(config.scenario).params.r_prime
    output.figures = {
        "fig_fragmentation.png": lambda p: plots.fragmentation_figure(
            p, summary, METHODS, LABELS, f"Fragmentation over {n} random obstacle fields and starts"
        ),
    }
    if examples:
        output.figures["fig_fragmentation_examples.png"] = lambda p: plots.fragmentation_examples(
            p,
            examples,
            bounds,
            r_prime,
            "Final positions and trajectories on the first fields (colour = group)",
        )
    output.report = fragmentation_report.report(results, LABELS, RATES, NEAR_GOAL)
    return output


study = Study(STUDY, scenario_for, measure, batch_key, build_tasks, analyse)
run = study.run_study
simulate = study.simulate  # one task alone (tests/engine/test_batched.py)
simulate_batch = study.simulate_batch


def verdict(d: dict) -> dict:
    diff, (lo, hi) = d["difference"], d["ci95"]
    if diff is None:
        word = "undetermined"
    elif hi < 0 and d["mcnemar_p"] < 0.05:
        word = "yes"
    elif diff < 0:
        word = "lower, but not significantly"
    elif diff == 0:
        word = "no difference"
    else:
        word = "no (higher)"
    return {
        "active_splitting_reduces_stranded_runs": word,
        "difference": diff,
        "ci95": [lo, hi],
        "mcnemar_p": d["mcnemar_p"],
    }


def headline(res: dict) -> list[str]:
    """The terminal's summary of the study."""
    lines: list[str] = []
    for m in ("proposed", "plain", "informed"):
        r = res[m]["rates"]
        lines.append(
            f"{m}: stranded runs {fmt(r['stranded_any']['rate'], 2)} "
            f"{fmt_ci(r['stranded_any']['ci95'], 2)}, "
            f"arrived {fmt(r['arrived']['rate'], 2)}, penetrated {fmt(r['penetrated']['rate'], 2)}"
        )
    v = res["verdict"]
    lines.append(
        f"active splitting reduces stranded runs vs plain: {v['active_splitting_reduces_stranded_runs']} "
        f"(Δ {fmt(v['difference'], 3)} {fmt_ci(v['ci95'], 3)}, McNemar p {fmt_p(v['mcnemar_p'])})"
    )
    return lines
