"""Statistics and report of the ``missions`` study: per-family and overall tables, paired tests, the CSV.

* Rates (arrival, safe runs, collisions, penetrations, spurious splits, stranded agents) carry 95 %
  Wilson intervals (``scipy.stats.binomtest(k, n).proportion_ci(method="wilson")``).
* Paired comparisons between two models on the same missions: the discordant counts and McNemar's exact
  test (binomial on the discordant pairs, :func:`pinswarm.experiments.stats.mcnemar_exact`), with the
  paired bootstrap interval of the rate difference (:func:`.stats.paired_rate_difference`).
* Continuous measures: n, mean, median, min, max and the bootstrap interval of the mean
  (:func:`~pinswarm.experiments.stats.describe`).

Outputs: ``results.json`` (every number, deterministic), ``report.md``, ``runs.csv`` (one row per mission ×
model; ``pandas.read_csv`` reads it, empty cells are missing values) and ``fig_<family>.png``.
"""

from __future__ import annotations

import csv
import io

import numpy as np

from pinswarm.experiments import stats
from pinswarm.experiments.common import bootstrap_seed as study_seed
from pinswarm.experiments.common import fmt, fmt_ci, fmt_p

RATES = {
    "arrived": "arrived (every live agent within the arrival radius)",
    "safe_run": "safe run (no collision, penetration or wall crossing)",
    "arrived_safely": "arrived and safe",
    "at_goal_final": "every live agent within the radius at the end",
    "collided": "runs with a collision (closer than d_safe)",
    "penetrated": "runs with a penetration (inside a circle or through a wall)",
    "spurious_any": "runs with a spurious split",
    "stranded_any": "runs with stranded agents",
    "off_map_any": "runs with agents off the map",
}
MEASURES = {
    "time_to_goal": "time to goal [s] (arrived runs)",
    "min_separation": "closest approach of two agents [m]",
    "min_clearance": "closest approach to an obstacle [m] (< 0: inside)",
    "agent_ticks_below_d_safe": "agent-ticks closer than d_safe to another agent",
    "obstacle_penetrations": "agent-ticks inside an obstacle",
    "max_penetration_depth": "deepest penetration [m]",
    "wall_crossings": "wall crossings (agent moves through a wall)",
    "splits": "splits",
    "spurious_splits": "spurious splits",
    "stranded_max": "most stranded agents at once",
    "operators_used": "operators used (most groups at once)",
    "off_map_max": "most agents off the map at once",
    "off_map_final": "agents off the map at the end",
    "safety_filter_agent_ticks": "agent-ticks the safety filter changed the input",
    "safety_infeasible_agent_ticks": "agent-ticks the safety filter was infeasible",
}
PAIRED = ("arrived", "safe_run", "arrived_safely")
CSV_COLUMNS = (
    "mission",
    "family",
    "n_agents",
    "operators",
    "start",
    "mission_seed",
    "scenario_seed",
    "route_length",
    "duration",
    "arrival_radius",
    "model",
    "arrived",
    "time_to_goal",
    "at_goal_final",
    "max_final_distance",
    "min_separation",
    "min_clearance",
    "min_clearance_obstacle",
    "agent_ticks_below_d_safe",
    "collided",
    "obstacle_penetrations",
    "max_penetration_depth",
    "wall_crossings",
    "penetrated",
    "unsafe",
    "safe_run",
    "arrived_safely",
    "safety_filter_agent_ticks",
    "safety_infeasible_agent_ticks",
    "splits",
    "spurious_splits",
    "spurious_any",
    "stranded_max",
    "stranded_final",
    "stranded_any",
    "operators_used",
    "off_map_max",
    "off_map_final",
    "off_map_any",
)


def bootstrap_seed(seed: int, *names) -> int:
    return study_seed("missions", seed, *names)


def _num(v) -> float:
    return float("nan") if v is None else float(v)


def describe(values, seed: int) -> dict:
    x = np.array([_num(v) for v in values], dtype=float)
    d = stats.describe(x, seed, per_run=False)
    fin = x[np.isfinite(x)]
    d["min"] = float(fin.min()) if fin.size else None
    d["max"] = float(fin.max()) if fin.size else None
    d["total"] = float(fin.sum()) if fin.size else None
    return d


def derived(row: dict) -> dict:
    """The run row with the derived flags of the rates."""
    return {
        **row,
        "safe_run": not row["unsafe"],
        "arrived_safely": bool(row["arrived"] and not row["unsafe"]),
        "spurious_any": row["spurious_splits"] > 0,
        "stranded_any": row["stranded_max"] > 0,
        "off_map_any": row["off_map_max"] > 0,
    }


def block(rows: list[dict], seed: int) -> dict:
    """Rates and measures of a set of runs of one model."""
    return {
        "runs": len(rows),
        "rates": {k: stats.rate([bool(r[k]) for r in rows]) for k in RATES},
        "measures": {k: describe([r[k] for r in rows], bootstrap_seed(seed, k)) for k in MEASURES},
    }


def paired(a_rows: dict[int, dict], b_rows: dict[int, dict], seed: int) -> dict:
    """Model a against model b on the missions both ran: per flag, both/only a/only b/neither, the rate
    difference a − b with its paired bootstrap interval and McNemar's exact p."""
    common = sorted(set(a_rows) & set(b_rows))
    out: dict = {"n": len(common)}
    for j, k in enumerate(PAIRED):
        a = [bool(a_rows[i][k]) for i in common]
        b = [bool(b_rows[i][k]) for i in common]
        d = stats.paired_rate_difference(a, b, bootstrap_seed(seed, "paired", j), n_boot=2000)
        d["both"] = int(sum(x and y for x, y in zip(a, b, strict=True)))
        d["neither"] = int(sum(not x and not y for x, y in zip(a, b, strict=True)))
        out[k] = d
    return out


def figure_writer(panels, models, labels, fam, k):
    from pinswarm.experiments import plots

    def write(path):
        plots.mission_grid_figure(
            path,
            panels,
            models,
            labels,
            f"missions — family '{fam}': the first {k} missions, every model from the same start",
        )

    return write


def figure_panels(fam: str, results: dict, by_model, figure_data, models) -> list[dict]:
    panels = []
    for mr in results["missions"]:
        if mr["family"] != fam or mr["i"] not in figure_data:
            continue
        i = mr["i"]
        sc = mr["scenario"]
        region = _start_region(mr)
        runs = {}
        for m in models:
            if m not in figure_data[i]:
                continue
            row = by_model[m][i]
            fd = figure_data[i][m]
            status = f"arrived {fmt(row['time_to_goal'], 1)} s" if row["arrived"] else "not arrived"
            runs[m] = {
                **fd,
                "splits": row["split_events"],
                "title": f"{status}; sep {fmt(row['min_separation'], 2)} m, clear "
                f"{fmt(row['min_clearance'], 2)} m\npenetr. {row['obstacle_penetrations']}, walls crossed "
                f"{row['wall_crossings']}, splits {row['splits']} ({row['spurious_splits']} spurious)",
            }
        panels.append(
            {
                "map": {
                    "obstacles": sc["obstacles"],
                    "bounds": sc["world"]["bounds"],
                    "goal": sc["goal"]["position"],
                    "radius": mr["arrival_radius"],
                    "start_region": region,
                    "title": f"mission {i}: N = {mr['n_agents']}, {mr['operators']} op., {mr['start']}",
                },
                "runs": runs,
            }
        )
    return panels


def _start_region(mr: dict) -> dict:
    agents = mr["scenario"]["agents"]
    if "region" in agents:
        return agents["region"]
    q = np.asarray(agents["positions"])
    return {
        "xmin": float(q[:, 0].min()),
        "xmax": float(q[:, 0].max()),
        "ymin": float(q[:, 1].min()),
        "ymax": float(q[:, 1].max()),
    }


# ------------------------------------------------------------------------------------------------ CSV


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool | np.bool_):
        return "True" if v else "False"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def runs_csv(results: dict) -> str:
    """One row per mission × model (columns ``CSV_COLUMNS``)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for run in results["runs"]:
        for m in results["config"]["models"]:
            if m not in run:
                continue
            row = {**run, **run[m], "mission": run["i"], "model": m}
            w.writerow([_cell(row.get(c)) for c in CSV_COLUMNS])
    return buf.getvalue()


# --------------------------------------------------------------------------------------------- report


def _rate_cell(r: dict) -> str:
    if not r["n"]:
        return "—"
    return f"{r['k']}/{r['n']} = {fmt(r['rate'], 2)} {fmt_ci(r['ci95'], 2)}"


def _table(blocks: dict, models, labels) -> list[str]:
    lines = [
        "| measure | " + " | ".join(labels[m] for m in models) + " |",
        "|---|" + "---|" * len(models),
    ]
    for k, name in RATES.items():
        lines.append(f"| {name} | " + " | ".join(_rate_cell(blocks[m]["rates"][k]) for m in models) + " |")
    for k, name in MEASURES.items():
        cells = []
        for m in models:
            d = blocks[m]["measures"][k]
            if not d["n"]:
                cells.append("—")
            elif k in ("min_separation", "min_clearance"):
                cells.append(f"min {fmt(d['min'], 3)}, median {fmt(d['median'], 3)}")
            elif k == "max_penetration_depth":
                cells.append(f"max {fmt(d['max'], 3)}, mean {fmt(d['mean'], 3)}")
            elif k == "time_to_goal":
                cells.append(f"median {fmt(d['median'], 1)}, mean {fmt(d['mean'], 1)} (n = {d['n']})")
            else:
                cells.append(f"mean {fmt(d['mean'], 2)}, total {fmt(d['total'], 0)}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return lines


def _paired_rows(scope: str, comps: dict, labels) -> list[str]:
    lines = []
    for key, c in comps.items():
        a, b = key.split("_vs_")
        for k in PAIRED:
            d = c[k]
            if not d["n"]:
                continue
            lines.append(
                f"| {scope} | {labels[a]} vs {labels[b]} | {k.replace('_', ' ')} | {d['n']} | {d['both']} | "
                f"{d['only_a']} | {d['only_b']} | {d['neither']} | {fmt(d['difference'], 3)} "
                f"{fmt_ci(d['ci95'], 3)} | {fmt_p(d['mcnemar_p'])} |"
            )
    return lines


def report(res: dict, labels: dict) -> str:
    cfg, pr = res["config"], res["protocol"]
    models = cfg["models"]
    n = len(res["missions"])
    dur = pr["duration"]
    sizes = sorted({mr["n_agents"] for mr in res["missions"]})
    ops = sorted({mr["operators"] for mr in res["missions"]})
    lines = [
        "# missions — arrival and safety on maps nobody tuned",
        "",
        "Regenerate every number and figure on this page with:",
        "",
        "```sh",
        res["command"],
        "```",
        "",
        "## Protocol",
        "",
        f"- {n} missions (map + start), families {', '.join(cfg['families'])}; N in "
        f"{', '.join(map(str, sizes))}, {ops[0]}–{ops[-1]} operators, "
        f"{' and '.join(sorted({mr['start'] for mr in res['missions']}))} starts ({pr['design']}). "
        "Maps by `pinswarm.experiments.mission_maps` (seeded; its docstring lists every drawn range); "
        "each map is kept only if the planner the operators use (RRT, inflation r') "
        "finds a route from the start centroid to the goal. The start region is at least r = 1.3 m from "
        "every obstacle and the arrival disc is free.",
        "- Models, on the same maps from the same starts: "
        + "; ".join(
            f"**{m}** = {v['label']} (params.model = {v['model']}, split = {v['split']}, informed = "
            f"{v['informed']})"
            for m, v in pr["models"].items()
        )
        + ". Informed flocking is Olfati-Saber's classic flocking with a γ-agent for every agent: "
        "`control.informed = true` (every agent steers to the current waypoint of one operator's path) "
        'with the literal model (`params.model = "paper"`) and no splitting.',
        f"- Duration per mission: the planned route at {dur['speed_m_s']} m/s plus "
        f"{fmt(dur['slack_s'], 0)} s, rounded up to {fmt(dur['step_s'], 0)} s, between "
        f"{fmt(dur['min_s'], 0)} and {fmt(dur['cap_s'], 0)} s"
        + (
            f"; this **quick** smoke set cuts every mission to {fmt(dur['quick_cap_s'], 0)} s (arrival is "
            "then rare: it is a smoke test, not a benchmark)"
            if cfg["quick"]
            else ""
        )
        + ".",
        f"- Arrival: {pr['arrival']}; time to goal = the first such tick. Safety figures from the run "
        f"summary over the recorded ticks (every {pr['recorded_every_ticks']} ticks = "
        f"{pr['recorded_every_ticks'] * 0.02:g} s; wall crossings from the motion between recorded ticks): "
        "collision = two agents closer than d_safe = 0.3 m; penetration = a live agent inside a circle or "
        "moving through a wall; a safe run has neither. Spurious split: "
        f"{pr['spurious_split']}. Stranded: live agents in a network component holding no pin. Off the map: "
        "live agents outside the map's bounds (the bounds limit the planner, not the agents).",
        "- Rates: 95 % Wilson intervals. Paired comparisons: McNemar's exact test on the discordant "
        "missions, and the rate difference with a paired bootstrap interval.",
    ]
    if "informed" in models and pr["informed_missions"] < n:
        lines.append(
            f"- **Informed flocking ran on the first {pr['informed_missions']} of the {n} missions only** "
            "(`--informed-runs`: all three models on every mission do not fit the default set's 15-minute "
            "budget on 2 cores; the safe default and the paper model run all of them). Its rates are over "
            "those missions, and every comparison with it pairs those missions only."
        )
    s = res["summary"]
    lines += ["", "## Overall", "", *_table(s["overall"], models, labels), ""]
    lines += ["## By swarm size", ""]
    lines += [
        "| N | measure | " + " | ".join(labels[m] for m in models) + " |",
        "|---|---|" + "---|" * len(models),
    ]
    for size, blocks in s["by_size"].items():
        for k in ("arrived", "safe_run", "collided", "penetrated"):
            lines.append(
                f"| {size} | {k.replace('_', ' ')} | "
                + " | ".join(_rate_cell(blocks[m]["rates"][k]) for m in models)
                + " |"
            )
    lines.append("")
    for fam, blocks in s["by_family"].items():
        lines += [
            f"## Family `{fam}`",
            "",
            *_table(blocks, models, labels),
            "",
            f"Figure: `fig_{fam}.png`.",
            "",
        ]
    lines += [
        "## Paired comparisons (same missions)",
        "",
        "both / only A / only B / neither count the missions by the flag of model A and model B; the "
        "difference is rate(A) − rate(B); p is McNemar's exact test.",
        "",
        "| scope | A vs B | flag | missions | both | only A | only B | neither | difference [95 % CI] | p |",
        "|---|---|---|---|---|---|---|---|---|---|",
        *_paired_rows("overall", res["paired"]["overall"], labels),
    ]
    for fam, comps in res["paired"]["by_family"].items():
        lines += _paired_rows(fam, comps, labels)
    lines += [
        "",
        "## Files",
        "",
        "- `results.json` — every number: missions (with their scenario mappings), runs, summaries, tests.",
        "- `runs.csv` — one row per mission × model (`pandas.read_csv('runs.csv')`).",
        "- `fig_<family>.png` — per family, the first missions (rows) under every model (columns): "
        "obstacles, start region, goal and arrival radius, trajectories, end positions (colour = group), "
        "splits (filled red diamond; hollow: spurious).",
        "",
    ]
    return "\n".join(lines)
