"""Study ``navigation``: the paper's §4.1 run (Figs 3-5) on the bundled ``paper-navigation`` scenario, and
the distribution of its outcome over seeds, starts and split rules. The report is
:mod:`.navigation_report`.

Run ``i`` uses the scenario seed ``seed + i`` (default ``seed``: the scenario's own). Every seed is run
from the scenario's lattice start and from a random connected start in the same region (the paper's
agents start "in random positions"), under the literal paper model's split rule (``params.model =
"paper"``) and the default safe model's (splits only near obstacles, after the start settles; stuck
groups split; groups merge again). The figures come from run 0 from the scenario's own start under the
paper model, which is exactly ``pinswarm simulate paper-navigation --set params.model=paper``:

* ``fig3_snapshots.png`` — the swarm at the start, at each split and at the end: edges, groups, pins,
  virtual nodes (each minimal group's pin estimate, eq 14), obstacles and the planned paths in force;
* ``fig4_connectivity_metric.png`` — eq 11 for every agent over time with the splits marked;
* ``fig5_minimal_group.png`` — the minimal group that came closest to an obstacle, over a window around
  that moment.

Per run: splits (and their times and sizes), the most groups at once, arrival (every live agent within
the arrival radius of the goal) and its time, the closest approach to an obstacle, penetrations,
stranded agents. The runs of one start and model share a batched engine.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pinswarm.experiments import metrics, navigation_report, stats
from pinswarm.experiments.common import Study, StudyConfig, StudyOutput, fmt, omit_default
from pinswarm.experiments.defaults import NAVIGATION_RUNS

STUDY = "navigation"
SCENARIO = "paper-navigation"
STARTS = ("lattice", "random-connected")
MODELS = ("paper", "safe")  # the literal split rule first: the figures' model
MODEL_LABEL = {"paper": "literal paper model", "safe": "default (safe) model"}
PAPER_SPLITS = 2  # Fig 4: "two moments where the network is redesigned"
DEFAULT_RUNS = NAVIGATION_RUNS
TRAIL_S = 12.0  # seconds of trail drawn behind each agent in the snapshots
FIG5_HALF_WINDOW_S = 5.0
FIG5_NEAR = 1.0  # m: a minimal group "passes" an obstacle when a member comes within r' + this
FIG5_SKIP_S = 2.0  # s: encounters in the first seconds of a minimal group (its split) are used last


@dataclass(frozen=True)
class Config(StudyConfig):
    study = STUDY
    runs: int = DEFAULT_RUNS
    seed: int | None = None  # None: the scenario's own seed
    duration: float | None = None
    scenario: str = omit_default(SCENARIO)

    def announce(self) -> str:
        starts = starts_of(self.scenario)
        return (
            f"{STUDY}: {self.runs} seeds (--runs, default {DEFAULT_RUNS}) x {len(starts)} starts "
            f"({', '.join(starts)}) x {len(MODELS)} split rules ({', '.join(MODELS)}) = "
            f"{self.runs * len(starts) * len(MODELS)} simulations"
        )


@dataclass(frozen=True)
class Task:
    scenario: str
    i: int
    seed: int
    duration: float | None
    keep: bool
    start: str = "scenario"  # "scenario" (its own start), "lattice" or "random-connected"
    model: str = "paper"


def _base(name: str):
    from pinswarm.scenario import load_scenario

    return load_scenario(name)


def starts_of(name: str) -> tuple[str, ...]:
    """The starts a scenario is run from: lattice and random in its start region, or its own start
    (explicit positions have no region)."""
    return STARTS if "region" in _base(name).spec.get("agents", {}) else ("scenario",)


def base_seed(config: Config) -> int:
    if config.seed is not None:
        return int(config.seed)
    return int(_base(config.scenario).seed)


def scenario_for(task: Task):
    from pinswarm.scenario import load_scenario

    overrides: dict = {"seed": task.seed, "params.model": task.model}
    if task.duration is not None:
        overrides["world.duration"] = float(task.duration)
    if task.start != "scenario":
        overrides["agents.start"] = task.start
        if task.start != "lattice":
            overrides["agents.jitter"] = None
    return load_scenario(task.scenario, overrides=overrides)


_scenario = scenario_for


def batch_key(task: Task) -> tuple:
    """Runs of one start and model share a batch."""
    return (task.scenario, task.start, task.model, task.duration)


def measure(task: Task, scenario, res) -> dict:
    a, ev = res.arrays, res.events
    s = res.summary
    splits = [e for e in ev if e["kind"] == "split"]
    broken = metrics.broken_edges_by_row(ev, a["tick"])
    live = a["group"] >= 0
    comps = [
        metrics.graph_components(a["q"][k], live[k], scenario.params.r, broken[k])[0]
        for k in range(len(a["t"]))
    ]
    out = {
        "i": task.i,
        "seed": task.seed,
        "start": task.start,
        "model": task.model,
        "splits": len(splits),
        "split_times": [e["tick"] * scenario.dt for e in splits],
        "split_sizes": [[len(e["members"]), len(e["new_members"])] for e in splits],
        "max_groups": s["max_groups"],
        "min_group_size": s["min_group_size"],
        "n_min": s["n_min"],
        "arrived": s["arrival_time"] is not None,
        "arrival_time": s["arrival_time"],
        "max_final_distance_to_goal": s["max_final_distance_to_goal"],
        "distance_left": s.get("distance_left"),
        "arrival_radius": s["arrival_radius"],
        "min_obstacle_clearance": s["min_obstacle_clearance"],
        "obstacle_penetrations": s["obstacle_penetrations"],
        "max_stranded": s["max_stranded"],
        "components_max": int(max(comps)),
        "fragmented_events": sum(1 for e in ev if e["kind"] == "fragmented"),
        "no_path_plans": sum(1 for e in ev if e["kind"] == "plan" and e.get("status") not in ("ok", None)),
    }
    if task.keep:
        out["arrays"] = a
        out["events"] = ev
    return out


def build_tasks(config: Config) -> list[Task]:
    """Run 0 of the scenario's own start under the paper model first (the figures' run), then every seed
    from every start under every model."""
    seed0 = base_seed(config)
    own = _base(config.scenario).start
    tasks = []
    for start in starts_of(config.scenario):
        for model in MODELS:
            for i in range(config.runs):
                keep = i == 0 and model == "paper" and start in (own, "scenario")
                tasks.append(Task(config.scenario, i, seed0 + i, config.duration, keep, start, model))
    return tasks


# ------------------------------------------------------------------------------------ figure data


def _row_of(ticks: np.ndarray, tick: int) -> int:
    return int(min(np.searchsorted(ticks, tick), len(ticks) - 1))


def snapshot(
    a: dict,
    events: list[dict],
    scenario,
    row: int,
    broken_rows: list,
    title: str,
    trail_rows: int | None = None,
    trail_from: int = 0,
) -> dict:
    """Everything a snapshot panel draws at recorded row ``row``."""
    q, group, pin = a["q"][row], a["group"][row], a["pin"][row]
    live = group >= 0
    r = scenario.params.r
    edges = metrics.network_edges(q, live, r, broken_rows[row])
    allp = metrics.network_edges(q, live, r, None)
    bset = {tuple(e) for e in np.asarray(broken_rows[row]).reshape(-1, 2).tolist()}
    broken_visible = np.array([e for e in allp.tolist() if tuple(e) in bset], dtype=np.int64).reshape(-1, 2)
    tick = int(a["tick"][row])
    paths: dict[int, list] = {}
    for e in events:
        if e["kind"] == "plan" and e["tick"] <= tick and e.get("waypoints") and e.get("group") is not None:
            paths[int(e["group"])] = e["waypoints"]
    present = {int(g) for g in np.unique(group[live])}
    paths = {g: w for g, w in paths.items() if g in present}
    vn = []
    for g in present:
        members = group == g
        if a["minimal"][row][members].any():
            pins = np.flatnonzero(pin & members)
            if len(pins) and np.all(np.isfinite(a["q_vn"][row, pins[0]])):
                vn.append(a["q_vn"][row, pins[0]].tolist())
    start = trail_from if trail_rows is None else max(trail_from, row - trail_rows)
    step = max(1, (row - start) // 200)
    trail = a["q"][start : row + 1 : step]
    return {
        "q": q,
        "group": group,
        "pin": pin,
        "edges": edges,
        "broken_visible": broken_visible,
        "paths": paths,
        "vn": vn,
        "trail": trail,
        "title": title,
    }


def fig3_snapshots(a: dict, events: list[dict], scenario) -> list[dict]:
    ticks = a["tick"]
    broken_rows = metrics.broken_edges_by_row(events, ticks)
    trail_rows = int(round(TRAIL_S / (scenario.dt * scenario.record_every)))
    moments = [(0, "start")]
    for e in events:
        if e["kind"] == "split":
            moments.append(
                (_row_of(ticks, e["tick"]), f"split: {len(e['members'])} | {len(e['new_members'])} agents")
            )
    moments.append((len(ticks) - 1, "end"))
    return [
        snapshot(a, events, scenario, row, broken_rows, f"t = {a['t'][row]:.1f} s — {label}", trail_rows)
        for row, label in moments
    ]


def fig5_data(a: dict, events: list[dict], scenario) -> dict | None:
    """The minimal group that came closest to an obstacle, and snapshots around that moment."""
    obstacles = scenario.obstacles
    if not (obstacles.n_circles or obstacles.n_walls):
        return None
    group, minimal, q = a["group"], a["minimal"], a["q"]
    clearance = obstacles.clearance(q.reshape(-1, 2)).reshape(q.shape[:2])
    skip = int(round(FIG5_SKIP_S / (scenario.dt * scenario.record_every)))
    near = scenario.params.r_prime + FIG5_NEAR
    best = None
    for settle in (skip, 0):  # prefer an encounter after the group has settled; else any
        for g in np.unique(group[group >= 0]):
            rows = np.flatnonzero(((group == g) & minimal).any(axis=1))
            rows = rows[rows >= rows[0] + settle] if len(rows) else rows
            if not len(rows):
                continue
            cl = np.where((group[rows] == g), clearance[rows], np.inf).min(axis=1)
            k = int(np.argmin(cl))
            if cl[k] <= near and (best is None or cl[k] < best[2]):
                best = (int(g), rows, float(cl[k]), int(rows[k]))
        if best is not None:
            break
    if best is None:
        return None
    gid, rows, cl, closest = best
    half = int(round(FIG5_HALF_WINDOW_S / (scenario.dt * scenario.record_every)))
    lo = max(int(rows[0]), closest - half)
    hi = min(int(rows[-1]), closest + half)
    members = np.flatnonzero(group[closest] == gid)
    broken_rows = metrics.broken_edges_by_row(events, a["tick"])
    snaps = []
    for row, label in ((lo, "before"), (closest, "closest to the obstacle"), (hi, "after")):
        snap = snapshot(
            a, events, scenario, row, broken_rows, f"t = {a['t'][row]:.1f} s — {label}", trail_from=lo
        )
        # Draw only the minimal group's members.
        keep = np.zeros(len(snap["q"]), dtype=bool)
        keep[members] = True
        snap["group"] = np.where(keep, snap["group"], -1)
        snap["q"] = np.where(keep[:, None], snap["q"], np.nan)
        snap["pin"] = snap["pin"] & keep
        snap["edges"] = snap["edges"][keep[snap["edges"][:, 0]] & keep[snap["edges"][:, 1]]]
        snap["broken_visible"] = np.zeros((0, 2), dtype=np.int64)
        snap["paths"] = {g: w for g, w in snap["paths"].items() if g == gid}
        snap["trail"] = np.where(keep[None, :, None], snap["trail"], np.nan)
        snaps.append(snap)
    window = q[lo : hi + 1, members].reshape(-1, 2)
    pad = 1.5
    return {
        "group": gid,
        "members": members.tolist(),
        "pin": int(np.flatnonzero(a["pin"][closest] & (group[closest] == gid))[0])
        if (a["pin"][closest] & (group[closest] == gid)).any()
        else -1,
        "closest_time": float(a["t"][closest]),
        "min_clearance": cl,
        "window": [float(a["t"][lo]), float(a["t"][hi])],
        "window_box": [(window.min(axis=0) - pad).tolist(), (window.max(axis=0) + pad).tolist()],
        "snaps": snaps,
    }


# -------------------------------------------------------------------------------------------- analysis


def _summary(rows: list[dict], seed: int, key: tuple) -> dict:
    """The distribution of one (start, model) cell's outcome over its seeds."""
    bseed = study.bootstrap_seed
    counts: dict[str, int] = {}
    for r in rows:
        k = str(min(r["splits"], 3)) if r["splits"] < 3 else "3+"
        counts[k] = counts.get(k, 0) + 1
    return {
        "runs": len(rows),
        "splits": stats.describe([r["splits"] for r in rows], bseed(seed, *key, 1)),
        "splits_histogram": {k: counts.get(k, 0) for k in ("0", "1", "2", "3+")},
        "runs_with_paper_splits": stats.rate([r["splits"] == PAPER_SPLITS for r in rows]),
        "max_groups": stats.describe([r["max_groups"] for r in rows], bseed(seed, *key, 2)),
        "arrived": stats.rate([r["arrived"] for r in rows]),
        "arrival_time": stats.describe(
            [np.nan if r["arrival_time"] is None else r["arrival_time"] for r in rows], bseed(seed, *key, 3)
        ),
        "obstacle_penetrations": stats.describe(
            [r["obstacle_penetrations"] for r in rows], bseed(seed, *key, 4)
        ),
        "runs_with_penetration": stats.rate([r["obstacle_penetrations"] > 0 for r in rows]),
        "runs_with_stranded": stats.rate([r["max_stranded"] > 0 for r in rows]),
        "min_obstacle_clearance": stats.describe(
            [np.nan if r["min_obstacle_clearance"] is None else r["min_obstacle_clearance"] for r in rows],
            bseed(seed, *key, 5),
        ),
        "worst_obstacle_clearance": min(
            (r["min_obstacle_clearance"] for r in rows if r["min_obstacle_clearance"] is not None),
            default=None,
        ),
    }


def analyse(config: Config, rows: list[dict], out: str | None) -> StudyOutput:
    from pinswarm.experiments import plots

    seed0 = base_seed(config)
    first = next(r for r in rows if "arrays" in r)
    a, events = first.pop("arrays"), first.pop("events")
    scenario = scenario_for(
        Task(config.scenario, 0, seed0, config.duration, True, first["start"], first["model"])
    )
    sd = scenario.to_dict()
    splits = [e for e in events if e["kind"] == "split"]
    split_info = [
        {
            "tick": e["tick"],
            "time": e["tick"] * scenario.dt,
            "group": e["group"],
            "new_group": e["new_group"],
            "sizes": [len(e["members"]), len(e["new_members"])],
            "members": e["members"],
            "new_members": e["new_members"],
            "broken_edges": e["broken_edges"],
            "trigger_metric": e.get("trigger_metric"),
        }
        for e in splits
    ]
    f5 = fig5_data(a, events, scenario)
    starts = starts_of(config.scenario)
    cells = {
        start: {
            model: sorted(
                (r for r in rows if r["start"] == start and r["model"] == model), key=lambda r: r["i"]
            )
            for model in MODELS
        }
        for start in starts
    }
    summary = {
        start: {model: _summary(cells[start][model], seed0, (si, mi)) for mi, model in enumerate(MODELS)}
        for si, start in enumerate(starts)
    }
    results: dict = {
        "study": STUDY,
        "command": config.command(out),
        "config": {
            "runs": config.runs,
            "seed": seed0,
            "scenario": config.scenario,
            "duration": config.duration,
            "starts": list(starts),
            "models": list(MODELS),
        },
        "paper": {
            "source": "Cabral, Givigi, Jardine, §4.1, Figs 3-5",
            "n_agents": 10,
            "operators": 3,
            "n_min": 3,
            "start": "random positions, connected within r",
            "splits": PAPER_SPLITS,
            "fig5": "a minimal group of 4 agents (pin: agent 3) rearranges to pass an obstacle without "
            "splitting",
        },
        "scenario": {
            "name": scenario.name,
            "n_agents": scenario.n_agents,
            "operators": scenario.operators,
            "n_min": scenario.n_min,
            "duration": scenario.duration,
            "start": _base(config.scenario).start,
            "obstacles": sd["obstacles"],
            "goal": list(scenario.goal),
        },
        "run0": {
            **{k: v for k, v in first.items() if k not in ("i",)},
            "split_events": split_info,
            "fig5_minimal_group": None
            if f5 is None
            else {k: f5[k] for k in ("group", "members", "pin", "closest_time", "min_clearance", "window")},
        },
        "runs": rows,
        "summary": summary,
        "paper_splits": paper_splits(summary),
    }
    snaps = fig3_snapshots(a, events, scenario)
    thr = scenario.params.connectivity_threshold
    name = scenario.name
    output = StudyOutput(results=results)
    output.figures = {
        "fig3_snapshots.png": lambda p: plots.snapshots_figure(
            p,
            snaps,
            sd["obstacles"],
            sd["world"]["bounds"],
            scenario.goal,
            scenario.params.r_prime,
            f"{name} (seed {seed0}): {scenario.n_agents} agents, {scenario.operators} operators, "
            f"N_min = {scenario.n_min} (Fig 3)",
        ),
        "fig4_connectivity_metric.png": lambda p: plots.metric_figure(
            p,
            a["t"],
            a["metric"],
            thr,
            split_info,
            a["minimal"],
            f"Connectivity metric (eq 11) of every agent, {name} seed {seed0}; red lines: splits (Fig 4)",
        ),
        "fig5_minimal_group.png": lambda p: plots.minimal_group_figure(
            p,
            f5,
            sd["obstacles"],
            scenario.params.r_prime,
            "Minimal group passing an obstacle (Fig 5)"
            if f5 is None
            else f"Minimal group {f5['group']} ({len(f5['members'])} agents, N_min = {scenario.n_min}, pin "
            f"{f5['pin']}) passing an obstacle, {f5['window'][0]:.1f}–{f5['window'][1]:.1f} s (Fig 5)",
        ),
    }
    output.report = navigation_report.report(results, MODEL_LABEL, PAPER_SPLITS, SCENARIO)
    return output


study = Study(STUDY, scenario_for, measure, batch_key, build_tasks, analyse)
run = study.run_study
simulate = study.simulate


def paper_splits(summary: dict) -> dict:
    """Which start (under each split rule) gives the paper's two splits, and how often."""
    out = {}
    for model in MODELS:
        rates = {start: summary[start][model]["runs_with_paper_splits"] for start in summary}
        best = max(rates, key=lambda s: (rates[s]["k"], -list(rates).index(s)))
        out[model] = {"most_often": best if rates[best]["k"] else None, "rates": rates}
    return out


def headline(res: dict) -> list[str]:
    """The terminal's summary: run 0, then each start and split rule over the seeds."""
    r0 = res["run0"]
    lines = [
        f"run 0 ({r0['start']}, {r0['model']} model): splits {r0['splits']} at "
        f"{[round(t, 2) for t in r0['split_times']]} s, max groups {r0['max_groups']}, "
        + (
            f"arrived at {fmt(r0['arrival_time'], 2)} s"
            if r0["arrival_time"] is not None
            else f"did NOT arrive ({fmt(r0.get('distance_left'), 2)} m left, group centre to goal)"
        )
        + f", penetrations {r0['obstacle_penetrations']} agent-ticks"
    ]
    for start, by_model in res["summary"].items():
        for model, s in by_model.items():
            two = s["runs_with_paper_splits"]
            lines.append(
                f"{start}, {model}: two splits in {two['k']}/{two['n']}, arrived {s['arrived']['k']}/"
                f"{s['arrived']['n']}, min clearance {fmt(s['worst_obstacle_clearance'], 3)} m"
            )
    return lines
