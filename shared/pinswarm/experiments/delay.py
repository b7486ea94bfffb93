"""Study ``delay``: does a minimal group keep together and on track when the link delay Δt grows?

The paper claims (§3.4, §5) that the virtual node (eq 14: each agent's estimate of the centre from states
h_ij Δt old) and the cohesion term (eq 15) let a minimal group tolerate communication delay. Here the
link delay c = Δt/dt ticks is swept over ``delays`` (``Scenario.replace(delay_ticks=c)``, the same as
``world.comm_delay = c dt``; c = 0 uses the exact centre, eq 13) on ``paper-pin-selection`` (9 agents, one
minimal group tracking waypoints 1 m apart, Gramian pin), ``runs`` random starts per delay, the same
starts at every delay (paired). With the ablation, every run is repeated with the cohesion term switched
off (c1_vn = c2_vn = 1e-9: the schema requires positive gains; the pin still steers its virtual-node
estimate).

Measures per run: tracking RMS error (centroid − current waypoint), the group's spread (mean and max
distance of members to its centre), the share of ticks its network graph is connected, the most
network components, the closest approach of two agents, the error of the agents' own virtual-node
estimates, the waypoints reached, the centroid's progress towards the goal and the mean pin effort.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pinswarm.experiments import delay_report, metrics, stats
from pinswarm.experiments.common import (
    PAPER_MODEL,
    Study,
    StudyConfig,
    StudyOutput,
    fmt,
    iteration_seed,
    omit_default,
)

STUDY = "delay"
SCENARIO = "paper-pin-selection"
DELAYS = (0, 1, 2, 5, 10, 20)
OFF_GAIN = 1e-9
CONDITIONS = ("cohesion", "no_cohesion")
MEASURES = {
    "rms_error": "RMS tracking error [m]",
    "spread_mean": "mean distance to the group centre [m]",
    "spread_max": "largest distance to the group centre [m]",
    "connected_fraction": "share of ticks the group is connected",
    "components_max": "most network components",
    "min_pair_distance": "closest two agents came [m]",
    "vn_error_mean": "virtual-node estimate error [m]",
    "waypoints_reached": "waypoints reached",
    "progress": "centroid progress towards the last waypoint [m]",
    "pin_effort": "mean pin effort ‖u_pin‖ [m/s²]",
}


@dataclass(frozen=True)
class Config(StudyConfig):
    study = STUDY
    runs: int = 30
    seed: int = 0
    delays: tuple[int, ...] = DELAYS
    duration: float | None = None
    scenario: str = omit_default(SCENARIO)
    ablation: bool = field(default=True, metadata={"flag": "--no-ablation", "negate": True})

    def announce(self) -> str:
        conds = len(CONDITIONS) if self.ablation else 1
        return (
            f"{STUDY}: {self.runs} starts x {len(self.delays)} delays x {conds} condition(s) = "
            f"{self.runs * len(self.delays) * conds} simulations"
            + ("" if self.ablation else " (--no-ablation)")
        )


@dataclass(frozen=True)
class Task:
    scenario: str
    i: int
    seed: int
    delay: int
    condition: str
    duration: float | None
    series: bool


def scenario_for(task: Task):
    from pinswarm.scenario import load_scenario

    overrides: dict = {"seed": task.seed, **PAPER_MODEL}
    if task.duration is not None:
        overrides["world.duration"] = float(task.duration)
    sc = load_scenario(task.scenario, overrides=overrides)
    changes: dict = {"delay_ticks": task.delay}
    if task.condition == "no_cohesion":
        changes["params"] = {"c1_vn": OFF_GAIN, "c2_vn": OFF_GAIN}
    return sc.replace(**changes)


def batch_key(task: Task) -> tuple:
    """Tasks that may share a batch: one scenario, delay, condition and duration."""
    return (task.scenario, task.delay, task.condition, task.duration)


def measure(task: Task, sc, res) -> dict:
    """The study's measures of one finished run."""
    from pinswarm.experiments.pin_selection import _waypoint_index, fingerprint

    a = res.arrays
    err = metrics.tracking_error(a)
    sp_mean, sp_max = metrics.spread(a)
    vn_err = metrics.vn_estimate_error(a)
    live = a["group"] >= 0
    r = sc.params.r
    comps = np.array([metrics.graph_components(a["q"][k], live[k], r)[0] for k in range(len(a["t"]))])
    q = a["q"]
    iu = np.triu_indices(q.shape[1], k=1)
    pair = np.linalg.norm(q[:, iu[0]] - q[:, iu[1]], axis=2).min(axis=1)
    finite = bool(np.all(np.isfinite(q)))
    out = {
        "i": task.i,
        "seed": task.seed,
        "delay": task.delay,
        "condition": task.condition,
        "start": fingerprint(np.asarray(sc.initial_q)),
        "delay_ticks": sc.delay_ticks,
        "rms_error": metrics.rms(err),
        "spread_mean": float(np.nanmean(sp_mean)),
        "spread_max": float(np.nanmax(sp_max)),
        "connected_fraction": float(np.mean(comps == 1)),
        "components_max": int(comps.max()),
        "min_pair_distance": float(pair.min()),
        "vn_error_mean": float(np.nanmean(vn_err)) if np.isfinite(vn_err).any() else float("nan"),
        "waypoints_reached": int(_waypoint_index(a, sc)),
        "progress": metrics.centroid_progress(a, sc.goal),
        "pin_effort": float(np.nanmean(metrics.pin_effort(a))),
        "finite": finite,
    }
    if task.series:
        c = metrics.pin_group_centroid(a)
        goal = np.asarray(sc.goal, dtype=float)
        prog = np.linalg.norm(goal - c[0]) - np.linalg.norm(goal - c, axis=1)
        out["series"] = {"t": a["t"], "error": err, "progress": prog, "spread": sp_mean, "vn_error": vn_err}
    return out


def build_tasks(config: Config) -> list[Task]:
    conds = CONDITIONS if config.ablation else CONDITIONS[:1]
    return [
        Task(
            config.scenario,
            i,
            iteration_seed(config.seed, STUDY, i),
            d,
            c,
            config.duration,
            series=(i == 0 and c == "cohesion"),
        )
        for i in range(config.runs)
        for c in conds
        for d in config.delays
    ]


def analyse(config: Config, rows: list[dict], out: str | None) -> StudyOutput:
    conds = CONDITIONS if config.ablation else CONDITIONS[:1]
    n = config.runs
    delays = list(config.delays)
    table = {
        c: {
            d: sorted((r for r in rows if r["condition"] == c and r["delay"] == d), key=lambda r: r["i"])
            for d in delays
        }
        for c in conds
    }
    ref = table[conds[0]][delays[0]]
    for c in conds:
        for d in delays:
            for a, b in zip(ref, table[c][d], strict=True):
                if a["start"] != b["start"]:
                    raise AssertionError(
                        f"run {a['i']}: delay {d} ({c}) did not start from the same positions"
                    )
    summary: dict = {}
    for ci, c in enumerate(conds):
        summary[c] = {}
        for di, d in enumerate(delays):
            runs = table[c][d]
            entry = {
                k: stats.describe([r[k] for r in runs], study.bootstrap_seed(config.seed, ci, di, j))
                for j, k in enumerate(MEASURES)
            }
            entry["always_connected"] = stats.rate([r["connected_fraction"] == 1.0 for r in runs])
            entry["diverged"] = stats.rate([not r["finite"] for r in runs])
            summary[c][d] = entry
    base_d = delays[0]
    vs_base: dict = {}
    for ci, c in enumerate(conds):
        vs_base[c] = {}
        for di, d in enumerate(delays[1:], start=1):
            vs_base[c][d] = {
                k: stats.paired_comparison(
                    [r[k] for r in table[c][d]],
                    [r[k] for r in table[c][base_d]],
                    study.bootstrap_seed(config.seed, 30, ci, di, j),
                    against=f"delay {base_d}",
                )
                for j, k in enumerate(("rms_error", "spread_mean", "vn_error_mean"))
            }
    ablation: dict = {}
    if config.ablation:
        for di, d in enumerate(delays):
            ablation[d] = {
                k: stats.paired_comparison(
                    [r[k] for r in table["cohesion"][d]],
                    [r[k] for r in table["no_cohesion"][d]],
                    study.bootstrap_seed(config.seed, 40, di, j),
                    against="no cohesion",
                )
                for j, k in enumerate(("rms_error", "spread_mean", "spread_max"))
            }
    sc = scenario_for(
        Task(
            config.scenario,
            0,
            iteration_seed(config.seed, STUDY, 0),
            delays[0],
            "cohesion",
            config.duration,
            False,
        )
    )
    results = {
        "study": STUDY,
        "command": config.command(out),
        "config": {
            "runs": n,
            "seed": config.seed,
            "delays": delays,
            "duration": config.duration,
            "scenario": config.scenario,
            "ablation": config.ablation,
        },
        "protocol": {
            "scenario": config.scenario,
            "n_agents": sc.n_agents,
            "operators": sc.operators,
            "minimal_group": bool(sc.n_agents < 2 * sc.n_min),
            "dt_s": sc.dt,
            "duration_s": sc.duration,
            "delay_seconds": {d: d * sc.dt for d in delays},
            "delay_mechanism": "Scenario.replace(delay_ticks=c) (equivalently world.comm_delay = c * dt); "
            "hop delays are relayed state tables, so agent j's state reaches i after h_ij * c ticks; c = 0 "
            "uses the exact centre (eq 13)",
            "no_cohesion": f"c1_vn = c2_vn = {OFF_GAIN}" if config.ablation else None,
        },
        "paper": {
            "claim": "the virtual node and the cohesion control term help a (minimal) group cope with "
            "communication delay (§3.4, §5); no number is given",
        },
        "summary": {c: {str(d): v for d, v in summary[c].items()} for c in conds},
        "paired_vs_lowest_delay": {c: {str(d): v for d, v in vs_base[c].items()} for c in conds},
        "paired_cohesion_vs_none": {str(d): v for d, v in ablation.items()},
        "runs": [
            {k: v for k, v in r.items() if k != "series"} for c in conds for d in delays for r in table[c][d]
        ],
    }
    from pinswarm.experiments import plots

    series = {d: table["cohesion"][d][0]["series"] for d in delays}
    output = StudyOutput(results=results)
    output.figures = {
        "fig_delay.png": lambda p: plots.delay_figure(
            p,
            delays,
            {c: summary[c] for c in conds},
            MEASURES,
            sc.dt,
            f"Minimal group ({sc.n_agents} agents) under link delay, {n} starts per delay (mean, 95 % CI)",
        ),
        "fig_delay_series.png": lambda p: plots.delay_series_figure(
            p,
            series,
            sc.dt,
            f"Run 0 (seed {table['cohesion'][delays[0]][0]['seed']}) at every delay, cohesion on",
        ),
    }
    output.report = delay_report.report(results, conds, delays, MEASURES)
    return output


study = Study(STUDY, scenario_for, measure, batch_key, build_tasks, analyse)
run = study.run_study
simulate = study.simulate  # one task alone (tests/engine/test_batched.py)
simulate_batch = study.simulate_batch


def headline(res: dict) -> list[str]:
    """The terminal's summary of the study."""
    lines: list[str] = []
    s = res["summary"]["cohesion"]
    for d, e in s.items():
        lines.append(
            f"c = {d}: rms {fmt(e['rms_error']['mean'], 3)}, spread {fmt(e['spread_mean']['mean'], 3)}, "
            f"max spread {fmt(e['spread_max']['mean'], 3)}, waypoints "
            f"{fmt(e['waypoints_reached']['mean'], 2)}, "
            f"connected {e['always_connected']['k']}/{e['always_connected']['n']}"
        )
    return lines
