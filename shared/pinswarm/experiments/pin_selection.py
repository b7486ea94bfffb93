"""Study ``pin-selection``: the paper's §4.2 protocol (Table 2, Figs 6-8), with a degree baseline,
paired statistics and a sensitivity analysis of the choices the paper leaves open.

Protocol (bundled scenario ``paper-pin-selection``): iteration ``i`` uses the scenario seed
``iteration_seed(seed, "pin-selection", i)``, which draws a random connected start of 9 agents in the
start region; from that same start the group is run once per method (``gramian``, ``random``,
``degree``). One operator makes the 9-agent group minimal (N_min = 9), so the pin steers its estimate of
the group's centre (eq 16) along waypoints 1 m apart and every member gets the cohesion term (eq 15);
30 s. The random pin is drawn by the monitor from the scenario seed's child stream, so it differs per
iteration.

Measures per run: ``rms_error`` = RMS over the run of ‖centroid − current waypoint‖ (Table 2);
``pin_effort`` = mean ‖u_pin‖ (Fig 7); ``distance_travelled`` = path length averaged over the agents
(Fig 8).

Sensitivity (on the first ``sensitivity_runs`` iterations): the Gramian horizon T of eq 12, the start
region, the acceptance radius that advances the waypoint, the run length and the link delay. Each
variant is compared, paired, with the random pin under the same variant (T does not change the random
pin, so its random runs are the main ones).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from pinswarm.experiments import metrics, stats
from pinswarm.experiments.common import (
    PAPER_MODEL,
    PAPER_MODEL_NOTE,
    StudyOutput,
    fmt,
    fmt_ci,
    fmt_p,
    iteration_seed,
    render_command,
    run_batches,
    section,
    simulate_alone,
    simulate_in_batch,
)

STUDY = "pin-selection"
SCENARIO = "paper-pin-selection"
METHODS = ("gramian", "random", "degree")
MEASURES = ("rms_error", "pin_effort", "distance_travelled")
MEASURE_LABEL = {
    "rms_error": "RMS tracking error [m]",
    "pin_effort": "mean pin effort ‖u_pin‖ [m/s²]",
    "distance_travelled": "mean distance travelled [m]",
}
PAPER = {
    "source": "Cabral, Givigi, Jardine, §4.2, Table 2, Figs 6-8",
    "iterations": 100,
    "duration_s": 30.0,
    "n_agents": 9,
    "rms_error": {"random": 0.6771, "gramian": 0.6632},
    "pin_effort": "no number; Fig 7 (one iteration) shows the Gramian pin needing less effort",
    "distance_travelled": "no number; Fig 8 (boxplot of 100 iterations) shows the Gramian pin moving the "
    "agents less",
    "ordering": "gramian below random on all three measures",
}

# Sensitivity variants: name -> (parameter, value, scenario overrides, methods to run).
HORIZONS = (2, 3, 5, 20, 100)
REGIONS = (2.0, 5.0)  # side of the square start region [0, a]^2 (paper protocol: 3 m)
RADII = (0.25, 1.0)  # acceptance radius (paper protocol: 0.5 m)
DURATION_FACTORS = (0.5, 2.0)  # run length relative to the protocol's (paper: 30 s -> 15 s, 60 s)
DELAYS = (0, 5)  # link delay in ticks (protocol: 1 tick = dt, the scenario default)
DELAY_KEY = "@delay_ticks"  # pseudo-override applied with Scenario.replace(delay_ticks=...)


@dataclass(frozen=True)
class Config:
    runs: int = 100
    seed: int = 0
    duration: float | None = None  # None: the scenario's 30 s
    sensitivity_runs: int = 30
    scenario: str = SCENARIO

    def command(self, out: str | None = None) -> str:
        return render_command(
            STUDY,
            [
                ("--runs", self.runs),
                ("--seed", self.seed),
                ("--duration", self.duration),
                ("--sensitivity-runs", self.sensitivity_runs),
                ("--scenario", None if self.scenario == SCENARIO else self.scenario),
                ("--out", out),
            ],
        )


@dataclass(frozen=True)
class Task:
    """One simulation: iteration ``i`` (scenario seed ``seed``) with ``method`` under ``variant``."""

    scenario: str
    variant: str
    i: int
    seed: int
    method: str
    overrides: tuple[tuple[str, object], ...] = ()
    series: bool = False


def variants(sensitivity_runs: int, duration: float) -> list[tuple[str, str, object, dict, tuple[str, ...]]]:
    """The sensitivity variants: (name, parameter, value, overrides, methods); ``duration`` is the
    protocol's run length."""
    if sensitivity_runs <= 0:
        return []
    out = []
    for T in HORIZONS:
        out.append((f"T={T}", "gramian_horizon", T, {"control.gramian_horizon": T}, ("gramian",)))
    for a in REGIONS:
        region = {"xmin": 0.0, "xmax": a, "ymin": 0.0, "ymax": a}
        out.append(
            (f"region={a:g}x{a:g}", "start_region", a, {"agents.region": region}, ("gramian", "random"))
        )
    for rad in RADII:
        out.append(
            (f"acceptance={rad:g}", "acceptance_radius", rad, {"control.acceptance_radius": rad}, METHODS[:2])
        )
    for factor in DURATION_FACTORS:
        dur = float(factor * duration)
        out.append((f"duration={dur:g}s", "duration", dur, {"world.duration": dur}, METHODS[:2]))
    for c in DELAYS:
        out.append((f"delay={c} ticks", "comm_delay_ticks", c, {DELAY_KEY: c}, METHODS[:2]))
    return out


def fingerprint(q: np.ndarray) -> str:
    return hashlib.sha1(np.ascontiguousarray(q, dtype=np.float64).tobytes()).hexdigest()[:16]


def scenario_for(task: Task):
    """The scenario of one task: the study's scenario with the task's seed, method and overrides."""
    from pinswarm.scenario import load_scenario

    overrides = {
        "seed": task.seed,
        "control.pin_selection": task.method,
        **PAPER_MODEL,
        **dict(task.overrides),
    }
    delay_ticks = overrides.pop(DELAY_KEY, None)
    scenario = load_scenario(task.scenario, overrides=overrides)
    if delay_ticks is not None:
        scenario = scenario.replace(delay_ticks=int(delay_ticks))
    return scenario


def simulate(task: Task) -> dict:
    """Run one task alone and measure it."""
    return simulate_alone(task, scenario_for, measure)


def simulate_batch(tasks: list[Task]) -> list[dict]:
    """Run tasks of one variant together in a batched engine (module-level: the workers call it)."""
    return simulate_in_batch(tasks, scenario_for, measure)


def batch_key(task: Task) -> tuple:
    """Tasks that may share a batch: the same scenario and variant (one variant, one set of overrides)."""
    return (task.scenario, task.variant)


def measure(task: Task, scenario, result) -> dict:
    """The study's measures of one finished run."""
    from pinswarm.network import adjacency_matrix
    from pinswarm.scenario.start import proximity_edges

    a = result.arrays
    err = metrics.tracking_error(a)
    eff = metrics.pin_effort(a)
    dist = metrics.distance_travelled(a["q"])
    pin = int(metrics.lead_pin(a["pin"])[0])
    q0 = np.asarray(scenario.initial_q)
    adj = adjacency_matrix(np.arange(len(q0)), proximity_edges(q0, scenario.params.r))
    out = {
        "variant": task.variant,
        "i": task.i,
        "seed": task.seed,
        "method": task.method,
        "pin": pin,
        "pin_degree": int(adj[pin].sum()),
        "pin_offset": float(np.linalg.norm(q0[pin] - q0.mean(axis=0))),
        "start": fingerprint(q0),
        "rms_error": metrics.rms(err),
        "pin_effort": float(np.nanmean(eff)),
        "distance_travelled": float(dist.mean()),
        "waypoints_reached": int(_waypoint_index(a, scenario)),
        "progress": metrics.centroid_progress(a, scenario.goal),
    }
    if task.series:
        out["series"] = {"t": a["t"], "error": err, "effort": eff}
    return out


def _waypoint_index(arrays: dict, scenario) -> int:
    """Index of the waypoint in force at the last row (how far along the path the group got)."""
    if scenario.explicit_waypoints is None:
        return -1
    wps = np.asarray(scenario.explicit_waypoints)
    pins = metrics.lead_pin(arrays["pin"])
    ref = arrays["q_ref"][-1, max(pins[-1], 0)]
    if pins[-1] < 0 or not np.all(np.isfinite(ref)):
        return -1
    return int(np.argmin(np.linalg.norm(wps - ref, axis=1)))


def protocol_duration(config: Config) -> float:
    if config.duration is not None:
        return float(config.duration)
    from pinswarm.scenario import load_scenario

    return float(load_scenario(config.scenario).duration)


def build_tasks(config: Config) -> list[Task]:
    seeds = [iteration_seed(config.seed, STUDY, i) for i in range(config.runs)]
    base: tuple[tuple[str, object], ...] = ()
    if config.duration is not None:
        base = (("world.duration", float(config.duration)),)
    tasks = [
        Task(config.scenario, "paper", i, s, m, base, series=True)
        for i, s in enumerate(seeds)
        for m in METHODS
    ]
    n_sens = min(config.sensitivity_runs, config.runs)
    for name, _param, _value, ov, methods in variants(n_sens, protocol_duration(config)):
        extra = base + tuple(sorted(ov.items()))
        tasks += [Task(config.scenario, name, i, seeds[i], m, extra) for i in range(n_sens) for m in methods]
    return tasks


def run(
    config: Config,
    *,
    jobs: int = 1,
    progress: bool = True,
    out: str | None = None,
    cluster: str | None = None,
) -> StudyOutput:
    tasks = build_tasks(config)
    rows = run_batches(
        simulate_batch, tasks, key=batch_key, jobs=jobs, desc=STUDY, progress=progress, cluster=cluster
    )
    return analyse(config, rows, out=out)


# ------------------------------------------------------------------------------------------- analysis


def _table(rows: list[dict], variant: str, method: str, n: int) -> list[dict]:
    sel = {r["i"]: r for r in rows if r["variant"] == variant and r["method"] == method}
    return [sel[i] for i in range(n)]


def _check_same_start(by_method: dict[str, list[dict]]) -> None:
    ref = next(iter(by_method.values()))
    for m, runs in by_method.items():
        for a, b in zip(ref, runs, strict=True):
            if a["start"] != b["start"]:
                raise AssertionError(f"iteration {a['i']}: method {m} did not start from the same positions")


def analyse(config: Config, rows: list[dict], out: str | None = None) -> StudyOutput:
    seed = config.seed
    n = config.runs
    main = {m: _table(rows, "paper", m, n) for m in METHODS}
    _check_same_start(main)
    results: dict = {
        "study": STUDY,
        "command": config.command(out),
        "config": {
            "runs": n,
            "seed": seed,
            "scenario": config.scenario,
            "duration": config.duration,
            "sensitivity_runs": min(config.sensitivity_runs, n),
        },
        "protocol": protocol(config),
        "iterations": [
            {
                "i": i,
                "seed": main["gramian"][i]["seed"],
                "start": main["gramian"][i]["start"],
                "pins": {m: main[m][i]["pin"] for m in METHODS},
            }
            for i in range(n)
        ],
        "paper": PAPER,
    }
    for mi, m in enumerate(METHODS):
        results[m] = {
            meas: stats.describe([r[meas] for r in main[m]], seed=_bseed(seed, mi, k))
            for k, meas in enumerate(MEASURES)
        }
        results[m]["pin_degree"] = stats.describe([r["pin_degree"] for r in main[m]], _bseed(seed, mi, 7))
        results[m]["pin_offset"] = stats.describe([r["pin_offset"] for r in main[m]], _bseed(seed, mi, 8))
        results[m]["waypoints_reached"] = stats.describe(
            [r["waypoints_reached"] for r in main[m]], _bseed(seed, mi, 9)
        )
        results[m]["progress"] = stats.describe([r["progress"] for r in main[m]], _bseed(seed, mi, 12))
    results["paired"] = {
        meas: stats.paired_comparison(
            [r[meas] for r in main["gramian"]],
            [r[meas] for r in main["random"]],
            _bseed(seed, 10, k),
            against="random",
        )
        for k, meas in enumerate(MEASURES)
    }
    results["paired_degree"] = {
        meas: stats.paired_comparison(
            [r[meas] for r in main["gramian"]],
            [r[meas] for r in main["degree"]],
            _bseed(seed, 11, k),
            against="degree",
        )
        for k, meas in enumerate(MEASURES)
    }
    results["paired_progress"] = stats.paired_comparison(
        [r["progress"] for r in main["gramian"]],
        [r["progress"] for r in main["random"]],
        _bseed(seed, 13),
        against="random",
        lower_is_better=False,
    )
    results["same_pin"] = {
        "random": int(
            sum(a["pin"] == b["pin"] for a, b in zip(main["gramian"], main["random"], strict=True))
        ),
        "degree": int(
            sum(a["pin"] == b["pin"] for a, b in zip(main["gramian"], main["degree"], strict=True))
        ),
    }
    results["ordering"] = ordering(results["paired"])
    results["sensitivity"] = sensitivity(config, rows, main)
    example = example_iteration(main)
    results["figure_iteration"] = example
    output = StudyOutput(results=results)
    from pinswarm.experiments import plots

    series = {m: main[m][example]["series"] for m in METHODS}
    pins = {m: main[m][example]["pin"] for m in METHODS}
    title_it = f"iteration {example} (seed {main['gramian'][example]['seed']})"
    output.figures = {
        "fig6_tracking_error.png": lambda p: plots.tracking_error_figure(p, series, pins, title_it),
        "fig7_pin_effort.png": lambda p: plots.pin_effort_figure(
            p, series, pins, title_it, {m: results[m]["pin_effort"]["per_run"] for m in METHODS}
        ),
        "fig8_distance_travelled.png": lambda p: plots.distance_boxplot(
            p, {m: results[m]["distance_travelled"]["per_run"] for m in METHODS}, n
        ),
        "fig_paired_differences.png": lambda p: plots.paired_differences_figure(
            p,
            {
                meas: np.subtract(results["gramian"][meas]["per_run"], results["random"][meas]["per_run"])
                for meas in MEASURES
            },
            results["paired"],
            MEASURE_LABEL,
        ),
    }
    if results["sensitivity"]["variants"]:
        output.figures["fig_sensitivity.png"] = lambda p: plots.sensitivity_figure(
            p, results["sensitivity"], MEASURES, MEASURE_LABEL
        )
    output.report = report(results)
    return output


def _bseed(seed: int, *names: int) -> int:
    from pinswarm.seeding import child_seed

    return child_seed(seed, "bootstrap", STUDY, *names)


def protocol(config: Config) -> dict:
    from pinswarm.scenario import load_scenario

    sc = load_scenario(config.scenario, overrides={"seed": iteration_seed(config.seed, STUDY, 0)})
    region = sc.spec["agents"].get("region")
    wps = np.asarray(sc.explicit_waypoints) - np.asarray(sc.initial_q).mean(axis=0)
    steps = np.linalg.norm(np.diff(np.vstack([[0.0, 0.0], wps]), axis=0), axis=1)
    return {
        "n_agents": sc.n_agents,
        "operators": sc.operators,
        "n_min": sc.n_min,
        "minimal_group": bool(sc.n_agents < 2 * sc.n_min),
        "start": sc.start,
        "start_region": region,
        "connected_start_range_r": sc.params.r,
        "gramian_horizon_T": f"group size |S| = {sc.n_agents}"
        if sc.gramian_horizon is None
        else sc.gramian_horizon,
        "gramian_adjacency": "raw 0/1 adjacency of the initial proximity graph (eq 12, B_j B_j^T)",
        "acceptance_radius": sc.acceptance_radius,
        "waypoints": {
            "count": len(wps),
            "origin": "start centroid",
            "first_offset": wps[0].tolist(),
            "last_offset": wps[-1].tolist(),
            "spacing": float(steps.mean()),
            "shape": "straight line along +x",
        },
        "duration_s": config.duration if config.duration is not None else sc.duration,
        "dt_s": sc.dt,
        "comm_delay_ticks": sc.delay_ticks,
        "obstacles": sc.obstacles.n_circles + sc.obstacles.n_walls,
        "error": "‖centroid of the group's live members − current waypoint (q_ref of the pin)‖, RMS over "
        "every tick of the run",
        "pin_effort": "‖u_pin‖ (the pin's whole eq 17 input), mean over every tick",
        "distance_travelled": "per-agent path length (sum of per-tick displacements), mean over agents",
    }


def ordering(paired: dict) -> dict:
    """Does the paper's ordering (Gramian below random) hold, per measure and overall?

    Per measure: ``direction`` of the paired mean difference gramian − random (``below``, ``above``,
    ``equal``) and ``significant`` (its bootstrap interval excludes 0 and the Wilcoxon p < 0.05).
    """
    per = {}
    for meas, c in paired.items():
        diff = c["mean_difference"]
        direction = "equal" if not diff else ("below" if diff < 0 else "above")
        lo, hi = c["ci95_difference"]
        significant = direction != "equal" and (hi < 0 or lo > 0) and c["p_value"] < 0.05
        per[meas] = {
            "direction": direction,
            "gramian_below_random": direction == "below",
            "significant": bool(significant),
        }
    return {
        "per_measure": per,
        "holds": all(v["gramian_below_random"] for v in per.values()),
        "holds_significantly": all(v["gramian_below_random"] and v["significant"] for v in per.values()),
    }


def example_iteration(main: dict[str, list[dict]]) -> int:
    """The figure iteration: the first whose Gramian and random pins differ (else 0)."""
    for i, (g, r) in enumerate(zip(main["gramian"], main["random"], strict=True)):
        if g["pin"] != r["pin"]:
            return i
    return 0


def sensitivity(config: Config, rows: list[dict], main: dict[str, list[dict]]) -> dict:
    n_sens = min(config.sensitivity_runs, config.runs)
    out: dict = {"runs": n_sens, "variants": []}
    if n_sens <= 0:
        return out
    baseline = {m: main[m][:n_sens] for m in METHODS}
    entries = [("paper protocol (T = |S|, 3x3 m, 0.5 m)", "paper", None, baseline)]
    for name, param, value, _ov, methods in variants(n_sens, protocol_duration(config)):
        runs = {m: _table(rows, name, m, n_sens) for m in methods}
        if "random" not in runs:  # T does not change the random pin: reuse the main random runs
            runs["random"] = baseline["random"]
        entries.append((name, param, value, runs))
    for vi, (name, param, value, runs) in enumerate(entries):
        entry = {"name": name, "parameter": param, "value": value, "measures": {}}
        if param == "gramian_horizon":
            entry["same_pin_as_paper_T"] = int(
                sum(a["pin"] == b["pin"] for a, b in zip(runs["gramian"], baseline["gramian"], strict=True))
            )
        for k, meas in enumerate(MEASURES):
            g = [r[meas] for r in runs["gramian"]]
            r_ = [r[meas] for r in runs["random"]]
            c = stats.paired_comparison(g, r_, _bseed(config.seed, 20, vi, k), against="random")
            c["max_abs_difference"] = float(np.max(np.abs(np.subtract(g, r_))))
            c["gramian_mean"] = float(np.mean(g))
            c["random_mean"] = float(np.mean(r_))
            c["gramian_below_random"] = bool(c["mean_difference"] < 0)
            c["significant"] = bool(
                c["mean_difference"] < 0 and c["ci95_difference"][1] < 0 and c["p_value"] < 0.05
            )
            c["significantly_above"] = bool(
                c["mean_difference"] > 0 and c["ci95_difference"][0] > 0 and c["p_value"] < 0.05
            )
            entry["measures"][meas] = c
        entry["holds"] = all(v["gramian_below_random"] for v in entry["measures"].values())
        out["variants"].append(entry)
    return out


# --------------------------------------------------------------------------------------------- report


def report(res: dict) -> str:
    cmd = res["command"]
    pr = res["protocol"]
    n = res["config"]["runs"]
    lines = [
        "# pin-selection — paper §4.2 (Table 2, Figs 6–8)",
        "",
        PAPER_MODEL_NOTE,
        "",
        "Every number on this page is regenerated by the command above its section",
        "(`--jobs` changes only the wall time, never a number).",
        "",
        *section("Protocol, and the choices the paper leaves open", cmd),
        "| choice | used here | paper |",
        "|---|---|---|",
        f"| agents, operators | {pr['n_agents']}, {pr['operators']} (N_min = {pr['n_min']}: one minimal "
        "group; "
        "the pin steers the virtual node, eq 16, and every agent gets the cohesion term, eq 15) | 9, not "
        "stated |",
        f"| start | uniform random in {_region(pr['start_region'])}, redrawn until the r = "
        f"{pr['connected_start_range_r']} m proximity graph is connected | random, connected (region not "
        "given) |",
        f"| Gramian horizon T (eq 12) | {_cell(pr['gramian_horizon_T'])}; {pr['gramian_adjacency']} | not "
        "given |",
        f"| acceptance radius | {fmt(pr['acceptance_radius'], 2)} m: the next waypoint is served once the "
        "centroid is this close | not given |",
        f"| waypoint path | {pr['waypoints']['count']} waypoints, {pr['waypoints']['shape']}, "
        f"{fmt(pr['waypoints']['spacing'], 2)} m apart, the first 1 m from the start centroid | waypoints "
        "1 m "
        "apart (path not given) |",
        f"| duration, dt, Δt | {fmt(pr['duration_s'], 1)} s, {pr['dt_s']} s, {pr['comm_delay_ticks']} tick | "
        "30 s, not given, not given |",
        f"| iterations | {n}; gramian, random and degree from the same start each time | 100, gramian and "
        "random |",
        f"| tracking error | {pr['error']} | centroid to target, RMS |",
        f"| pin effort | {pr['pin_effort']} | ‖u_i‖ of the pin (Fig 7) |",
        f"| distance travelled | {pr['distance_travelled']} | q̄ᵗ (Fig 8) |",
        "",
        *section("Results beside Table 2", cmd),
        "Means over the iterations with 95 % bootstrap intervals (10 000 resamples, seeded); Δ is the paired "
        "mean of gramian − random; p is the two-sided Wilcoxon signed-rank test; the win rate is the share "
        "of iterations where the Gramian pin is strictly lower (wins/ties/losses in brackets).",
        "",
        "| measure | paper random | paper gramian | random | gramian | degree | Δ gramian − random [95 % CI] "
        "| p | gramian win rate |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for meas in MEASURES:
        paper = res["paper"][meas]
        pr_r, pr_g = (
            (fmt(paper["random"]), fmt(paper["gramian"])) if isinstance(paper, dict) else ("—", "lower")
        )
        c = res["paired"][meas]
        lines.append(
            f"| {MEASURE_LABEL[meas]} | {pr_r} | {pr_g} | {_mean_ci(res['random'][meas])} | "
            f"{_mean_ci(res['gramian'][meas])} | {_mean_ci(res['degree'][meas])} | "
            f"{fmt(c['mean_difference'])} {fmt_ci(c['ci95_difference'])} | {fmt_p(c['p_value'])} | "
            f"{fmt(c['win_rate'], 2)} ({c['wins']}/{c['ties']}/{c['losses']}) |"
        )
    lines += [
        "",
        "Medians (random / gramian / degree): "
        + "; ".join(
            f"{meas} {fmt(res['random'][meas]['median'])} / {fmt(res['gramian'][meas]['median'])} / "
            f"{fmt(res['degree'][meas]['median'])}"
            for meas in MEASURES
        )
        + ".",
        f"The random pin equals the Gramian pin in {res['same_pin']['random']} of {n} iterations (identical "
        f"runs, counted as ties); the degree pin equals it in {res['same_pin']['degree']}.",
        f"Pin degree in the start graph (mean): gramian {fmt(res['gramian']['pin_degree']['mean'], 2)}, "
        "random "
        f"{fmt(res['random']['pin_degree']['mean'], 2)}, degree "
        f"{fmt(res['degree']['pin_degree']['mean'], 2)}; "
        f"pin distance from the start centroid: gramian {fmt(res['gramian']['pin_offset']['mean'], 3)} m, "
        "random "
        f"{fmt(res['random']['pin_offset']['mean'], 3)} m.",
        "",
        "Gramian against the degree baseline (paired, same test):",
        "",
        "| measure | Δ gramian − degree [95 % CI] | p | gramian win rate |",
        "|---|---|---|---|",
    ]
    for meas in MEASURES:
        c = res["paired_degree"][meas]
        lines.append(
            f"| {MEASURE_LABEL[meas]} | {fmt(c['mean_difference'])} {fmt_ci(c['ci95_difference'])} | "
            f"{fmt_p(c['p_value'])} | {fmt(c['win_rate'], 2)} ({c['wins']}/{c['ties']}/{c['losses']}) |"
        )
    o = res["ordering"]
    pg, pr_, pp = res["gramian"]["progress"], res["random"]["progress"], res["paired_progress"]
    verdict = []
    for meas in MEASURES:
        v = o["per_measure"][meas]
        c = res["paired"][meas]
        sig = "significant" if v["significant"] else "not significant"
        if v["direction"] == "equal":
            text = "Gramian equal to random in every iteration"
        else:
            word = "below" if v["direction"] == "below" else "ABOVE"
            text = f"Gramian {word} random, {sig} at 5 %"
        verdict.append(
            f"{MEASURE_LABEL[meas]}: {text} (Δ {fmt(c['mean_difference'])} {fmt_ci(c['ci95_difference'])}, "
            f"p = {fmt_p(c['p_value'])}, Gramian lower in {c['wins']} of {c['n']} iterations, ties "
            f"{c['ties']})"
        )
    holds = (
        "**holds**"
        + (
            " (significantly on every measure)"
            if o["holds_significantly"]
            else " in the means, but not significantly on every measure"
        )
        if o["holds"]
        else "**does not hold**"
    )
    lines += [
        "",
        *section("Does the paper's ordering hold?", cmd),
        f"The paper's ordering — Gramian below random on all three measures — {holds} under this protocol.",
        "",
        *[f"- {v}." for v in verdict],
        "",
        f"Absolute tracking errors are not comparable with Table 2: here the error is measured against the "
        "waypoint in force, which is served until the centroid is within "
        f"{fmt(pr['acceptance_radius'], 2)} m "
        "and then jumps 1 m further, so it cycles between about the acceptance radius and the radius + 1 m. "
        "The paper does not say how its target advanced. Because the error is a sawtooth with one tooth "
        "per waypoint, its RMS over a fixed window also depends on where in a tooth the window ends, so "
        "how far the centroid got is the cleaner measure of speed: centroid progress towards the goal, "
        f"gramian {fmt(pg['mean'])} m, random {fmt(pr_['mean'])} m, degree "
        f"{fmt(res['degree']['progress']['mean'])} m; paired Δ gramian − random "
        f"{fmt(pp['mean_difference'])} {fmt_ci(pp['ci95_difference'])} m, p = {fmt_p(pp['p_value'])}, "
        f"Gramian further in {pp['wins']} of {pp['n']} iterations (ties {pp['ties']}): "
        + _speed_verdict(pp)
        + ".",
        "",
        "Why the tracking errors nearly coincide: in a minimal group the α-forces are pairwise "
        "antisymmetric and the cohesion term (eq 15) sums to zero over the group when every agent uses the "
        "same centre, so the centroid obeys q̄'' = (c₁ᵞ(waypoint − q̂) − c₂ᵞ p̂)/N, where (q̂, p̂) is the "
        "pin's own virtual-node estimate (eq 16). Without delay that estimate is the exact centre and the "
        "centroid's path does not depend on which agent is the pin at all"
        + _zero_delay_note(res)
        + "; with a delay the pin's estimate lags by its hop distances to the "
        "others, which is the only way the pin choice moves the centroid. Pin effort and distance travelled "
        "do depend on the pin: they measure the internal motion of the group.",
    ]
    sens = res["sensitivity"]
    if sens["variants"]:
        lines += [
            "",
            *section(f"Sensitivity (first {sens['runs']} iterations; one choice changed at a time)", cmd),
            "Δ = paired mean gramian − random with its 95 % bootstrap interval; ✓ marks Δ < 0 (Gramian "
            "lower), ✓✓ a significant Δ < 0 (interval below 0 and Wilcoxon p < 0.05), = no difference in "
            "any run, ✗ Δ > 0, ✗✗ a significant Δ > 0.",
            "",
            "| variant | " + " | ".join(MEASURE_LABEL[m] for m in MEASURES) + " | ordering holds |",
            "|---|" + "---|" * (len(MEASURES) + 1),
        ]
        for v in sens["variants"]:
            cells = []
            for meas in MEASURES:
                c = v["measures"][meas]
                if c["significant"]:
                    mark = "✓✓"
                elif c["gramian_below_random"]:
                    mark = "✓"
                elif c["mean_difference"] == 0:
                    mark = "="
                else:
                    mark = "✗✗" if c.get("significantly_above") else "✗"
                cells.append(f"{mark} {fmt(c['mean_difference'])} {fmt_ci(c['ci95_difference'])}")
            name = v["name"]
            if "same_pin_as_paper_T" in v:
                name += f" (same pin as T = |S| in {v['same_pin_as_paper_T']}/{sens['runs']})"
            lines.append(f"| {_cell(name)} | " + " | ".join(cells) + f" | {'yes' if v['holds'] else 'no'} |")
        lines += [
            "",
            "T = 2 makes trace W_j = 1 + degree, so the Gramian rule becomes the degree rule; large T "
            "ranks the "
            "nodes by the leading eigenvector of A (eigenvector centrality).",
        ]
    lines += [
        "",
        "## Figures",
        "",
        f"- `fig6_tracking_error.png` — tracking error over time, iteration {res['figure_iteration']} (the "
        "first iteration whose Gramian and random pins differ), whole run and the last 10 s (Fig 6).",
        "- `fig7_pin_effort.png` — ‖u_pin‖ over time for the same iteration, and the per-run mean effort "
        "of every iteration (Fig 7).",
        f"- `fig8_distance_travelled.png` — boxplot of the mean distance travelled over the {n} iterations "
        "(Fig 8).",
        "- `fig_paired_differences.png` — per-iteration gramian − random differences of each measure.",
    ]
    if sens["variants"]:
        lines.append("- `fig_sensitivity.png` — the paired differences under each sensitivity variant.")
    lines.append("")
    return "\n".join(lines)


def _speed_verdict(pp: dict) -> str:
    diff, (lo, hi) = pp["mean_difference"], pp["ci95_difference"]
    if not diff:
        return "the groups got equally far"
    sig = (lo > 0 or hi < 0) and pp["p_value"] < 0.05
    word = "further (faster)" if diff > 0 else "less far (slower)"
    return f"the Gramian-pinned group got {'significantly ' if sig else ''}{word}, by {fmt(abs(diff))} m"


def _zero_delay_note(res: dict) -> str:
    for v in res["sensitivity"]["variants"]:
        if v["parameter"] == "comm_delay_ticks" and v["value"] == 0:
            worst = v["measures"]["rms_error"]["max_abs_difference"]
            return f" (the `delay=0 ticks` variant below: largest |Δ RMS error| over its runs {fmt(worst)} m)"
    return ""


def _cell(text: object) -> str:
    """Text for a Markdown table cell (a bare ``|`` would end the cell)."""
    return str(text).replace("|", "\\|")


def _region(region: dict | None) -> str:
    if not region:
        return "the scenario's start"
    w, h = region["xmax"] - region["xmin"], region["ymax"] - region["ymin"]
    return f"a {w:g} × {h:g} m square"


def _mean_ci(d: dict) -> str:
    return f"{fmt(d['mean'])} {fmt_ci(d['ci95'])}"
