"""Study ``missions``: a mission benchmark on maps nobody tuned (issue 11), three models side by side.

Mission ``i`` is drawn by :func:`pinswarm.experiments.mission_maps.generate` from the seed
``iteration_seed(seed, "missions", i)``; its family, swarm size, operators and start kind come from a
fixed design (:func:`design`): the families cycle fastest, then N in {10, 20, 40, 60}, the start kind
and the operators (1-4), so that every 32 · (families) missions hold each (family, N, start,
operators) once. Every model runs the same map from the same start:

* ``safe`` — the project's default (``params.model = "safe"``: the safety filter on every agent's input,
  split pairs keep their repulsion), the paper's method otherwise (active splitting, pins, operators);
* ``paper`` — the literal paper model (``params.model = "paper"``), the same method;
* ``informed`` — informed flocking, Olfati-Saber's classic: every agent gets the navigation term
  (``control.informed = true``) towards the current waypoint of one operator's path, no splitting,
  with the literal model (``params.model = "paper"``).

Measures per run (:func:`measure`): arrival (every live agent within the mission's arrival radius
``max(2 m, 0.6·d·√N + 0.5 m)`` of the goal at some recorded tick) and its time; the run summary's safety
figures (closest approach of two agents, obstacle clearance, agent-ticks below ``d_safe``, penetrations
and their depth, wall crossings, safety-filter activity); splits and spurious splits
(:func:`spurious_splits`: a split decided when no obstacle surface lay within 2r of any agent of the
group being split); stranded agents; operators used (most groups at once); live agents outside the
map's bounds (nothing stops them there: the bounds limit the planner, not the agents).

The analysis (Wilson intervals, McNemar tests, tables) is :mod:`.missions_report`; the figures are in
:mod:`.plots`.
"""

from __future__ import annotations

import copy
import itertools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pinswarm.experiments.common import (
    StudyConfig,
    StudyOutput,
    iteration_seed,
    render_command,
    run_batches,
    run_tasks,
)
from pinswarm.experiments.defaults import (  # QUICK_MISSIONS: re-exported
    DEFAULT_INFORMED,
    DEFAULT_MISSIONS,
    MISSION_MODELS,
    QUICK_MISSIONS,  # noqa: F401
)
from pinswarm.experiments.mission_maps import (
    DURATION_CAP,
    DURATION_MIN,
    DURATION_STEP,
    FAMILIES,
    MAX_OPERATORS,
    RECORD_EVERY,
    SIZES,
    SLACK,
    SPEED,
    START_KINDS,
    Mission,
    generate,
)
from pinswarm.experiments.missions_report import (
    block,
    derived,
    figure_panels,
    figure_writer,
    paired,
    report,
    runs_csv,
)
from pinswarm.experiments.missions_report import bootstrap_seed as bseed

STUDY = "missions"
MODELS = MISSION_MODELS
MODEL_SETTINGS = {
    "safe": {"params": {"model": "safe"}, "control": {"split": True, "informed": False}},
    "paper": {"params": {"model": "paper"}, "control": {"split": True, "informed": False}},
    "informed": {"params": {"model": "paper"}, "control": {"split": False, "informed": True}},
}
LABELS = {
    "safe": "safe default",
    "paper": "literal paper model",
    "informed": "informed flocking",
}
QUICK_N = 10
QUICK_DURATION_CAP = 60.0  # s: the smoke set's missions are cut to this
EXAMPLES_PER_FAMILY = 4  # missions per family drawn in its figure
TRAIL_POINTS = 150  # recorded rows kept per agent for a figure's trajectory
SPURIOUS_FACTOR = 2.0  # a split with no obstacle within this many r of its group is spurious
AGENT_ROW_BUDGET = 4_000_000  # agent-rows recorded per batch (memory bound on a worker)


@dataclass(frozen=True)
class Config(StudyConfig):
    study = STUDY
    runs: int = DEFAULT_MISSIONS  # missions (each is run under every model)
    seed: int = 0
    models: tuple[str, ...] = MODELS
    families: tuple[str, ...] = FAMILIES
    quick: bool = False
    informed_runs: int | None = DEFAULT_INFORMED  # informed flocking on the first this many; None: all

    def __post_init__(self) -> None:
        if self.runs < 1:
            raise ValueError("runs must be >= 1")
        for m in self.models:
            if m not in MODELS:
                raise ValueError(f"unknown model {m!r}")
        for f in self.families:
            if f not in FAMILIES:
                raise ValueError(f"unknown family {f!r}")

    def announce(self) -> str:
        informed = "informed" in self.models and (self.informed_runs or 0) < self.runs
        extra = f" (informed flocking on the first {self.informed_runs})" if informed else ""
        return (
            f"{STUDY}: {self.runs} missions ({', '.join(self.families)}) x {len(self.models)} models "
            f"({', '.join(self.models)}){extra}" + (" --quick" if self.quick else "")
        )

    def command(self, out: str | None = None) -> str:
        """The flags in the missions CLI's order; a default set of models or families is left out."""
        return render_command(
            STUDY,
            [
                ("--quick", self.quick),
                ("--runs", self.runs),
                ("--seed", self.seed),
                ("--models", None if tuple(self.models) == MODELS else list(self.models)),
                ("--families", None if tuple(self.families) == FAMILIES else list(self.families)),
                (
                    "--informed-runs",
                    None
                    if "informed" not in self.models or (self.informed_runs or 0) >= self.runs
                    else self.informed_runs,
                ),
                ("--out", out),
            ],
        )


@dataclass(frozen=True)
class Design:
    """Mission ``i`` of the study: what :func:`generate` draws it from."""

    i: int
    family: str
    n_agents: int
    operators: int
    start: str
    seed: int


def design(config: Config) -> list[Design]:
    """The missions of a study: a full factorial cycle (module docstring); the quick set has N = 10."""
    fams = tuple(config.families)
    out = []
    for i in range(config.runs):
        seed = iteration_seed(config.seed, STUDY, i)
        f = fams[i % len(fams)]
        if config.quick:
            out.append(Design(i, f, QUICK_N, 2 + i % 2, START_KINDS[i % 2], seed))
            continue
        j = i // len(fams)
        n = SIZES[j % len(SIZES)]
        start = START_KINDS[(j // len(SIZES)) % len(START_KINDS)]
        operators = 1 + (j + j // (len(SIZES) * len(START_KINDS))) % 4
        out.append(Design(i, f, n, operators, start, seed))
    return out


def make_mission(d: Design) -> Mission:
    """Worker: generate mission ``d`` (deterministic in ``d``)."""
    return generate(d.family, d.n_agents, d.operators, d.start, d.seed)


# ---------------------------------------------------------------------------------------------- runs


@dataclass(frozen=True)
class Task:
    i: int
    model: str
    family: str
    n_agents: int
    duration: float
    radius: float  # arrival radius (m)
    scenario: dict  # the mission's scenario mapping (model settings not yet applied)
    keep: bool  # keep a thinned trajectory for the family figure
    chunk: int = 0  # batch chunk among tasks with the same key (memory bound)


def mission_duration(mission: Mission, quick: bool) -> float:
    return min(mission.duration, QUICK_DURATION_CAP) if quick else mission.duration


def scenario_spec(mission_scenario: dict, model: str, duration: float, name: str) -> dict:
    """The mission's scenario mapping under ``model`` with the run's duration."""
    spec = copy.deepcopy(mission_scenario)
    settings = MODEL_SETTINGS[model]
    spec["params"] = {**spec.get("params", {}), **settings["params"]}
    spec["control"] = {**spec.get("control", {}), **settings["control"]}
    spec["world"] = {**spec["world"], "duration": float(duration)}
    spec["scenario"] = {**spec.get("scenario", {}), "name": name}
    return spec


def scenario_for(task: Task):
    from pinswarm.scenario import parse_scenario

    spec = scenario_spec(task.scenario, task.model, task.duration, f"missions-{task.i}-{task.model}")
    return parse_scenario(spec, source=f"<missions:{task.i}:{task.model}>")


def simulate_batch(tasks: list[Task]) -> list[dict]:
    """Run tasks of one model, swarm size and duration together in a batched engine."""
    from pinswarm.experiments.common import simulate_in_batch

    return simulate_in_batch(tasks, scenario_for, measure)


def batch_key(task: Task) -> tuple:
    """Runs that can share a batch: one model (params, informed flag), one N, one duration."""
    return (task.model, task.n_agents, task.duration, task.chunk)


def build_tasks(config: Config, missions: list[Mission]) -> list[Task]:
    per_family: dict[str, int] = {}
    tasks = []
    counters: dict[tuple, int] = {}
    for i, m in enumerate(missions):
        rank = per_family.get(m.spec.family, 0)
        per_family[m.spec.family] = rank + 1
        duration = mission_duration(m, config.quick)
        rows = math.ceil(duration / (m.scenario["world"]["dt"] * m.scenario["world"]["record_every"])) + 1
        per_batch = max(1, AGENT_ROW_BUDGET // (m.spec.n_agents * rows))
        for model in config.models:
            if model == "informed" and config.informed_runs is not None and i >= config.informed_runs:
                continue
            key = (model, m.spec.n_agents, duration)
            count = counters.get(key, 0)
            counters[key] = count + 1
            tasks.append(
                Task(
                    i=i,
                    model=model,
                    family=m.spec.family,
                    n_agents=m.spec.n_agents,
                    duration=duration,
                    radius=m.arrival_radius,
                    scenario=m.scenario,
                    keep=rank < EXAMPLES_PER_FAMILY,
                    chunk=count // per_batch,
                )
            )
    return tasks


def run(
    config: Config,
    *,
    jobs: int = 1,
    progress: bool = True,
    out: str | None = None,
    cluster: str | None = None,
) -> StudyOutput:
    designs = design(config)
    missions = run_tasks(
        make_mission, designs, jobs=jobs, desc=f"{STUDY} maps", progress=progress, cluster=cluster
    )
    tasks = build_tasks(config, missions)
    rows = run_batches(
        simulate_batch, tasks, key=batch_key, jobs=jobs, desc=STUDY, progress=progress, cluster=cluster
    )
    return analyse(config, designs, missions, rows, out)


def analyse(config: Config, designs, missions, rows: list[dict], out: str | None) -> StudyOutput:
    """The results document (per family, overall, paired), the figures and the report."""
    models = tuple(config.models)
    fams = [f for f in FAMILIES if f in config.families]
    by_model: dict[str, dict[int, dict]] = {m: {} for m in models}
    figure_data: dict[int, dict] = {}
    for r in rows:
        keep = {k: r.pop(k) for k in ("trail", "final_q", "final_group", "failed") if k in r}
        if keep:
            figure_data.setdefault(r["i"], {})[r["model"]] = keep
        by_model[r["model"]][r["i"]] = derived(r)
    mission_rows = []
    for d, m in zip(designs, missions, strict=True):
        sc = m.scenario
        mission_rows.append(
            {
                "i": d.i,
                "family": d.family,
                "n_agents": d.n_agents,
                "operators": d.operators,
                "start": d.start,
                "mission_seed": d.seed,
                "scenario_seed": int(sc["seed"]),
                "draws": m.draws,
                "route_length": m.route_length,
                "duration": mission_duration(m, config.quick),
                "arrival_radius": m.arrival_radius,
                "circles": len(sc["obstacles"]["circle"]),
                "walls": len(sc["obstacles"]["wall"]),
                "info": m.info,
                "scenario": sc,
            }
        )
    fam_of = {mr["i"]: mr["family"] for mr in mission_rows}
    n_of = {mr["i"]: mr["n_agents"] for mr in mission_rows}

    def select(model: str, pred) -> list[dict]:
        return [r for i, r in sorted(by_model[model].items()) if pred(i)]

    summary: dict = {"overall": {}, "by_family": {}, "by_size": {}}
    for mi, model in enumerate(models):
        summary["overall"][model] = block(select(model, lambda i: True), bseed(config.seed, mi))
    for fi, fam in enumerate(fams):
        summary["by_family"][fam] = {
            model: block(select(model, lambda i, f=fam: fam_of[i] == f), bseed(config.seed, mi, "f", fi))
            for mi, model in enumerate(models)
        }
    for n in sorted({mr["n_agents"] for mr in mission_rows}):
        summary["by_size"][str(n)] = {
            model: block(select(model, lambda i, n=n: n_of[i] == n), bseed(config.seed, mi, "n", n))
            for mi, model in enumerate(models)
        }
    comparisons: dict = {"overall": {}, "by_family": {f: {} for f in fams}}
    for pi, (a, b) in enumerate(itertools.combinations(models, 2)):
        key = f"{a}_vs_{b}"
        comparisons["overall"][key] = paired(by_model[a], by_model[b], bseed(config.seed, "p", pi))
        for fi, fam in enumerate(fams):
            sel_a = {i: r for i, r in by_model[a].items() if fam_of[i] == fam}
            sel_b = {i: r for i, r in by_model[b].items() if fam_of[i] == fam}
            comparisons["by_family"][fam][key] = paired(sel_a, sel_b, bseed(config.seed, "p", pi, fi))
    runs = []
    for mr in mission_rows:
        i = mr["i"]
        runs.append(
            {
                **{k: v for k, v in mr.items() if k not in ("info", "scenario")},
                **{m: by_model[m][i] for m in models if i in by_model[m]},
            }
        )
    informed_missions = len(by_model.get("informed", {}))
    results = {
        "study": STUDY,
        "command": config.command(out),
        "config": {
            "runs": config.runs,
            "seed": config.seed,
            "models": list(models),
            "families": fams,
            "quick": config.quick,
            "informed_runs": config.informed_runs,
        },
        "protocol": {
            "models": {
                m: {"label": LABELS[m], **MODEL_SETTINGS[m]["params"], **MODEL_SETTINGS[m]["control"]}
                for m in models
            },
            "design": "mission i: family = families[i mod F]; j = i div F: N = sizes[j mod 4], start = "
            "start_kinds[(j div 4) mod 2], operators = 1 + (j + j div 8) mod 4",
            "sizes": list(SIZES),
            "start_kinds": list(START_KINDS),
            "max_operators": MAX_OPERATORS,
            "duration": {
                "speed_m_s": SPEED,
                "slack_s": SLACK,
                "step_s": DURATION_STEP,
                "min_s": DURATION_MIN,
                "cap_s": DURATION_CAP,
                "quick_cap_s": QUICK_DURATION_CAP if config.quick else None,
            },
            "arrival": "every live agent within max(2 m, 0.6 d sqrt(N) + 0.5 m) of the goal at a "
            "recorded tick",
            "spurious_split": f"no obstacle surface within {SPURIOUS_FACTOR:g} r of any agent of the group "
            "being split, at the recorded tick the monitor decided on",
            "recorded_every_ticks": RECORD_EVERY,
            "informed_missions": informed_missions,
        },
        "missions": [{k: v for k, v in mr.items()} for mr in mission_rows],
        "runs": runs,
        "summary": summary,
        "paired": comparisons,
    }
    output = StudyOutput(results=results)
    output.report = report(results, LABELS)
    output.figures = {"runs.csv": lambda p: Path(p).write_text(runs_csv(results))}
    for fam in fams:
        panels = figure_panels(fam, results, by_model, figure_data, models)
        if panels:
            output.figures[f"fig_{fam}.png"] = figure_writer(panels, models, LABELS, fam, len(panels))
    return output


# ----------------------------------------------------------------------------------------- measures


def arrival_row(q: np.ndarray, live: np.ndarray, goal, radius: float) -> int | None:
    """First recorded row at which every live agent lies within ``radius`` of ``goal`` (None if never;
    a row without live agents does not count)."""
    dist = np.linalg.norm(np.asarray(q, dtype=float) - np.asarray(goal, dtype=float), axis=-1)
    ok = np.all((dist <= radius) | ~live, axis=1) & live.any(axis=1)
    rows = np.flatnonzero(ok)
    return int(rows[0]) if len(rows) else None


def spurious_splits(
    splits: list[dict], ticks: np.ndarray, q: np.ndarray, obstacles, r: float, factor: float = SPURIOUS_FACTOR
) -> list[dict]:
    """For each ``split`` event: the group being split (``members`` + ``new_members``), the recorded row
    of the state the monitor decided on (tick − 1: a split decided on tick k takes effect at k + 1; the
    last recorded row at or before it), the nearest obstacle surface to any agent of that group, and
    ``spurious`` = no obstacle surface within ``factor · r`` of any of them."""
    out = []
    ticks = np.asarray(ticks)
    for e in splits:
        decided = int(e["tick"]) - 1
        row = int(max(0, np.searchsorted(ticks, decided, side="right") - 1))
        agents = np.asarray(list(e["members"]) + list(e["new_members"]), dtype=np.int64)
        if obstacles.n_circles or obstacles.n_walls:
            nearest = float(obstacles.clearance(np.asarray(q)[row, agents]).min())
        else:
            nearest = math.inf
        out.append(
            {
                "tick": int(e["tick"]),
                "row_tick": int(ticks[row]),
                "sizes": [len(e["members"]), len(e["new_members"])],
                "nearest_obstacle": nearest if math.isfinite(nearest) else None,
                "spurious": not nearest <= factor * r,
                "centroid": np.asarray(q)[row, agents].mean(axis=0).tolist(),
            }
        )
    return out


def _thin(a: np.ndarray, points: int) -> np.ndarray:
    step = max(1, math.ceil(len(a) / points))
    idx = np.unique(np.append(np.arange(0, len(a), step), len(a) - 1))
    return a[idx]


def measure(task: Task, scenario, res) -> dict:
    """The study's measures of one finished run (a flat row of the CSV, plus the figure data if kept)."""
    a, ev, s = res.arrays, res.events, res.summary
    q, t = a["q"], a["t"]
    live = a["group"] >= 0
    r = scenario.params.r
    row = arrival_row(q, live, scenario.goal, task.radius)
    splits = spurious_splits([e for e in ev if e["kind"] == "split"], a["tick"], q, scenario.obstacles, r)
    final_dist = np.linalg.norm(q[-1] - np.asarray(scenario.goal), axis=1)
    b = scenario.bounds
    off = live & ((q[..., 0] < b.xmin) | (q[..., 0] > b.xmax) | (q[..., 1] < b.ymin) | (q[..., 1] > b.ymax))
    final_live = live[-1]
    penetrations = int(s["obstacle_penetrations"])
    crossings = int(s["wall_crossings"])
    out = {
        "i": task.i,
        "model": task.model,
        "seed": int(scenario.seed),
        "arrived": row is not None,
        "time_to_goal": float(t[row]) if row is not None else None,
        "at_goal_final": bool(final_live.any() and np.all(final_dist[final_live] <= task.radius)),
        "max_final_distance": float(final_dist[final_live].max()) if final_live.any() else None,
        "min_separation": s["min_separation"],
        "min_separation_tick": s["min_separation_tick"],
        "min_clearance": s["min_obstacle_clearance"],
        "min_clearance_obstacle": s["min_clearance_obstacle"],
        "agent_ticks_below_d_safe": int(s["agent_ticks_below_d_safe"]),
        "collided": bool(s["collision"]),
        "obstacle_penetrations": penetrations,
        "max_penetration_depth": float(s["max_penetration_depth"]),
        "wall_crossings": crossings,
        "penetrated": penetrations > 0 or crossings > 0,
        "unsafe": bool(s["unsafe"]),
        "safety_filter_agent_ticks": int(s["safety_filter_agent_ticks"]),
        "safety_infeasible_agent_ticks": int(s["safety_infeasible_agent_ticks"]),
        "splits": len(splits),
        "spurious_splits": sum(1 for x in splits if x["spurious"]),
        "stranded_max": int(s["max_stranded"]),
        "stranded_final": int(a["stranded"][-1].sum()),
        "operators_used": int(s["max_groups"]),
        "off_map_max": int(off.sum(axis=1).max()),
        "off_map_final": int(off[-1].sum()),
        "split_events": splits,
    }
    if task.keep:
        out["trail"] = _thin(q, TRAIL_POINTS)
        out["final_q"] = q[-1]
        out["final_group"] = a["group"][-1]
        out["failed"] = ~final_live
    return out


def headline(res: dict) -> list[str]:
    """The terminal's summary: arrival and safety per model."""
    from pinswarm.experiments.common import fmt, fmt_ci

    lines: list[str] = []
    overall = res["summary"]["overall"]
    for m, b in overall.items():
        r = b["rates"]
        lines.append(
            f"{m}: arrived {r['arrived']['k']}/{r['arrived']['n']} {fmt_ci(r['arrived']['ci95'], 2)}, "
            f"safe runs {r['safe_run']['k']}/{r['safe_run']['n']}, collisions {r['collided']['k']}, "
            f"penetrations {r['penetrated']['k']}, spurious splits "
            f"{fmt(b['measures']['spurious_splits']['total'], 0)}"
        )
    return lines
