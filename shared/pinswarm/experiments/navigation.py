"""Study ``navigation``: the paper's §4.1 run (Figs 3-5) on the bundled ``paper-navigation`` scenario.

Run ``i`` uses the scenario seed ``seed + i`` (default ``seed``: the scenario's own, so run 0 is exactly
``pinswarm simulate paper-navigation``). The figures come from run 0:

* ``fig3_snapshots.png`` — the swarm at the start, at each split and at the end: edges, groups, pins,
  virtual nodes (each minimal group's pin estimate, eq 14), obstacles and the planned paths in force;
* ``fig4_connectivity_metric.png`` — eq 11 for every agent over time with the splits marked;
* ``fig5_minimal_group.png`` — the minimal group that came closest to an obstacle, over a window around
  that moment.

With ``--runs`` > 1 the numbers of every run (splits, groups, arrival, clearance) are summarised.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pinswarm.experiments import metrics, stats
from pinswarm.experiments.common import (
    PAPER_MODEL,
    PAPER_MODEL_NOTE,
    StudyOutput,
    fmt,
    fmt_ci,
    render_command,
    run_tasks,
    section,
)

STUDY = "navigation"
SCENARIO = "paper-navigation"
TRAIL_S = 12.0  # seconds of trail drawn behind each agent in the snapshots
FIG5_HALF_WINDOW_S = 5.0
FIG5_NEAR = 1.0  # m: a minimal group "passes" an obstacle when a member comes within r' + this
FIG5_SKIP_S = 2.0  # s: encounters in the first seconds of a minimal group (its split) are used last


@dataclass(frozen=True)
class Config:
    runs: int = 1
    seed: int | None = None  # None: the scenario's own seed
    duration: float | None = None
    scenario: str = SCENARIO

    def command(self, out: str | None = None) -> str:
        return render_command(
            STUDY,
            [
                ("--runs", self.runs),
                ("--seed", self.seed),
                ("--duration", self.duration),
                ("--scenario", None if self.scenario == SCENARIO else self.scenario),
                ("--out", out),
            ],
        )


@dataclass(frozen=True)
class Task:
    scenario: str
    i: int
    seed: int
    duration: float | None
    keep: bool


def base_seed(config: Config) -> int:
    if config.seed is not None:
        return int(config.seed)
    from pinswarm.scenario import load_scenario

    return int(load_scenario(config.scenario).seed)


def _scenario(task: Task):
    from pinswarm.scenario import load_scenario

    overrides: dict = {"seed": task.seed, **PAPER_MODEL}
    if task.duration is not None:
        overrides["world.duration"] = float(task.duration)
    return load_scenario(task.scenario, overrides=overrides)


def simulate(task: Task) -> dict:
    from pinswarm.engine import Engine

    scenario = _scenario(task)
    res = Engine(scenario).run()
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


def run(
    config: Config,
    *,
    jobs: int = 1,
    progress: bool = True,
    out: str | None = None,
    cluster: str | None = None,
) -> StudyOutput:
    seed0 = base_seed(config)
    tasks = [Task(config.scenario, i, seed0 + i, config.duration, keep=(i == 0)) for i in range(config.runs)]
    rows = run_tasks(simulate, tasks, jobs=jobs, desc=STUDY, progress=progress, cluster=cluster)
    return analyse(config, seed0, rows, out)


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


def analyse(config: Config, seed0: int, rows: list[dict], out: str | None) -> StudyOutput:
    from pinswarm.experiments import plots

    first = rows[0]
    a, events = first.pop("arrays"), first.pop("events")
    scenario = _scenario(Task(config.scenario, 0, seed0, config.duration, True))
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
    n = len(rows)
    results: dict = {
        "study": STUDY,
        "command": config.command(out),
        "config": {
            "runs": config.runs,
            "seed": seed0,
            "scenario": config.scenario,
            "duration": config.duration,
        },
        "paper": {
            "source": "Cabral, Givigi, Jardine, §4.1, Figs 3-5",
            "n_agents": 10,
            "operators": 3,
            "n_min": 3,
            "splits": 2,
            "fig5": "a minimal group of 4 agents (pin: agent 3) rearranges to pass an obstacle without "
            "splitting",
        },
        "scenario": {
            "name": scenario.name,
            "n_agents": scenario.n_agents,
            "operators": scenario.operators,
            "n_min": scenario.n_min,
            "duration": scenario.duration,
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
        "summary": {
            "splits": stats.describe([r["splits"] for r in rows], 1),
            "runs_with_two_splits": stats.rate([r["splits"] == 2 for r in rows]),
            "max_groups": stats.describe([r["max_groups"] for r in rows], 2),
            "arrived": stats.rate([r["arrived"] for r in rows]),
            "arrival_time": stats.describe(
                [np.nan if r["arrival_time"] is None else r["arrival_time"] for r in rows], 3
            ),
            "obstacle_penetrations": stats.describe([r["obstacle_penetrations"] for r in rows], 4),
            "runs_with_stranded": stats.rate([r["max_stranded"] > 0 for r in rows]),
            "min_obstacle_clearance": stats.describe(
                [
                    np.nan if r["min_obstacle_clearance"] is None else r["min_obstacle_clearance"]
                    for r in rows
                ],
                5,
            ),
        },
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
    output.report = report(results, n)
    return output


def report(res: dict, n: int) -> str:
    cmd = res["command"]
    r0 = res["run0"]
    sc = res["scenario"]
    name = sc.get("name", res["config"]["scenario"])
    own = res["config"]["scenario"] != SCENARIO  # the user's scenario, not the paper's §4.1 layout
    radius = r0.get("arrival_radius")
    within = f"within {fmt(radius, 1)} m" if radius is not None else "within the arrival radius"
    lines = [
        f"# navigation — {name}" if own else "# navigation — paper §4.1 (Figs 3–5)",
        "",
        PAPER_MODEL_NOTE,
        "",
        *(
            [
                f"This run is the scenario `{name}`, not the paper's §4.1 layout (`{SCENARIO}`): the paper "
                "column is the paper's own run, for reference only.",
                "",
            ]
            if own
            else []
        ),
        "Every number on this page is regenerated by the command above its section.",
        "",
        *section(f"Run 0 of {name} beside the paper" if own else "Run 0 beside the paper", cmd),
        "| | paper | here |",
        "|---|---|---|",
        f"| agents, operators, N_min | 10, 3, 3 | {sc['n_agents']}, {sc['operators']}, {sc['n_min']} |",
        f"| splits | 2 (Fig 3c, 3e) | {r0['splits']} at "
        + (
            ", ".join(f"{s['time']:.2f} s ({s['sizes'][0]} \\| {s['sizes'][1]})" for s in r0["split_events"])
            or "—"
        )
        + " |",
        f"| most groups at once | 3 | {r0['max_groups']} |",
        f"| smallest group | ≥ N_min | {r0['min_group_size']} |",
        f"| all agents {within} of the goal | yes | "
        + (
            f"yes, at {fmt(r0['arrival_time'], 2)} s"
            if r0["arrived"]
            else f"no: {fmt(r0.get('distance_left'), 2)} m left (group centre to goal)"
        )
        + " |",
        f"| obstacle penetrations (agent-ticks) | — | {r0['obstacle_penetrations']} |",
        f"| min clearance to an obstacle | — | {fmt(r0['min_obstacle_clearance'], 3)} m |",
        f"| most stranded agents (component without a pin) | — | {r0['max_stranded']} |",
        f"| most network components | — | {r0['components_max']} |",
    ]
    f5 = r0["fig5_minimal_group"]
    lines.append(
        "| Fig 5: minimal group passing an obstacle | 4 agents, pin 3 | "
        + (
            "none came within r' + 1 m of an obstacle"
            if f5 is None
            else f"group {f5['group']}: {len(f5['members'])} agents {f5['members']}, pin {f5['pin']}, "
            f"closest {fmt(f5['min_clearance'], 3)} m at {fmt(f5['closest_time'], 2)} s"
        )
        + " |"
    )
    if r0["splits"] != 2 and not own:
        lines += [
            "",
            f"The paper's run splits twice; this one splits {r0['splits']} time(s). The obstacle "
            f"layout of `{SCENARIO}` is the scenario's (the paper gives no coordinates).",
        ]
    if n > 1:
        s = res["summary"]
        lines += [
            "",
            *section(f"{n} runs (seeds {res['config']['seed']}…{res['config']['seed'] + n - 1})", cmd),
            "| measure | value [95 % CI] |",
            "|---|---|",
            f"| splits (mean) | {fmt(s['splits']['mean'], 2)} {fmt_ci(s['splits']['ci95'], 2)} |",
            f"| runs with exactly two splits | {s['runs_with_two_splits']['k']}/{n} "
            f"{fmt_ci(s['runs_with_two_splits']['ci95'], 2)} |",
            f"| most groups (mean) | {fmt(s['max_groups']['mean'], 2)} |",
            f"| goal reached | {s['arrived']['k']}/{n} {fmt_ci(s['arrived']['ci95'], 2)} |",
            f"| arrival time (mean, arrived runs) | {fmt(s['arrival_time']['mean'], 2)} s |",
            f"| runs with stranded agents | {s['runs_with_stranded']['k']}/{n} |",
            f"| obstacle penetrations (mean agent-ticks) | {fmt(s['obstacle_penetrations']['mean'], 2)} |",
        ]
    lines += [
        "",
        "## Figures (run 0)",
        "",
        "- `fig3_snapshots.png` — start, every split, end: edges, groups (colours), pins (stars), virtual "
        "nodes (the pin's own estimate, crosses), obstacles (grey; dotted: r' inflation of circles and "
        "walls), planned paths "
        "(dashed), broken edges (red dotted), the last 12 s of trail (Fig 3).",
        "- `fig4_connectivity_metric.png` — m_i of every agent, the threshold, the splits (red), and the "
        "time a minimal group exists (green) (Fig 4).",
        "- `fig5_minimal_group.png` — the minimal group that came closest to an obstacle (Fig 5).",
        "",
    ]
    return "\n".join(lines)
