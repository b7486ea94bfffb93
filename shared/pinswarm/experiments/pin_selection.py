"""Study ``pin-selection``: the paper's §4.2 protocol (Table 2, Figs 6-8) under both readings of it, with a
degree baseline, paired statistics with a multiplicity correction, and a sensitivity analysis of the
choices the paper leaves open. The report is :mod:`.pin_selection_report`.

Protocol (bundled scenario ``paper-pin-selection``): iteration ``i`` uses the scenario seed
``iteration_seed(seed, "pin-selection", i)``, which draws a random connected start of 9 agents in the
start region; from that same start the group is run once per reading and method (``gramian``,
``random``, ``degree``) along 30 waypoints 1 m apart; 30 s. The random pin is drawn by the monitor from
the scenario seed's child stream, so it differs per iteration.

§4.2 never gives its operator count, and the two readings differ in whether the pin can matter at all:

* ``pinned`` (the lead): §4's "#operators = 3", so N_min = 3 and the 9-agent group is not minimal
  (splitting off for the 30 s); γ acts on the pin's own state (eq 16, second case: classical pinning),
  no agent gets the cohesion term (eq 15), the waypoints define the desired position of the group's
  centre and advance on the centre (``control.waypoint_advance = "centroid"``).
* ``minimal``: one operator, N_min = 9, one minimal group: the pin steers its estimate of the centre
  (eq 16, first case) and every agent gets the cohesion term; the waypoint advances on that centre.
  The centroid then obeys q̄'' = (c₁ᵞ(w − q̂) − c₂ᵞ p̂)/N whoever the pin is (docs/experiments.md).

Measures per run: ``rms_error`` = RMS over the run of ‖centroid − current waypoint‖ (Table 2);
``pin_effort`` = mean ‖u_pin‖ (Fig 7); ``distance_travelled`` = path length averaged over the agents
(Fig 8).

Verdicts: every Gramian-vs-random Wilcoxon p-value of the study (both readings, every sensitivity
variant, three measures each) is one family, adjusted with ``scipy.stats.false_discovery_control``
(Benjamini-Hochberg); an ordering "holds" only where its adjusted p is below 0.05.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from pinswarm.experiments import metrics, pin_selection_report, stats
from pinswarm.experiments.common import (
    PAPER_MODEL,
    REPLAYABLE,
    Study,
    StudyConfig,
    StudyOutput,
    fmt,
    fmt_ci,
    fmt_p,
    iteration_seed,
    omit_default,
)
from pinswarm.experiments.defaults import DEFAULT_SENSITIVITY_RUNS
from pinswarm.network.pins import PIN_SELECTIONS

STUDY = "pin-selection"
SCENARIO = "paper-pin-selection"
# §4.2 compares the Gramian rule (eq 12) with a random pin; the degree rule runs beside them as a baseline.
# The names are the pin-selection registry's (pinswarm.network.pins.PIN_SELECTIONS): a rule renamed or
# removed there fails here, at import, instead of silently running another.
METHODS = tuple(PIN_SELECTIONS.get(name).name for name in ("gramian", "random", "degree"))
MEASURE_LABEL = {
    "rms_error": "RMS tracking error [m]",
    "pin_effort": "mean pin effort ‖u_pin‖ [m/s²]",
    "distance_travelled": "mean distance travelled [m]",
}
MEASURES = tuple(MEASURE_LABEL)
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
ALPHA = 0.05  # level of the FDR-adjusted p-values

# The readings of §4.2, the lead first: scenario overrides and the methods each runs.
READINGS = ("pinned", "minimal")
PAPER_OPERATORS = 3  # §4: "#operators = 3"
READING_OVERRIDES: dict[str, dict] = {
    "pinned": {
        "control.operators": PAPER_OPERATORS,
        "control.split": False,
        "control.waypoint_advance": "centroid",
    },
    "minimal": {"control.operators": 1, "control.split": False, "control.waypoint_advance": "pin"},
}
READING_METHODS = {"pinned": METHODS, "minimal": METHODS[:2]}
MAIN = "main"  # the variant name of the protocol runs

# Sensitivity variants (on the first ``sensitivity_runs`` iterations).
HORIZONS = (2, 100)  # Gramian horizon T (protocol: |S|): the degree rule, eigenvector centrality
REGIONS = (2.0, 5.0)  # side of the square start region [0, a]^2 (protocol: 3 m)
RADII = (0.25, 1.0)  # acceptance radius (protocol: 0.5 m)
DURATION_FACTORS = (0.5, 2.0)  # run length relative to the protocol's (30 s -> 15 s, 60 s)
DELAY_KEY = "@delay_ticks"  # pseudo-override applied with Scenario.replace(delay_ticks=...)


@dataclass(frozen=True)
class Config(StudyConfig):
    study = STUDY
    runs: int = 100
    seed: int = 0
    duration: float | None = None  # None: the scenario's 30 s
    sensitivity_runs: int = DEFAULT_SENSITIVITY_RUNS
    scenario: str = omit_default(SCENARIO)

    def announce(self) -> str:
        n_sens = min(self.sensitivity_runs, self.runs)
        sweep = (
            f"sensitivity sweep on the first {n_sens} iterations of each variant"
            if n_sens
            else "no sensitivity sweep"
        )
        return (
            f"{STUDY}: {self.runs} iterations under both readings ({', '.join(READINGS)}); {sweep} "
            f"(--sensitivity-runs, default {DEFAULT_SENSITIVITY_RUNS}; 0 skips it); "
            f"{len(build_tasks(self))} runs (one that provably repeats a Gramian run is copied, not rerun)"
        )


@dataclass(frozen=True)
class Task:
    """One simulation: iteration ``i`` (scenario seed ``seed``) of ``reading`` with ``method`` under
    ``variant``."""

    scenario: str
    variant: str
    i: int
    seed: int
    method: str
    overrides: tuple[tuple[str, object], ...] = ()
    series: bool = False
    reading: str = "minimal"


@dataclass(frozen=True)
class Variant:
    """One changed choice of the sensitivity analysis, run under ``reading`` with ``methods``."""

    name: str
    reading: str
    parameter: str
    value: object
    overrides: dict
    methods: tuple[str, ...]


def nominal_speed(scenario) -> float:
    """The path's nominal speed: its length over the run's duration (30 m in 30 s: 1 m/s)."""
    wps = np.vstack([np.asarray(scenario.initial_q).mean(axis=0), np.asarray(scenario.explicit_waypoints)])
    return float(np.linalg.norm(np.diff(wps, axis=0), axis=1).sum() / scenario.duration)


def variants(config: Config) -> list[Variant]:
    """The sensitivity variants: one choice changed from the lead reading's protocol (and the link delay
    of the minimal reading, the only way its pin can matter)."""
    if min(config.sensitivity_runs, config.runs) <= 0:
        return []
    duration = protocol_duration(config)
    speed = round(nominal_speed(_load(config.scenario, {})), 3)  # the scenario's own run length
    gr = METHODS[:2]
    lead = READINGS[0]
    out = [
        Variant("waypoint advances on the pin", lead, "waypoint_advance", "pin",
                {"control.waypoint_advance": "pin"}, gr),
        Variant(f"p_goal = path velocity at {speed:g} m/s", lead, "reference_speed", speed,
                {"control.reference_speed": speed}, gr),
    ]  # fmt: skip
    out += [
        Variant(f"acceptance={r:g}", lead, "acceptance_radius", r, {"control.acceptance_radius": r}, gr)
        for r in RADII
    ]
    out += [
        Variant(f"T={t}", lead, "gramian_horizon", t, {"control.gramian_horizon": t}, ("gramian",))
        for t in HORIZONS
    ]
    for a in REGIONS:
        region = {"xmin": 0.0, "xmax": a, "ymin": 0.0, "ymax": a}
        out.append(Variant(f"region={a:g}x{a:g}", lead, "start_region", a, {"agents.region": region}, gr))
    for factor in DURATION_FACTORS:
        dur = float(factor * duration)
        out.append(Variant(f"duration={dur:g}s", lead, "duration", dur, {"world.duration": dur}, gr))
    out.append(
        Variant("minimal reading, delay=0 ticks", "minimal", "comm_delay_ticks", 0, {DELAY_KEY: 0}, gr)
    )
    return out


def fingerprint(q: np.ndarray) -> str:
    return hashlib.sha1(np.ascontiguousarray(q, dtype=np.float64).tobytes()).hexdigest()[:16]


def _load(name: str, overrides: dict):
    from pinswarm.scenario import load_scenario

    overrides = dict(overrides)
    delay_ticks = overrides.pop(DELAY_KEY, None)
    scenario = load_scenario(name, overrides=overrides)
    if delay_ticks is not None:
        scenario = scenario.replace(delay_ticks=int(delay_ticks))
    return scenario


def scenario_for(task: Task):
    """The scenario of one task: the study's scenario with the task's seed, reading, method, overrides."""
    return _load(
        task.scenario,
        {
            "seed": task.seed,
            "control.pin_selection": task.method,
            **PAPER_MODEL,
            **READING_OVERRIDES[task.reading],
            **dict(task.overrides),
        },
    )


def batch_key(task: Task) -> tuple:
    """Tasks that may share a batch: the same scenario, reading and variant (one set of overrides)."""
    return (task.scenario, task.reading, task.variant)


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
        "reading": task.reading,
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
        REPLAYABLE: all(e["tick"] == 0 for e in result.events),  # no decision after tick 0 (see replays)
    }
    if task.series:
        out["series"] = {"t": a["t"], "error": err, "effort": eff}
    return out


def replays(tasks: list[Task]) -> dict[int, int]:
    """The tasks whose run is provably the Gramian run of the same iteration, reading and variant
    (task index -> index of that Gramian task): the two scenarios differ only in
    ``control.pin_selection`` and make the same tick-0 decisions (groups, pins, plans; the engine's
    tick-0 events). The method is consulted only when a pin is chosen, and every choice after tick 0
    is an event; so when the Gramian run has no event after tick 0 (its row's ``REPLAYABLE``) the other
    run is the same run, tick for tick, and :meth:`~pinswarm.experiments.common.Study.run` copies its
    row instead of simulating it (otherwise it simulates it). Same numbers, fewer simulations: a random
    or degree pin often is the Gramian pin."""
    from pinswarm.engine import Engine

    lead = METHODS[0]
    refs = {
        (t.scenario, t.reading, t.variant, t.i, repr(t.overrides), t.series): k
        for k, t in enumerate(tasks)
        if t.method == lead
    }
    starts: dict[int, tuple] = {}

    def start(k: int) -> tuple:
        if k not in starts:
            sc = scenario_for(tasks[k])
            spec = sc.to_dict()
            spec["control"].pop("pin_selection")
            decisions = [
                (e.kind, {n: v for n, v in e.data.items() if n != "method"}) for e in Engine(sc).events
            ]
            starts[k] = (spec, sc.delay_ticks, decisions)
        return starts[k]

    out = {}
    for k, t in enumerate(tasks):
        if t.method == lead:
            continue
        j = refs.get((t.scenario, t.reading, t.variant, t.i, repr(t.overrides), t.series))
        if j is not None and start(k) == start(j):
            out[k] = j
    return out


def replay_row(task: Task, row: dict) -> dict:
    """Task ``task``'s row from the row of the run it replays (only the method differs)."""
    return {**row, "method": task.method}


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
        Task(config.scenario, MAIN, i, s, m, base, series=True, reading=reading)
        for reading in READINGS
        for i, s in enumerate(seeds)
        for m in READING_METHODS[reading]
    ]
    n_sens = min(config.sensitivity_runs, config.runs)
    for v in variants(config):
        extra = base + tuple(sorted(v.overrides.items()))
        tasks += [
            Task(config.scenario, v.name, i, seeds[i], m, extra, reading=v.reading)
            for i in range(n_sens)
            for m in v.methods
        ]
    return tasks


# ------------------------------------------------------------------------------------------- analysis


def _table(rows: list[dict], reading: str, variant: str, method: str, n: int) -> list[dict]:
    sel = {
        r["i"]: r
        for r in rows
        if r["reading"] == reading and r["variant"] == variant and r["method"] == method
    }
    return [sel[i] for i in range(n)]


def _check_same_start(by_method: dict[str, list[dict]]) -> None:
    ref = next(iter(by_method.values()))
    for m, runs in by_method.items():
        for a, b in zip(ref, runs, strict=True):
            if a["start"] != b["start"]:
                raise AssertionError(f"iteration {a['i']}: method {m} did not start from the same positions")


def _compare(a: list[dict], b: list[dict], meas: str, seed: int, against: str, **kw) -> dict:
    return stats.paired_comparison([r[meas] for r in a], [r[meas] for r in b], seed, against=against, **kw)


def analyse_reading(config: Config, reading: str, rows: list[dict]) -> dict:
    """Table 2, Figs 6-8 and the paired tests of one reading (before the FDR correction)."""
    seed, n = config.seed, config.runs
    ri = READINGS.index(reading)
    methods = READING_METHODS[reading]
    main = {m: _table(rows, reading, MAIN, m, n) for m in methods}
    _check_same_start(main)
    bseed = study.bootstrap_seed
    out: dict = {"protocol": protocol(config, reading), "methods": {}}
    for mi, m in enumerate(methods):
        out["methods"][m] = {
            k: stats.describe([r[k] for r in main[m]], bseed(seed, ri, mi, j))
            for j, k in enumerate((*MEASURES, "pin_degree", "pin_offset", "waypoints_reached", "progress"))
        }
    g, r = main["gramian"], main["random"]
    out["paired"] = {k: _compare(g, r, k, bseed(seed, ri, 10, j), "random") for j, k in enumerate(MEASURES)}
    if "degree" in main:
        out["paired_degree"] = {
            k: _compare(g, main["degree"], k, bseed(seed, ri, 11, j), "degree")
            for j, k in enumerate(MEASURES)
        }
    out["paired_progress"] = _compare(g, r, "progress", bseed(seed, ri, 13), "random", lower_is_better=False)
    out["same_pin"] = {
        m: int(sum(a["pin"] == b["pin"] for a, b in zip(g, main[m], strict=True))) for m in methods[1:]
    }
    out["gap_vs_offset"] = gap_vs_offset(g, r)
    out["figure_iteration"] = example_iteration(g, r)
    return out


def gap_vs_offset(g: list[dict], r: list[dict]) -> dict:
    """Spearman ρ between the RMS gap (random − gramian) and the pins' offset gap (random − gramian pin
    distance from the start centroid), over the iterations whose pins differ."""
    from scipy.stats import spearmanr

    pairs = [
        (b["rms_error"] - a["rms_error"], b["pin_offset"] - a["pin_offset"])
        for a, b in zip(g, r, strict=True)
        if a["pin"] != b["pin"]
    ]
    if len(pairs) < 3:
        return {"n": len(pairs), "spearman_rho": None, "p_value": None}
    x, y = np.asarray(pairs).T
    res = spearmanr(x, y)
    return {"n": len(pairs), "spearman_rho": float(res.statistic), "p_value": float(res.pvalue)}


def sensitivity(config: Config, rows: list[dict], main_random: dict[str, list[dict]]) -> dict:
    """The Gramian-vs-random comparison under each variant (first ``sensitivity_runs`` iterations)."""
    n_sens = min(config.sensitivity_runs, config.runs)
    out: dict = {"runs": n_sens, "lead_reading": READINGS[0], "variants": []}
    for vi, v in enumerate(variants(config)):
        runs = {m: _table(rows, v.reading, v.name, m, n_sens) for m in v.methods}
        if "random" not in runs:  # T does not change the random pin: reuse the protocol's random runs
            runs["random"] = main_random[v.reading][:n_sens]
        _check_same_start(runs)
        entry = {
            "name": v.name,
            "reading": v.reading,
            "parameter": v.parameter,
            "value": v.value,
            "runs": n_sens,
            "measures": {},
        }
        if v.parameter == "gramian_horizon":
            base = _table(rows, v.reading, MAIN, "gramian", n_sens)
            entry["same_pin_as_protocol_T"] = int(
                sum(a["pin"] == b["pin"] for a, b in zip(runs["gramian"], base, strict=True))
            )
        for k, meas in enumerate(MEASURES):
            g = [r[meas] for r in runs["gramian"]]
            r_ = [r[meas] for r in runs["random"]]
            c = stats.paired_comparison(g, r_, study.bootstrap_seed(config.seed, 20, vi, k), against="random")
            c["max_abs_difference"] = float(np.max(np.abs(np.subtract(g, r_))))
            c["gramian_mean"] = float(np.mean(g))
            c["random_mean"] = float(np.mean(r_))
            entry["measures"][meas] = c
        out["variants"].append(entry)
    return out


def verdict(c: dict, alpha: float = ALPHA) -> str:
    """The verdict on "Gramian below random" of one comparison from its paired mean difference and its
    FDR-adjusted p-value ``q_value``."""
    d, q = c["mean_difference"], c.get("q_value")
    if d is None or (c["wins"] == 0 and c["losses"] == 0):
        return "no difference"
    significant = q is not None and q < alpha
    if d < 0:
        return "holds" if significant else "same direction, not significant"
    return "opposite, significant" if significant else "opposite"


def correct(readings: dict[str, dict], sens: dict) -> dict:
    """Adjust every Gramian-vs-random p-value of the study as one family (Benjamini-Hochberg) and attach
    ``q_value``, ``verdict`` and the flags the figures read to each comparison."""
    family: list[tuple[str, dict]] = []
    for reading, res in readings.items():
        family += [(f"{reading} / {meas}", res["paired"][meas]) for meas in MEASURES]
    for v in sens["variants"]:
        family += [(f"{v['name']} / {meas}", v["measures"][meas]) for meas in MEASURES]
    qs = stats.fdr_adjust([c["p_value"] for _, c in family])
    for (_, c), q in zip(family, qs, strict=True):
        c["q_value"] = q
        c["verdict"] = verdict(c)
        d = c["mean_difference"] or 0.0
        c["gramian_below_random"] = bool(d < 0)
        c["significant"] = c["verdict"] == "holds"
        c["significantly_above"] = c["verdict"] == "opposite, significant"
    for res in readings.values():
        res["ordering"] = ordering(res["paired"])
    for v in sens["variants"]:
        v["holds"] = all(v["measures"][m]["verdict"] == "holds" for m in MEASURES)
    return {
        "method": "Benjamini-Hochberg (scipy.stats.false_discovery_control, method='bh')",
        "alpha": ALPHA,
        "tests": len(family),
        "family": [name for name, _ in family],
    }


def ordering(paired: dict) -> dict:
    """Does the paper's ordering (Gramian below random) hold, per measure and on all three?

    Per measure: the ``verdict`` (see :func:`verdict`; "holds" only when the FDR-adjusted p < 0.05) and
    the ``direction`` of the paired mean difference gramian − random (``below``, ``above``, ``equal``).
    """
    per = {}
    for meas, c in paired.items():
        diff = c["mean_difference"]
        direction = "equal" if not diff else ("below" if diff < 0 else "above")
        per[meas] = {"direction": direction, "verdict": c.get("verdict") or verdict(c)}
    return {
        "per_measure": per,
        "same_direction": all(v["direction"] == "below" for v in per.values()),
        "holds": all(v["verdict"] == "holds" for v in per.values()),
    }


def example_iteration(g: list[dict], r: list[dict]) -> int:
    """The figure iteration: the first whose Gramian and random pins differ (else 0)."""
    for i, (a, b) in enumerate(zip(g, r, strict=True)):
        if a["pin"] != b["pin"]:
            return i
    return 0


def analyse(config: Config, rows: list[dict], out: str | None = None) -> StudyOutput:
    from pinswarm.experiments import plots

    n = config.runs
    readings = {reading: analyse_reading(config, reading, rows) for reading in READINGS}
    main_random = {reading: _table(rows, reading, MAIN, "random", n) for reading in READINGS}
    sens = sensitivity(config, rows, main_random)
    fdr = correct(readings, sens)
    first = _table(rows, READINGS[0], MAIN, "gramian", n)
    results: dict = {
        "study": STUDY,
        "command": config.command(out),
        "config": {
            "runs": n,
            "seed": config.seed,
            "scenario": config.scenario,
            "duration": config.duration,
            "sensitivity_runs": min(config.sensitivity_runs, n),
        },
        "lead_reading": READINGS[0],
        "readings": readings,
        "iterations": [
            {
                "i": i,
                "seed": first[i]["seed"],
                "start": first[i]["start"],
                "pins": {
                    reading: {
                        m: _table(rows, reading, MAIN, m, n)[i]["pin"] for m in READING_METHODS[reading]
                    }
                    for reading in READINGS
                },
            }
            for i in range(n)
        ],
        "sensitivity": sens,
        "fdr": fdr,
        "paper": PAPER,
    }
    output = StudyOutput(results=results)
    for reading in READINGS:
        res = readings[reading]
        methods = READING_METHODS[reading]
        main = {m: _table(rows, reading, MAIN, m, n) for m in methods}
        ex = res["figure_iteration"]
        series = {m: main[m][ex]["series"] for m in methods}
        pins = {m: main[m][ex]["pin"] for m in methods}
        title = f"{reading} reading, iteration {ex} (seed {main['gramian'][ex]['seed']})"
        per_run = {meas: {m: res["methods"][m][meas]["per_run"] for m in methods} for meas in MEASURES}
        diffs = {meas: np.subtract(per_run[meas]["gramian"], per_run[meas]["random"]) for meas in MEASURES}
        output.figures |= {
            f"{reading}_fig6_tracking_error.png": _writer(plots.tracking_error_figure, series, pins, title),
            f"{reading}_fig7_pin_effort.png": _writer(
                plots.pin_effort_figure, series, pins, title, per_run["pin_effort"]
            ),
            f"{reading}_fig8_distance_travelled.png": _writer(
                plots.distance_boxplot, per_run["distance_travelled"], n
            ),
            f"{reading}_paired_differences.png": _writer(
                plots.paired_differences_figure, diffs, res["paired"], MEASURE_LABEL
            ),
        }
    if sens["variants"]:
        output.figures["fig_sensitivity.png"] = _writer(
            plots.sensitivity_figure, sens, MEASURES, MEASURE_LABEL
        )
    output.report = pin_selection_report.report(results, MEASURE_LABEL, READINGS)
    return output


study = Study(STUDY, scenario_for, measure, batch_key, build_tasks, analyse, replays, replay_row)
run = study.run_study
simulate = study.simulate  # one task alone (tests/engine/test_batched.py compares it with batches)
simulate_batch = study.simulate_batch


def _writer(func, *args):
    """A figure writer ``path -> None`` with its data bound now (not at call time)."""
    return lambda path: func(path, *args)


def headline(res: dict) -> list[str]:
    """The terminal's summary: each reading's Table 2 measures and verdicts."""
    lines = []
    for reading in READINGS:
        r = res["readings"][reading]
        for meas in MEASURES:
            c = r["paired"][meas]
            lines.append(
                f"{reading} {meas}: gramian {fmt(r['methods']['gramian'][meas]['mean'])} random "
                f"{fmt(r['methods']['random'][meas]['mean'])}; Δ(g−r) {fmt(c['mean_difference'])} "
                f"{fmt_ci(c['ci95_difference'])} p {fmt_p(c['p_value'])} q {fmt_p(c['q_value'])}: "
                f"{c['verdict']}"
            )
        o = r["ordering"]
        lines.append(
            f"{reading}: paper ordering (gramian below random on all three) "
            + ("holds" if o["holds"] else "does not hold")
            + (" (same direction, not all significant)" if o["same_direction"] and not o["holds"] else "")
        )
    return lines


READING_TEXT = {
    "pinned": {
        "navigation_term": "γ on the pin's own state (eq 16, second case: classical pinning)",
        "cohesion_term": "none (eq 15 applies to minimal groups only)",
    },
    "minimal": {
        "navigation_term": "γ on the pin's estimate of the group centre (eq 16, first case)",
        "cohesion_term": "every agent, towards its own centre estimate (eq 15)",
    },
}


def protocol(config: Config, reading: str) -> dict:
    """What one reading ran: every choice, the ones the paper leaves open included."""
    duration = protocol_duration(config)
    sc = _load(
        config.scenario,
        {
            "seed": iteration_seed(config.seed, STUDY, 0),
            **READING_OVERRIDES[reading],
            "world.duration": duration,
        },
    )
    region = sc.spec["agents"].get("region")
    wps = np.asarray(sc.explicit_waypoints) - np.asarray(sc.initial_q).mean(axis=0)
    steps = np.linalg.norm(np.diff(np.vstack([[0.0, 0.0], wps]), axis=0), axis=1)
    return {
        "reading": reading,
        "n_agents": sc.n_agents,
        "operators": sc.operators,
        "n_min": sc.n_min,
        "minimal_group": bool(sc.n_agents < 2 * sc.n_min),
        "split": sc.split,
        **READING_TEXT[reading],
        "waypoint_advance": sc.waypoint_rule,
        "reference_velocity": "p_goal = 0" if sc.reference_speed == 0 else f"{sc.reference_speed} m/s",
        "methods": list(READING_METHODS[reading]),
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
        "duration_s": duration,
        "dt_s": sc.dt,
        "comm_delay_ticks": sc.delay_ticks,
        "obstacles": sc.obstacles.n_circles + sc.obstacles.n_walls,
        "error": "‖centroid of the group's live members − current waypoint (q_ref of the pin)‖, RMS over "
        "every tick of the run",
        "pin_effort": "‖u_pin‖ (the pin's whole eq 17 input), mean over every tick",
        "distance_travelled": "per-agent path length (sum of per-tick displacements), mean over agents",
    }
