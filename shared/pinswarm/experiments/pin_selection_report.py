"""The report of the ``pin-selection`` study (report.md): both readings of §4.2, Table 2 beside the
paper's, the verdicts, the sensitivity analysis. Pure formatting of the results document: every number
printed here is read from ``results.json``'s content (tests compare the two). The study's vocabulary (its
measures' labels, its readings) comes in as arguments: this module imports nothing of the study.
"""

from __future__ import annotations

from pinswarm.experiments.common import PAPER_MODEL_NOTE, fmt, fmt_ci, fmt_p

__all__ = ["report", "table2_rows", "verdict_line"]

WHY_PINNED = (
    "§4.2 never states its operator count, and the choice decides whether the pin can matter at all. "
    'The `pinned` reading is the more faithful one, and leads: §4 states "#operators = 3" in the '
    "paragraph just before the protocol (so N_min = 3 and the 9-agent group is not minimal), the "
    'protocol applies "the navigational term … on the control law of the pin node" (eq 16\'s second '
    "case, classical pinning), and the paper's explanations only make sense when γ acts on the pin's "
    'own state: the random pin "moved slower", a pin "at one end of the network … may cause the whole '
    'group to rotate", the Gramian pin needs "less energy to translate the group", and the conclusion '
    'speaks of "applying the navigational control term in only one node". Under the `minimal` reading '
    "(one operator, N_min = 9) the pin steers its estimate of the centre and every agent gets the "
    "cohesion term; the α-forces are antisymmetric and the cohesion terms sum to zero, so the centroid "
    "obeys q̄'' = (c₁ᵞ(w − q̂) − c₂ᵞ p̂)/N whoever the pin is: with an exact centre the RMS ordering "
    "cannot hold by construction, and only the pin's estimate lag (the link delay) can separate the pins."
)


def _mean_ci(d: dict, digits: int = 4) -> str:
    return f"{fmt(d['mean'], digits)} {fmt_ci(d['ci95'], digits)}"


def _cell(text: object) -> str:
    """Text for a Markdown table cell (a bare ``|`` would end the cell)."""
    return str(text).replace("|", "\\|")


def _region(region: dict | None) -> str:
    if not region:
        return "the scenario's start"
    w, h = region["xmax"] - region["xmin"], region["ymax"] - region["ymin"]
    return f"a {w:g} × {h:g} m square"


def verdict_line(label: str, c: dict) -> str:
    """One measure's verdict: the word, then the numbers it rests on."""
    return (
        f"{label}: **{c['verdict']}** (Δ gramian − random {fmt(c['mean_difference'])} "
        f"{fmt_ci(c['ci95_difference'])}, Wilcoxon p = {fmt_p(c['p_value'])}, FDR-adjusted q = "
        f"{fmt_p(c['q_value'])}; Gramian lower in {c['wins']} of {c['n']} iterations, tied in {c['ties']})"
    )


def table2_rows(res: dict, paper: dict, labels: dict[str, str]) -> list[str]:
    """Table 2 beside the paper's for one reading (one row per measure of ``labels``, in its order)."""
    methods = res["protocol"]["methods"]
    has_degree = "degree" in methods
    head = "| measure | paper random | paper gramian | random | gramian |"
    head += " degree |" if has_degree else ""
    head += " Δ gramian − random | p | q (BH) | lower / tied / higher | verdict |"
    lines = [head, "|---" * (head.count("|") - 1) + "|"]
    for meas, label in labels.items():
        ref = paper[meas]
        pr_r, pr_g = (fmt(ref["random"]), fmt(ref["gramian"])) if isinstance(ref, dict) else ("—", "lower")
        c = res["paired"][meas]
        m = res["methods"]
        row = f"| {label} | {pr_r} | {pr_g} | {_mean_ci(m['random'][meas])} | "
        row += f"{_mean_ci(m['gramian'][meas])} |"
        row += f" {_mean_ci(m['degree'][meas])} |" if has_degree else ""
        row += (
            f" {fmt(c['mean_difference'])} {fmt_ci(c['ci95_difference'])} | {fmt_p(c['p_value'])} | "
            f"{fmt_p(c['q_value'])} | {c['wins']} / {c['ties']} / {c['losses']} | {c['verdict']} |"
        )
        lines.append(row)
    return lines


def _protocol_rows(pr: dict, n: int) -> list[str]:
    return [
        "| choice | used here | paper |",
        "|---|---|---|",
        f"| agents, operators, N_min | {pr['n_agents']}, {pr['operators']}, {pr['n_min']} "
        f"({'one minimal group' if pr['minimal_group'] else 'the group is not minimal'}; splitting "
        f"{'on' if pr['split'] else 'off'}) | 9, not stated (§4: 3 operators) |",
        f"| navigation term | {_cell(pr['navigation_term'])} | eq 16 on the pin node |",
        f"| cohesion term | {_cell(pr['cohesion_term'])} | eq 15 in minimal groups |",
        f"| waypoint advances on | {pr['waypoint_advance']} (within {fmt(pr['acceptance_radius'], 2)} m) | "
        "not given |",
        f"| reference velocity | {pr['reference_velocity']} | not given |",
        f"| start | uniform random in {_region(pr['start_region'])}, redrawn until the r = "
        f"{pr['connected_start_range_r']} m proximity graph is connected | random, connected |",
        f"| Gramian horizon T (eq 12) | {_cell(pr['gramian_horizon_T'])}; {pr['gramian_adjacency']} | "
        "not given |",
        f"| waypoint path | {pr['waypoints']['count']} waypoints, {pr['waypoints']['shape']}, "
        f"{fmt(pr['waypoints']['spacing'], 2)} m apart from the start centroid | 1 m apart |",
        f"| duration, dt, Δt | {fmt(pr['duration_s'], 1)} s, {pr['dt_s']} s, {pr['comm_delay_ticks']} tick "
        "| 30 s, not given, not given |",
        f"| iterations | {n}; {', '.join(pr['methods'])} from the same start each time | 100 |",
    ]


def _reading_section(
    name: str, res: dict, paper: dict, n: int, lead: bool, labels: dict[str, str]
) -> list[str]:
    o = res["ordering"]
    pp = res["paired_progress"]
    m = res["methods"]
    gap = res["gap_vs_offset"]
    overall = (
        "**holds** on all three measures"
        if o["holds"]
        else "**does not hold** on all three measures"
        + (" (same direction everywhere, not all significant)" if o["same_direction"] else "")
    )
    lines = [
        f"## Reading `{name}`" + (" (the lead)" if lead else ""),
        "",
        *_protocol_rows(res["protocol"], n),
        "",
        f"### Table 2 beside the paper's ({n} iterations)",
        "",
        *table2_rows(res, paper, labels),
        "",
        "### Verdicts",
        "",
        *[f"- {verdict_line(label, res['paired'][meas])}." for meas, label in labels.items()],
        "",
        f"The paper's ordering — Gramian below random on all three measures — {overall} under this reading.",
        "",
        f"Centroid progress towards the goal: gramian {fmt(m['gramian']['progress']['mean'])} m, random "
        f"{fmt(m['random']['progress']['mean'])} m (Δ {fmt(pp['mean_difference'])} "
        f"{fmt_ci(pp['ci95_difference'])} m, p = {fmt_p(pp['p_value'])}; not in the corrected family). "
        f"The random pin equals the Gramian pin in {res['same_pin']['random']} of {n} iterations "
        "(identical runs, counted as ties)"
        + (f"; the degree pin in {res['same_pin']['degree']}." if "degree" in res["same_pin"] else "."),
    ]
    if gap["spearman_rho"] is not None:
        lines.append(
            f"The RMS gap (random − gramian) against the pins' offset gap from the start centroid: Spearman "
            f"ρ = {fmt(gap['spearman_rho'], 2)} (p = {fmt_p(gap['p_value'])}, {gap['n']} iterations whose "
            "pins differ)."
        )
    if "paired_degree" in res:
        lines += [
            "",
            "Gramian against the degree baseline (paired Wilcoxon, not in the corrected family):",
            "",
            "| measure | Δ gramian − degree | p | lower / tied / higher |",
            "|---|---|---|---|",
        ]
        for meas, label in labels.items():
            c = res["paired_degree"][meas]
            lines.append(
                f"| {label} | {fmt(c['mean_difference'])} {fmt_ci(c['ci95_difference'])} | "
                f"{fmt_p(c['p_value'])} | {c['wins']} / {c['ties']} / {c['losses']} |"
            )
    lines += [
        "",
        f"Figures: `{name}_fig6_tracking_error.png` (iteration {res['figure_iteration']}, the first whose "
        f"Gramian and random pins differ; whole run and the last 10 s), `{name}_fig7_pin_effort.png`, "
        f"`{name}_fig8_distance_travelled.png` (boxplot over the {n} iterations), "
        f"`{name}_paired_differences.png`.",
        "",
    ]
    return lines


def _sensitivity_section(
    sens: dict, readings: dict, n: int, labels: dict[str, str], order: list[str]
) -> list[str]:
    lead = sens["lead_reading"]
    lines = [
        f"## Sensitivity ({sens['runs']} iterations per variant; one choice changed from the `{lead}` "
        "protocol)",
        "",
        "Each cell: Δ gramian − random [95 % BCa interval], FDR-adjusted q, verdict. The protocol rows "
        f"are the readings' own {n} iterations.",
        "",
        "| variant | reading | runs | " + " | ".join(labels.values()) + " |",
        "|---|---|---|" + "---|" * len(labels),
    ]

    def cells(measures: dict) -> str:
        return " | ".join(
            f"{fmt(c['mean_difference'])} {fmt_ci(c['ci95_difference'])}, q = {fmt_p(c['q_value'])}, "
            f"{c['verdict']}"
            for c in (measures[m] for m in labels)
        )

    for name in order:
        lines.append(f"| protocol | {name} | {n} | {cells(readings[name]['paired'])} |")
    for v in sens["variants"]:
        label = v["name"]
        if "same_pin_as_protocol_T" in v:
            label += f" (same pin as T = |S| in {v['same_pin_as_protocol_T']}/{v['runs']})"
        lines.append(f"| {_cell(label)} | {v['reading']} | {v['runs']} | {cells(v['measures'])} |")
    acc = {v["value"]: v for v in sens["variants"] if v["parameter"] == "acceptance_radius"}
    if acc:
        base = readings[lead]["methods"]["gramian"]["rms_error"]["mean"]
        spread = ", ".join(
            f"{fmt(r, 2)} m → {fmt(acc[r]['measures']['rms_error']['gramian_mean'], 3)} m"
            for r in sorted(acc)
        )
        lines += [
            "",
            "The absolute RMS error is not comparable with Table 2's 0.66 m: it is measured against the "
            "waypoint in force, which jumps 1 m further each time the group's centre comes within the "
            "acceptance radius, so it is a sawtooth whose size the radius alone sets (Gramian pin, "
            f"`{lead}` reading: {fmt(readings[lead]['protocol']['acceptance_radius'], 2)} m → "
            f"{fmt(base, 3)} m; "
            f"{spread}). The paper gives neither its radius nor how its target advanced.",
        ]
    lines += [
        "",
        "T = 2 makes trace W_j = 1 + degree, so the Gramian rule becomes the degree rule; large T ranks the "
        "nodes by the leading eigenvector of A. The minimal reading's `delay=0` variant uses the exact "
        "centre (eq 13): its RMS differences are rounding noise (largest |Δ| "
        + ", ".join(
            fmt(v["measures"]["rms_error"]["max_abs_difference"])
            for v in sens["variants"]
            if v["parameter"] == "comm_delay_ticks"
        )
        + " m).",
        "",
        "Figure: `fig_sensitivity.png` (the differences under each variant).",
        "",
    ]
    return lines


def report(res: dict, labels: dict[str, str], readings: tuple[str, ...]) -> str:
    """report.md of the results ``res``: ``labels`` maps each measure to its label (in table order),
    ``readings`` names the readings (the lead, ``res["lead_reading"]``, goes first)."""
    n = res["config"]["runs"]
    fdr = res["fdr"]
    lead = res["lead_reading"]
    lines = [
        "# pin-selection — paper §4.2 (Table 2, Figs 6–8) under both readings",
        "",
        PAPER_MODEL_NOTE,
        "",
        "Every number on this page comes from this command (`--jobs` changes only the wall time):",
        "",
        "```sh",
        res["command"],
        "```",
        "",
        "Intervals are 95 % BCa bootstrap intervals of the mean (`scipy.stats.bootstrap`, 10 000 resamples, "
        "seeded); p is the two-sided Wilcoxon signed-rank test of the paired differences; q is p adjusted "
        f"for the {fdr['tests']} Gramian-vs-random tests of this page (both readings and every sensitivity "
        f"variant, three measures each) with {fdr['method']}. A verdict is **holds** only when the "
        f'Gramian is lower and q < {fdr["alpha"]}; otherwise "same direction, not significant", '
        '"opposite" (higher, not significant) or "opposite, significant".',
        "",
        "## Which reading",
        "",
        WHY_PINNED,
        "",
    ]
    order = [lead] + [r for r in readings if r != lead]
    for name in order:
        lines += _reading_section(name, res["readings"][name], res["paper"], n, name == lead, labels)
    if res["sensitivity"]["variants"]:
        lines += _sensitivity_section(res["sensitivity"], res["readings"], n, labels, order)
    return "\n".join(lines)
