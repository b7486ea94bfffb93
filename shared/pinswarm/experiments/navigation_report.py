"""The report of the ``navigation`` study (report.md): run 0 beside §4.1, then the outcome's distribution
over the seeds, from the lattice and the random start, under both split rules. Formatted from the
results document only.
"""

from __future__ import annotations

from pinswarm.experiments.common import PAPER_MODEL_NOTE, fmt, fmt_ci

__all__ = ["report"]


def _rate(r: dict) -> str:
    return f"{r['k']}/{r['n']} {fmt_ci(r['ci95'], 2)}"


def _run0(res: dict, model_labels: dict[str, str]) -> list[str]:
    r0 = res["run0"]
    sc = res["scenario"]
    lines = [
        f"## Run 0 beside the paper ({r0['start']} start, {model_labels[r0['model']]}, seed {r0['seed']})",
        "",
        "| | paper | here |",
        "|---|---|---|",
        f"| agents, operators, N_min | 10, 3, 3 | {sc['n_agents']}, {sc['operators']}, {sc['n_min']} |",
        f"| start | random positions | {r0['start']} |",
        f"| splits | 2 (Fig 3c, 3e) | {r0['splits']} at "
        + (
            ", ".join(f"{s['time']:.2f} s ({s['sizes'][0]} \\| {s['sizes'][1]})" for s in r0["split_events"])
            or "—"
        )
        + " |",
        f"| most groups at once | 3 | {r0['max_groups']} |",
        f"| smallest group | ≥ N_min | {r0['min_group_size']} |",
        "| goal reached | yes | "
        + (f"yes, at {fmt(r0['arrival_time'], 2)} s |" if r0["arrived"] else "no |"),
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
    return lines


def _distribution(res: dict, model_labels: dict[str, str], paper_splits: int) -> list[str]:
    cfg = res["config"]
    n = cfg["runs"]
    lines = [
        "",
        f"## Over {n} seeds ({cfg['seed']}…{cfg['seed'] + n - 1}), both starts, both split rules",
        "",
        'Rates with 95 % Wilson intervals (`scipy.stats.binomtest(...).proportion_ci(method="wilson")`), '
        "means with 95 % BCa bootstrap intervals. Split rules: the literal paper model (`params.model = "
        '"paper"`: a non-minimal group splits whenever a metric crosses 0.4) and the default safe model '
        "(splits only near obstacles and after the start settles; stuck groups split; groups merge).",
        "",
        "| start | split rule | splits 0 / 1 / 2 / 3+ | exactly two splits | splits (mean) | goal reached "
        "| arrival time (mean, s) | min clearance (mean; worst) | runs with a penetration | runs with "
        "stranded agents |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for start, by_model in res["summary"].items():
        for model, s in by_model.items():
            h = s["splits_histogram"]
            lines.append(
                f"| {start} | {model} | {h['0']} / {h['1']} / {h['2']} / {h['3+']} | "
                f"{_rate(s['runs_with_paper_splits'])} | {fmt(s['splits']['mean'], 2)} "
                f"{fmt_ci(s['splits']['ci95'], 2)} | {_rate(s['arrived'])} | "
                f"{fmt(s['arrival_time']['mean'], 1)} | {fmt(s['min_obstacle_clearance']['mean'], 3)} m; "
                f"{fmt(s['worst_obstacle_clearance'], 3)} m | {_rate(s['runs_with_penetration'])} | "
                f"{_rate(s['runs_with_stranded'])} |"
            )
    lines += ["", f"Which start gives the paper's {paper_splits} splits:", ""]
    for model, ps in res["paper_splits"].items():
        parts = ", ".join(f"{start} {r['k']}/{r['n']}" for start, r in ps["rates"].items())
        best = ps["most_often"]
        lines.append(
            f"- {model_labels[model]}: "
            + (f"the {best} start, most often ({parts})." if best else f"neither start ({parts}).")
        )
    return lines


def report(res: dict, model_labels: dict[str, str], paper_splits: int, paper_scenario: str) -> str:
    """report.md of the results ``res``; the study's vocabulary as arguments: the split rules' labels,
    the paper's split count (Fig 4) and the bundled scenario of §4.1."""
    name = res["scenario"].get("name", res["config"]["scenario"])
    own = res["config"]["scenario"] != paper_scenario  # the user's scenario, not the paper's §4.1 layout
    lines = [
        f"# navigation — {name}" if own else "# navigation — paper §4.1 (Figs 3–5)",
        "",
        *(
            [
                f"This run is the scenario `{name}`, not the paper's §4.1 layout (`{paper_scenario}`): the "
                "paper column is the paper's own run, for reference only.",
                "",
            ]
            if own
            else []
        ),
        PAPER_MODEL_NOTE.replace("Runs use", "Run 0 and the figures use")
        + " The distribution below also runs the default (safe) model's split rule.",
        "",
        "Every number on this page comes from this command:",
        "",
        "```sh",
        res["command"],
        "```",
        "",
        "The paper's agents start \"in random positions\"; the scenario's own start is "
        f"`{res['scenario']['start']}`."
        + ("" if own else " Its obstacle layout is the scenario's (the paper gives no coordinates)."),
        "",
        *_run0(res, model_labels),
        *_distribution(res, model_labels, paper_splits),
        "",
        "## Figures (run 0)",
        "",
        "- `fig3_snapshots.png` — start, every split, end: edges, groups (colours), pins (stars), virtual "
        "nodes (the pin's own estimate, crosses), obstacles (grey; dotted: r' inflation), planned paths "
        "(dashed), broken edges (red dotted), the last 12 s of trail (Fig 3).",
        "- `fig4_connectivity_metric.png` — m_i of every agent, the threshold, the splits (red), and the "
        "time a minimal group exists (green) (Fig 4).",
        "- `fig5_minimal_group.png` — the minimal group that came closest to an obstacle (Fig 5).",
        "",
    ]
    return "\n".join(lines)
