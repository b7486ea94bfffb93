"""Figures of the studies (matplotlib, Agg backend). Plotting only: every function takes data the studies
computed and writes one PNG; nothing here simulates or computes a statistic.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.patches import Circle as CirclePatch  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

METHOD_STYLE = {
    "gramian": {"color": "tab:blue", "label": "Gramian"},
    "random": {"color": "tab:red", "label": "random"},
    "degree": {"color": "tab:gray", "label": "degree (baseline)", "linestyle": "--"},
}
DPI = 120


def _save(fig, path: Path) -> None:
    fig.savefig(path, dpi=DPI, bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)


def _style(method: str) -> dict:
    return dict(METHOD_STYLE.get(method, {"label": method}))


def _finite(values) -> np.ndarray:
    x = np.asarray([np.nan if v is None else v for v in values], dtype=float)
    return x[np.isfinite(x)]


# ------------------------------------------------------------------------------------- pin selection


def tracking_error_figure(path: Path, series: dict, pins: dict, title: str) -> None:
    """Fig 6: ‖centroid − current waypoint‖ over time for one iteration, whole run and last 10 s."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 4), gridspec_kw={"width_ratios": [3, 2]})
    for m, s in series.items():
        st = _style(m)
        st["label"] = f"{st['label']} pin (agent {pins[m]})"
        for ax in axes:
            ax.plot(s["t"], s["error"], lw=1.2, **st)
    t_end = float(series[next(iter(series))]["t"][-1])
    axes[1].set_xlim(max(0.0, t_end - 10.0), t_end)
    axes[0].set_title(f"Tracking error of the group centre, {title}")
    axes[1].set_title("last 10 s (as in the paper's Fig 6)")
    for ax in axes:
        ax.set_xlabel("time [s]")
        ax.set_ylabel("‖centroid − current waypoint‖ [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    _save(fig, path)


def pin_effort_figure(path: Path, series: dict, pins: dict, title: str, per_run: dict) -> None:
    """Fig 7: ‖u_pin‖ over time for one iteration, and the per-run mean effort of every iteration."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 4), gridspec_kw={"width_ratios": [3, 1.3]})
    for m, s in series.items():
        st = _style(m)
        st["label"] = f"{st['label']} pin (agent {pins[m]})"
        axes[0].plot(s["t"], s["effort"], lw=1.0, **st)
    axes[0].set_yscale("log")
    axes[0].set_xlabel("time [s]")
    axes[0].set_ylabel("‖u_pin‖ [m/s²]")
    axes[0].set_title(f"Control effort of the pin, {title}")
    axes[0].grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=8)
    _boxplot(axes[1], per_run)
    axes[1].set_ylabel("mean ‖u_pin‖ per run [m/s²]")
    axes[1].set_title(f"all {len(next(iter(per_run.values())))} iterations")
    _save(fig, path)


def _boxplot(ax, per_run: dict) -> None:
    names = list(per_run)
    data = [_finite(per_run[m]) for m in names]
    bp = ax.boxplot(data, tick_labels=[_style(m)["label"].split(" ")[0] for m in names], showmeans=True)
    for patch, m in zip(bp["boxes"], names, strict=True):
        patch.set_color(_style(m).get("color", "k"))
    rng = np.random.default_rng(0)  # jitter of the dots only (display)
    for k, d in enumerate(data):
        ax.scatter(
            k + 1 + rng.uniform(-0.12, 0.12, d.size),
            d,
            s=6,
            alpha=0.35,
            color=_style(names[k]).get("color", "k"),
        )
    ax.grid(alpha=0.3, axis="y")


def distance_boxplot(path: Path, per_run: dict, n: int) -> None:
    """Fig 8: boxplot of the mean distance travelled per iteration."""
    fig, ax = plt.subplots(figsize=(6, 4.5))
    _boxplot(ax, per_run)
    ax.set_ylabel("mean distance travelled by the agents [m]")
    ax.set_title(f"Distance travelled, {n} iterations (Fig 8)")
    _save(fig, path)


def paired_differences_figure(path: Path, diffs: dict, paired: dict, labels: dict) -> None:
    """Per-iteration gramian − random differences of each measure (below 0: the Gramian pin is better)."""
    fig, axes = plt.subplots(1, len(diffs), figsize=(4.4 * len(diffs), 3.8), layout="constrained")
    for ax, (meas, d) in zip(np.atleast_1d(axes), diffs.items(), strict=True):
        d = _finite(d)
        c = paired[meas]
        ax.hist(d, bins=30, color="tab:purple", alpha=0.75)
        ax.axvline(0.0, color="k", lw=1)
        ax.axvline(c["mean_difference"], color="tab:orange", lw=2, label="mean Δ")
        ax.axvspan(*c["ci95_difference"], color="tab:orange", alpha=0.25, label="95 % CI")
        ax.set_xlabel(f"Δ {labels[meas]}")
        ax.set_ylabel("iterations")
        ax.set_title(f"gramian − random: p = {c['p_value']:.3g}, win {c['win_rate']:.2f}", fontsize=10)
        ax.legend(fontsize=8)
    _save(fig, path)


def sensitivity_figure(path: Path, sensitivity: dict, measures, labels: dict) -> None:
    """Forest plot: the paired mean difference gramian − random (95 % CI) under each variant."""
    variants = sensitivity["variants"]
    fig, axes = plt.subplots(
        1, len(measures), figsize=(4.6 * len(measures), 0.45 * len(variants) + 1.8), sharey=True
    )
    y = np.arange(len(variants))[::-1]
    for ax, meas in zip(np.atleast_1d(axes), measures, strict=True):
        for yy, v in zip(y, variants, strict=True):
            c = v["measures"][meas]
            lo, hi = c["ci95_difference"]
            if c["mean_difference"] == 0:
                color = "0.5"  # no difference in any run
            elif c["significant"]:
                color = "tab:green"
            elif c.get("significantly_above"):
                color = "darkred"
            else:
                color = "tab:blue" if c["gramian_below_random"] else "tab:red"
            ax.plot([lo, hi], [yy, yy], color=color, lw=2)
            ax.plot(c["mean_difference"], yy, "o", color=color)
        ax.axvline(0.0, color="k", lw=1)
        ax.xaxis.set_major_locator(MaxNLocator(nbins=4))
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-2, 3))
        ax.set_xlabel(f"Δ gramian − random\n{labels[meas]}")
        ax.grid(alpha=0.3, axis="x")
    np.atleast_1d(axes)[0].set_yticks(y, [v["name"] for v in variants], fontsize=8)
    fig.suptitle(
        f"Sensitivity of the Gramian-vs-random difference ({sensitivity['runs']} iterations each; "
        "left of 0 = Gramian better)\ngreen / dark red: significantly lower / higher; blue / red: lower / "
        "higher, not significant; grey: identical in every run",
        fontsize=10,
    )
    _save(fig, path)


# ---------------------------------------------------------------------------------------- navigation


GROUP_COLOURS = plt.get_cmap("tab10").colors
GOLDEN = 0.618033988749895


def _gcol(gid: int):
    """A group's colour: tab10 for the first ten ids, then hues a golden-ratio step apart (alternating
    lightness), so that any number of groups get distinct neighbouring colours; grey for failed."""
    if gid < 0:
        return "0.5"
    if gid < len(GROUP_COLOURS):
        return GROUP_COLOURS[gid]
    from matplotlib.colors import hsv_to_rgb

    return tuple(hsv_to_rgb(((gid * GOLDEN) % 1.0, 0.8, 0.55 + 0.35 * (gid % 2))))


def agent_colours(n: int) -> list:
    """``n`` distinct colours, one per agent: tab10 up to ten, else a continuous colormap (turbo)."""
    if n <= len(GROUP_COLOURS):
        return list(GROUP_COLOURS[:n])
    return [tuple(c) for c in plt.get_cmap("turbo")(np.linspace(0.0, 1.0, n))]


def wall_halo(start, end, pad: float, arc_points: int = 25) -> np.ndarray:
    """The outline (K, 2) of the points within ``pad`` of the segment start-end (a stadium), as the
    circles' dotted r' ring is for a circle."""
    a, b = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    d = b - a
    angle = float(np.arctan2(d[1], d[0]))
    half = np.linspace(-np.pi / 2, np.pi / 2, arc_points)
    around_b = b + pad * np.stack([np.cos(angle + half), np.sin(angle + half)], axis=1)
    around_a = a + pad * np.stack([np.cos(angle + np.pi + half), np.sin(angle + np.pi + half)], axis=1)
    ring = np.concatenate([around_b, around_a])
    return np.concatenate([ring, ring[:1]])


def _draw_obstacles(ax, obstacles: dict, inflate: float | None = None) -> None:
    """An ``[obstacles]`` mapping lowered to its primitives (:func:`pinswarm.shapes.primitives_mapping`,
    whatever the shapes): circles (grey), filled areas (light grey) and walls (thick dark lines); with
    ``inflate`` (r'), the dotted outline of the inflated obstacle around circles and walls."""
    from matplotlib.patches import Polygon as PolygonPatch

    from pinswarm.shapes import primitives_mapping

    obstacles = primitives_mapping(obstacles)
    for outline in obstacles["area"]:
        ax.add_patch(PolygonPatch(outline, closed=True, color="0.75", alpha=0.8, lw=0))
    for c in obstacles["circle"]:
        ax.add_patch(CirclePatch(c["center"], c["radius"], color="0.55", alpha=0.8, lw=0))
        if inflate:
            ax.add_patch(
                CirclePatch(c["center"], c["radius"] + inflate, fill=False, ls=":", color="0.5", lw=0.7)
            )
    for w in obstacles["wall"]:
        ax.plot([w["start"][0], w["end"][0]], [w["start"][1], w["end"][1]], color="0.3", lw=3)
        if inflate:
            ring = wall_halo(w["start"], w["end"], inflate)
            ax.plot(ring[:, 0], ring[:, 1], ls=":", color="0.5", lw=0.7)


def _map_axes(ax, lo, hi) -> None:
    """A map panel: the view, equal aspect and the axes in metres."""
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]", fontsize=7)
    ax.set_ylabel("y [m]", fontsize=7)


def _draw_swarm(ax, snap: dict, *, paths: bool = True, labels: bool = True) -> None:
    """One snapshot: trails, edges, agents by group, pins, virtual nodes, planned paths."""
    q, group, pin = snap["q"], snap["group"], snap["pin"]
    if snap.get("trail") is not None:
        tr = snap["trail"]  # (K, N, 2)
        for i in range(q.shape[0]):
            ax.plot(tr[:, i, 0], tr[:, i, 1], color=_gcol(int(group[i])), lw=0.6, alpha=0.35)
    if paths:
        for gid, wps in snap.get("paths", {}).items():
            wps = np.asarray(wps)
            if len(wps):
                ax.plot(wps[:, 0], wps[:, 1], "--", color=_gcol(int(gid)), lw=1.0, alpha=0.9)
                ax.plot(wps[:, 0], wps[:, 1], ".", color=_gcol(int(gid)), ms=3, alpha=0.9)
    edges = np.asarray(snap["edges"]).reshape(-1, 2)
    if len(edges):
        ax.add_collection(LineCollection(q[edges], colors="0.25", linewidths=0.7, alpha=0.8))
    broken = np.asarray(snap.get("broken_visible", np.zeros((0, 2)))).reshape(-1, 2)
    if len(broken):
        ax.add_collection(
            LineCollection(q[broken.astype(int)], colors="tab:red", linewidths=0.8, linestyles=":", alpha=0.9)
        )
    for gid in np.unique(group):
        sel = (group == gid) & np.isfinite(q).all(axis=1)
        ax.scatter(q[sel, 0], q[sel, 1], s=28, color=_gcol(int(gid)), edgecolor="k", lw=0.4, zorder=3)
    if pin.any():
        ax.scatter(q[pin, 0], q[pin, 1], s=170, marker="*", color="gold", edgecolor="k", lw=0.6, zorder=4)
    for vn in snap.get("vn", []):
        ax.scatter([vn[0]], [vn[1]], s=60, marker="X", color="magenta", edgecolor="k", lw=0.5, zorder=5)
    if labels:
        for i in np.flatnonzero(np.isfinite(q).all(axis=1)):
            ax.annotate(str(i), q[i], fontsize=6, xytext=(2, 2), textcoords="offset points", zorder=6)


def _legend_handles():
    from matplotlib.lines import Line2D

    return [
        Line2D([], [], ls="", marker="o", color="tab:blue", mec="k", label="agent (colour = group)"),
        Line2D([], [], ls="", marker="*", color="gold", mec="k", ms=12, label="pin"),
        Line2D([], [], ls="", marker="X", color="magenta", mec="k", label="virtual node (pin's estimate)"),
        Line2D([], [], color="0.25", label="edge (α-neighbours)"),
        Line2D([], [], color="tab:red", ls=":", label="edge broken by a split"),
        Line2D([], [], color="tab:blue", ls="--", marker=".", label="planned path (waypoints)"),
        Line2D([], [], color="0.5", ls=":", label="obstacle inflated by r' (planning clearance)"),
    ]


def snapshots_figure(
    path: Path, snaps: list[dict], obstacles: dict, bounds: dict, goal, inflate: float, title: str
) -> None:
    """Fig 3: snapshots of the navigation (start, each split, end)."""
    k = len(snaps)
    cols = 2 if k > 1 else 1
    rows = int(np.ceil(k / cols))
    width = 16
    aspect = (bounds["ymax"] - bounds["ymin"]) / (bounds["xmax"] - bounds["xmin"])
    fig, axes = plt.subplots(
        rows,
        cols,
        figsize=(width, rows * (width / cols * aspect + 0.5) + 0.8),
        squeeze=False,
        layout="constrained",
    )
    for ax, snap in zip(axes.ravel(), snaps, strict=False):
        _draw_obstacles(ax, obstacles, inflate)
        _draw_swarm(ax, snap)
        ax.plot(*goal, marker="P", ms=12, color="green", mec="k")
        _map_axes(ax, (bounds["xmin"], bounds["ymin"]), (bounds["xmax"], bounds["ymax"]))
        ax.set_title(snap["title"], fontsize=10)
        ax.tick_params(labelsize=7)
    for ax in axes.ravel()[k:]:
        ax.axis("off")
    fig.legend(handles=_legend_handles(), loc="outside lower center", ncol=7, fontsize=8, frameon=False)
    fig.suptitle(title, fontsize=12)
    _save(fig, path)


def metric_figure(
    path: Path,
    t: np.ndarray,
    metric: np.ndarray,
    threshold: float,
    splits: list[dict],
    minimal: np.ndarray,
    title: str,
) -> None:
    """Fig 4: the connectivity metric (eq 11) of every agent over time, splits marked."""
    fig, ax = plt.subplots(figsize=(12, 5.2), layout="constrained")
    n = metric.shape[1]
    colours = agent_colours(n)
    few = n <= 20  # a legend entry per agent up to 20 agents, a colour bar of agent ids beyond
    for i in range(n):
        ax.plot(t, metric[:, i], lw=0.8, color=colours[i], label=f"agent {i}" if few else None)
    if not few:
        from matplotlib.cm import ScalarMappable
        from matplotlib.colors import Normalize

        bar = fig.colorbar(ScalarMappable(Normalize(0, n - 1), cmap="turbo"), ax=ax, pad=0.01)
        bar.set_label("agent id")
    ax.axhline(threshold, color="k", ls="--", lw=1, label=f"threshold {threshold}")
    for s in splits:
        ax.axvline(s["time"], color="tab:red", lw=1.5)
        ax.annotate(
            f"split {s['sizes'][0]}|{s['sizes'][1]}",
            (s["time"], 0.97),
            xycoords=("data", "axes fraction"),
            xytext=(3, -12),
            textcoords="offset points",
            color="tab:red",
            fontsize=8,
        )
    any_min = minimal.any(axis=1)
    if any_min.any():
        ax.fill_between(
            t,
            0,
            1,
            where=any_min,
            transform=ax.get_xaxis_transform(),
            color="tab:green",
            alpha=0.08,
            label="a minimal group exists (cohesion term on)",
        )
    ax.set_xlabel("time [s]")
    ax.set_ylabel("connectivity metric m_i (eq 11)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    fig.legend(ncol=6, fontsize=7, loc="outside lower center", frameon=False)
    _save(fig, path)


def minimal_group_figure(path: Path, data: dict | None, obstacles: dict, inflate: float, title: str) -> None:
    """Fig 5: a minimal group passing an obstacle (trails over a window and a few snapshots)."""
    if data is None:
        fig, ax = plt.subplots(figsize=(6, 3))
        ax.axis("off")
        ax.text(0.5, 0.5, "no minimal group came near an obstacle in this run", ha="center", va="center")
        ax.set_title(title)
        _save(fig, path)
        return
    snaps = data["snaps"]
    fig, axes = plt.subplots(
        1, len(snaps), figsize=(4.6 * len(snaps), 5.0), squeeze=False, layout="constrained"
    )
    lo, hi = data["window_box"]
    for ax, snap in zip(axes.ravel(), snaps, strict=True):
        _draw_obstacles(ax, obstacles, inflate)
        _draw_swarm(ax, snap, paths=True)
        _map_axes(ax, lo, hi)
        ax.set_title(snap["title"], fontsize=9)
        ax.tick_params(labelsize=7)
    fig.legend(handles=_legend_handles(), loc="outside lower center", ncol=6, fontsize=7, frameon=False)
    fig.suptitle(title, fontsize=11)
    _save(fig, path)


# ------------------------------------------------------------------------------------- fragmentation


def fragmentation_figure(path: Path, summary: dict, methods, labels: dict, title: str) -> None:
    """Rates (with Wilson 95 % intervals) and the component counts of each method."""
    rate_keys = [
        ("stranded_any", "runs with stranded agents"),
        ("stranded_final", "stranded at the end"),
        ("arrived", "all within the arrival\nradius of the goal"),
        ("near_goal_final", "all within 4 m of\nthe goal at the end"),
        ("penetrated", "runs with obstacle\npenetration"),
    ]
    fig, axes = plt.subplots(1, 3, figsize=(17, 4.8), gridspec_kw={"width_ratios": [2.6, 1, 1]})
    ax = axes[0]
    w = 0.8 / len(methods)
    x = np.arange(len(rate_keys))
    cmap = {"proposed": "tab:blue", "plain": "tab:red", "informed": "tab:green"}
    for k, m in enumerate(methods):
        vals = [summary[m]["rates"][key]["rate"] for key, _ in rate_keys]
        lo = [summary[m]["rates"][key]["ci95"][0] for key, _ in rate_keys]
        hi = [summary[m]["rates"][key]["ci95"][1] for key, _ in rate_keys]
        err = [np.subtract(vals, lo), np.subtract(hi, vals)]
        ax.bar(
            x + (k - (len(methods) - 1) / 2) * w,
            vals,
            w,
            yerr=err,
            capsize=3,
            label=labels[m],
            color=cmap.get(m),
        )
    ax.set_xticks(x, [lab for _, lab in rate_keys], fontsize=8)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("share of runs (95 % Wilson CI)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, axis="y")
    for ax, key, lab in (
        (axes[1], "components_max", "max network components"),
        (axes[2], "stranded_agent_seconds", "stranded agent-seconds"),
    ):
        data = [_finite(summary[m]["measures"][key]["per_run"]) for m in methods]
        ax.boxplot(data, tick_labels=[labels[m].split(" ")[0] for m in methods], showmeans=True)
        ax.set_title(lab, fontsize=10)
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    _save(fig, path)


def fragmentation_examples(
    path: Path, examples: list[dict], bounds: dict, inflate: float, title: str
) -> None:
    """Trajectories of every method on a few fields (rows: fields, columns: methods)."""
    rows = len(examples)
    cols = len(examples[0]["runs"]) if rows else 1
    aspect = (bounds["ymax"] - bounds["ymin"]) / (bounds["xmax"] - bounds["xmin"])
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 5.2 * aspect * rows + 0.8), squeeze=False)
    for r, ex in enumerate(examples):
        for c, run in enumerate(ex["runs"]):
            ax = axes[r, c]
            _draw_obstacles(ax, ex["obstacles"], inflate)
            _draw_swarm(ax, run["snap"], paths=False, labels=False)
            ax.plot(*ex["goal"], marker="P", ms=10, color="green", mec="k")
            _map_axes(ax, (bounds["xmin"], bounds["ymin"]), (bounds["xmax"], bounds["ymax"]))
            ax.tick_params(labelsize=6)
            ax.set_title(run["title"], fontsize=8)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    _save(fig, path)


# --------------------------------------------------------------------------------------------- delay


def delay_figure(path: Path, delays, conditions: dict, measures: dict, dt: float, title: str) -> None:
    """Each measure against the delay (mean and 95 % CI), one line per condition."""
    keys = list(measures)
    cols = 3
    rows = int(np.ceil(len(keys) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(5 * cols, 3.6 * rows), squeeze=False)
    colours = {"cohesion": "tab:blue", "no_cohesion": "tab:orange"}
    x = np.asarray(delays, dtype=float)
    for ax, key in zip(axes.ravel(), keys, strict=False):
        for cond, data in conditions.items():
            mean = np.array(
                [np.nan if data[d][key]["mean"] is None else data[d][key]["mean"] for d in delays]
            )
            lo = np.array(
                [np.nan if data[d][key]["ci95"][0] is None else data[d][key]["ci95"][0] for d in delays]
            )
            hi = np.array(
                [np.nan if data[d][key]["ci95"][1] is None else data[d][key]["ci95"][1] for d in delays]
            )
            ax.plot(x, mean, "o-", color=colours.get(cond), label=cond.replace("_", " "))
            ax.fill_between(x, lo, hi, color=colours.get(cond), alpha=0.2)
        ax.set_xscale("symlog", linthresh=1)
        ax.set_xticks(x, [f"{int(d)}" for d in delays])
        ax.set_xlabel(f"link delay c [ticks] (Δt = c × {dt} s)")
        ax.set_ylabel(measures[key], fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axes.ravel()[len(keys) :]:
        ax.axis("off")
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    _save(fig, path)


def delay_series_figure(path: Path, series: dict, dt: float, title: str) -> None:
    """One iteration at every delay: centroid progress, group spread and virtual-node estimate error."""
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.2), layout="constrained")
    cmap = plt.get_cmap("viridis")
    delays = sorted(series)
    for k, d in enumerate(delays):
        s = series[d]
        col = cmap(k / max(1, len(delays) - 1))
        axes[0].plot(s["t"], s["progress"], color=col, lw=1.1, label=f"c = {d} ({d * dt:.2f} s)")
        axes[1].plot(s["t"], s["spread"], color=col, lw=0.9)
        axes[2].plot(s["t"], s["vn_error"], color=col, lw=0.9)
    axes[0].set_ylabel("centroid progress towards the goal [m]")
    axes[1].set_ylabel("mean distance to the group centre [m]")
    axes[2].set_ylabel("mean ‖own virtual-node estimate − true centre‖ [m]")
    axes[0].set_title("tracking: how far the centre got", fontsize=10)
    axes[1].set_title("cohesion: spread of the group", fontsize=10)
    axes[2].set_title("the agents' centre estimates (eq 14)", fontsize=10)
    for ax in axes:
        ax.set_xlabel("time [s]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(title, fontsize=11)
    _save(fig, path)


# -------------------------------------------------------------------------------------------- missions


def mission_grid_figure(path: Path, panels: list[dict], models, labels: dict, title: str) -> None:
    """Trajectories on generated missions (rows: missions, columns: models).

    Each panel row holds ``map`` (``obstacles``, ``bounds``, ``goal``, ``radius``, ``start_region``,
    ``title``) and ``runs`` {model: {``trail`` (K, N, 2), ``final_q``, ``final_group``, ``failed``,
    ``splits`` [{``centroid``, ``spurious``}], ``title``}}. Drawn: obstacles (grey; walls as thick lines),
    the start region (dashed box), the goal and its arrival radius (green), each agent's trajectory
    (thin, colour of its final group), the end positions (dots; failed agents as black crosses) and the
    splits (red diamonds at the split group's centre; hollow: spurious, no obstacle within 2r). The view
    covers the map's bounds (thin box) and every trajectory, so agents that left the map stay visible.
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Rectangle

    rows, cols = len(panels), len(models)
    width = 4.6
    heights = []
    for panel in panels:
        b = panel["map"]["bounds"]
        aspect = (b["ymax"] - b["ymin"]) / (b["xmax"] - b["xmin"])
        heights.append(min(2.2, max(0.45, aspect)) * width + 0.8)
    fig, axes = plt.subplots(
        rows,
        cols,
        figsize=(width * cols, sum(heights) + 1.0),
        squeeze=False,
        gridspec_kw={"height_ratios": heights},
    )
    for r, panel in enumerate(panels):
        mp = panel["map"]
        b = mp["bounds"]
        for c, model in enumerate(models):
            ax = axes[r, c]
            run = panel["runs"].get(model)
            _draw_obstacles(ax, mp["obstacles"])
            sr = mp["start_region"]
            ax.add_patch(
                Rectangle(
                    (sr["xmin"], sr["ymin"]),
                    sr["xmax"] - sr["xmin"],
                    sr["ymax"] - sr["ymin"],
                    fill=False,
                    ls="--",
                    lw=0.8,
                    color="0.35",
                )
            )
            ax.add_patch(CirclePatch(mp["goal"], mp["radius"], fill=False, color="green", lw=1.0, ls="-"))
            ax.plot(*mp["goal"], marker="P", ms=9, color="green", mec="k")
            if run is None:
                ax.text(0.5, 0.5, "not run", transform=ax.transAxes, ha="center", va="center")
            else:
                trail, group = np.asarray(run["trail"]), np.asarray(run["final_group"])
                for i in range(trail.shape[1]):
                    ax.plot(trail[:, i, 0], trail[:, i, 1], color=_gcol(int(group[i])), lw=0.5, alpha=0.5)
                q, failed = np.asarray(run["final_q"]), np.asarray(run["failed"], dtype=bool)
                for gid in np.unique(group[~failed]):
                    sel = (group == gid) & ~failed
                    ax.scatter(
                        q[sel, 0], q[sel, 1], s=9, color=_gcol(int(gid)), edgecolor="k", lw=0.3, zorder=3
                    )
                if failed.any():
                    ax.scatter(q[failed, 0], q[failed, 1], s=14, marker="x", color="k", zorder=3)
                for sp in run["splits"]:
                    ax.scatter(
                        [sp["centroid"][0]],
                        [sp["centroid"][1]],
                        s=55,
                        marker="D",
                        facecolor="none" if sp["spurious"] else "tab:red",
                        edgecolor="tab:red",
                        lw=1.2,
                        zorder=5,
                    )
                ax.set_title(run["title"], fontsize=7)
            # The map's bounds (thin box); the view widens to show agents that left them.
            ax.add_patch(
                Rectangle(
                    (b["xmin"], b["ymin"]), b["xmax"] - b["xmin"], b["ymax"] - b["ymin"], fill=False, lw=0.5
                )
            )
            lo, hi = np.array([b["xmin"], b["ymin"]]), np.array([b["xmax"], b["ymax"]])
            if run is not None:
                pts = np.asarray(run["trail"]).reshape(-1, 2)
                pts = pts[np.isfinite(pts).all(axis=1)]
                if len(pts):
                    lo, hi = np.minimum(lo, pts.min(axis=0) - 0.5), np.maximum(hi, pts.max(axis=0) + 0.5)
            _map_axes(ax, lo, hi)
            ax.tick_params(labelsize=6)
            if c == 0:
                ax.set_ylabel(f"{mp['title']}\ny [m]", fontsize=7)
        for c, model in enumerate(models):
            axes[0, c].annotate(
                labels.get(model, model),
                (0.5, 1.0),
                xycoords="axes fraction",
                xytext=(0, 22),
                textcoords="offset points",
                ha="center",
                fontsize=10,
                weight="bold",
            )
    handles = [
        Line2D([], [], color="0.3", lw=3, label="wall"),
        Line2D([], [], ls="", marker="o", color="0.55", ms=9, label="circle"),
        Line2D([], [], color="0.35", ls="--", label="start region"),
        Line2D([], [], color="green", marker="P", mec="k", label="goal and arrival radius"),
        Line2D([], [], ls="", marker="o", color="tab:blue", mec="k", label="end position (colour = group)"),
        Line2D([], [], ls="", marker="D", color="tab:red", label="split"),
        Line2D([], [], ls="", marker="D", mfc="none", color="tab:red", label="spurious split"),
    ]
    total = sum(heights) + 1.0
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=7, frameon=False)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout(rect=(0, 0.45 / total, 1, 1 - 0.35 / total))
    _save(fig, path)
