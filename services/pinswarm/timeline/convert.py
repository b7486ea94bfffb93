"""Run record -> timeline columns: pure numpy, no rerun import.

Every function takes arrays with a leading row axis (T recorded ticks, the layout of ``run.npz``), so the
batch logger passes the whole run and the per-tick logger passes one row (``a[None]``): both wirings go
through the same code and log the same values.

Conventions: a *live* agent has ``group >= 0`` (the record writes -1 for a failed agent). A variable
number of items per row is a :class:`Ragged` (flat values plus one length per row, in row order).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pinswarm.geometry import ObstacleSet

NO_TICK = np.iinfo(np.int64).max  # "never broken"
DENSE_PAIR_LIMIT = 20_000  # agents pairs up to which edges are found by brute force (N <= ~200)
_CHUNK_ELEMENTS = 2_000_000  # rows x pairs per brute-force block

# Colours (RGBA packed as 0xRRGGBBAA).
GROUP_PALETTE = (  # Tableau 10
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (188, 189, 34),
    (23, 190, 207),
    (127, 127, 127),
)
FAILED_RGBA = 0x5A5A5AFF
EDGE_RGBA = 0x9A9A9AFF
BROKEN_EDGE_RGBA = 0xE0202080
OBSTACLE_RGBA = 0x404040FF
BOUNDS_RGBA = 0x808080FF
GOAL_RGBA = 0x20A020FF
THRESHOLD_RGBA = 0xD62728FF


def rgba(rgb: Sequence[int], alpha: int = 255) -> int:
    r, g, b = (int(c) for c in rgb)
    return (r << 24) | (g << 16) | (b << 8) | int(alpha)


_PALETTE_RGBA = np.array([rgba(c) for c in GROUP_PALETTE], dtype=np.uint32)


def group_rgba(group: np.ndarray | int) -> np.ndarray:
    """Colour of each group id (grey for -1, a failed agent), uint32 RGBA, same shape as ``group``."""
    g = np.asarray(group, dtype=np.int64)
    out = _PALETTE_RGBA[np.mod(g, len(_PALETTE_RGBA))]
    return np.where(g >= 0, out, np.uint32(FAILED_RGBA)).astype(np.uint32)


@dataclass(frozen=True)
class Ragged:
    """Items of a variable count per row: ``values[sum(lengths[:k]) : sum(lengths[:k+1])]`` is row k."""

    values: np.ndarray
    lengths: np.ndarray  # (T,) int64

    def row(self, k: int) -> np.ndarray:
        start = int(self.lengths[:k].sum())
        return self.values[start : start + int(self.lengths[k])]


def sim_time_ns(ticks: np.ndarray | int, dt: float) -> np.ndarray:
    """The ``sim_time`` of each tick as int64 nanoseconds (k * dt, rounded once, the same everywhere)."""
    return np.round(np.asarray(ticks, dtype=np.int64) * float(dt) * 1e9).astype(np.int64)


def live_mask(group: np.ndarray) -> np.ndarray:
    return np.asarray(group) >= 0


# ------------------------------------------------------------------------------------------------ agents


def agent_labels(group: np.ndarray, pin: np.ndarray, stranded: np.ndarray) -> list[str]:
    """Labels of one row: ``"3:g1"``, ``"0:g0 pin"``, ``"5:g2 stranded"``, ``"7 failed"``."""
    out = []
    rows = zip(group.tolist(), pin.tolist(), stranded.tolist(), strict=True)
    for i, (g, is_pin, is_stranded) in enumerate(rows):
        if g < 0:
            out.append(f"{i} failed")
            continue
        s = f"{i}:g{g}"
        if is_pin:
            s += " pin"
        if is_stranded:
            s += " stranded"
        out.append(s)
    return out


def label_state(group: np.ndarray, pin: np.ndarray, stranded: np.ndarray) -> np.ndarray:
    """What the labels depend on, one int row per tick (compare rows to find the label changes)."""
    g = np.asarray(group, dtype=np.int64)
    return g * 4 + np.asarray(pin, dtype=np.int64) * 2 + np.asarray(stranded, dtype=np.int64)


def label_change_rows(
    group: np.ndarray, pin: np.ndarray, stranded: np.ndarray, previous: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray | None]:
    """Rows whose labels differ from the previous row's, and the label state of the last row.

    Row 0 is compared with ``previous`` (the state returned for the rows before; None: it changed).
    """
    s = label_state(group, pin, stranded)
    if len(s) == 0:
        return np.zeros(0, dtype=np.int64), previous
    changed = np.ones(len(s), dtype=bool)
    changed[1:] = np.any(s[1:] != s[:-1], axis=1)
    if previous is not None and previous.shape == s[0].shape:
        changed[0] = bool(np.any(s[0] != previous))
    return np.flatnonzero(changed), s[-1].copy()


def masked_points(values: np.ndarray, mask: np.ndarray) -> tuple[Ragged, np.ndarray]:
    """Points ``values[k, i]`` (T, N, 2) where ``mask[k, i]``: a Ragged of positions and the agent ids."""
    mask = np.asarray(mask, dtype=bool)
    _, ids = np.nonzero(mask)
    return Ragged(np.asarray(values)[mask].reshape(-1, 2), mask.sum(axis=1).astype(np.int64)), ids


def pin_mask(group: np.ndarray, pin: np.ndarray) -> np.ndarray:
    return np.asarray(pin, dtype=bool) & live_mask(group)


def virtual_node_mask(group: np.ndarray, minimal: np.ndarray, q_vn: np.ndarray) -> np.ndarray:
    return np.asarray(minimal, dtype=bool) & live_mask(group) & np.isfinite(q_vn).all(axis=-1)


def waypoint_mask(group: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    return live_mask(group) & np.isfinite(q_ref).all(axis=-1)


# ------------------------------------------------------------------------------------------------- edges


def pair_index(n: int, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Index of the pair (i, j), i < j, in ``np.triu_indices(n, 1)`` order."""
    i = np.asarray(i, dtype=np.int64)
    j = np.asarray(j, dtype=np.int64)
    return i * n - i * (i + 1) // 2 + (j - i - 1)


def broken_schedule(events: Iterable[Mapping[str, Any]], n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Edges broken by splits: sorted pair keys ``i * n + j`` (i < j), the tick each broke at and the
    tick a merge restored it (``NO_TICK``: never).

    A split event at tick k carries ``broken_edges``: out of the graph from tick k on. A merge event at
    tick k restores the broken edges among its ``members`` from tick k on. One interval per pair: the
    first break and the first restoration after it.
    """
    first: dict[int, int] = {}
    restored: dict[int, int] = {}
    for e in sorted(events, key=lambda e: int(e["tick"])):
        k = int(e["tick"])
        if e.get("kind") == "split":
            for a, b in e.get("broken_edges", ()):
                i, j = (int(a), int(b)) if a < b else (int(b), int(a))
                first.setdefault(i * n + j, k)
        elif e.get("kind") == "merge":
            inside = set(int(m) for m in e.get("members", ()))
            for key in first:
                if key not in restored and key // n in inside and key % n in inside:
                    restored[key] = k
    keys = np.array(sorted(first), dtype=np.int64)
    since = np.array([first[key] for key in keys.tolist()], dtype=np.int64)
    until = np.array([restored.get(key, NO_TICK) for key in keys.tolist()], dtype=np.int64)
    return keys, since, until


@dataclass(frozen=True)
class EdgeFrames:
    active: Ragged  # values (M, 2, 2): segments of the proximity edges not broken
    broken: Ragged  # values (B, 2, 2): proximity pairs a split broke
    active_pairs: np.ndarray  # (M, 2) agent ids of the active segments
    broken_pairs: np.ndarray  # (B, 2)
    min_distance: np.ndarray  # (T,) minimum distance between two live agents, NaN with fewer than two


def edge_frames(
    q: np.ndarray,
    group: np.ndarray,
    ticks: np.ndarray,
    r: float,
    broken: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> EdgeFrames:
    """Proximity edges per row (|q_i - q_j| < r among live agents, as ``pinswarm.network.proximity_edges``)
    split into active and broken ones, plus the minimum inter-agent distance."""
    q = np.asarray(q, dtype=np.float64)
    t_rows, n = q.shape[:2]
    live = live_mask(group)
    ticks = np.asarray(ticks, dtype=np.int64)
    keys, since, until = broken
    n_pairs = n * (n - 1) // 2
    if n_pairs <= DENSE_PAIR_LIMIT:
        rows, pairs, is_broken, min_d = _edges_dense(q, live, ticks, float(r), keys, since, until)
    else:
        rows, pairs, is_broken, min_d = _edges_sparse(q, live, ticks, float(r), keys, since, until)
    seg = np.stack([q[rows, pairs[:, 0]], q[rows, pairs[:, 1]]], axis=1) if len(rows) else np.zeros((0, 2, 2))
    act = ~is_broken
    return EdgeFrames(
        active=Ragged(seg[act], np.bincount(rows[act], minlength=t_rows).astype(np.int64)),
        broken=Ragged(seg[is_broken], np.bincount(rows[is_broken], minlength=t_rows).astype(np.int64)),
        active_pairs=pairs[act],
        broken_pairs=pairs[is_broken],
        min_distance=min_d,
    )


def _edges_dense(q, live, ticks, r, keys, since, until):
    t_rows, n = q.shape[:2]
    iu, ju = np.triu_indices(n, 1)
    iu = iu.astype(np.int64)
    ju = ju.astype(np.int64)
    since_pair = np.full(len(iu), NO_TICK, dtype=np.int64)
    until_pair = np.full(len(iu), NO_TICK, dtype=np.int64)
    if len(keys):
        bi, bj = keys // n, keys % n
        since_pair[pair_index(n, bi, bj)] = since
        until_pair[pair_index(n, bi, bj)] = until
    min_d = np.full(t_rows, np.nan)
    rows_out, pidx_out, brk_out = [], [], []
    step = max(1, _CHUNK_ELEMENTS // max(1, len(iu)))
    for lo in range(0, t_rows, step):
        hi = min(t_rows, lo + step)
        dq = q[lo:hi, ju] - q[lo:hi, iu]  # (c, P, 2)
        d = np.hypot(dq[..., 0], dq[..., 1])
        lp = live[lo:hi, iu] & live[lo:hi, ju]
        if len(iu):
            dm = np.where(lp, d, np.inf).min(axis=1)
            min_d[lo:hi] = np.where(np.isfinite(dm), dm, np.nan)
        close = lp & (d < r)
        rr_, pp = np.nonzero(close)
        rows_out.append(rr_ + lo)
        pidx_out.append(pp)
        t = ticks[lo:hi][rr_]
        brk_out.append((t >= since_pair[pp]) & (t < until_pair[pp]))
    rows = np.concatenate(rows_out) if rows_out else np.zeros(0, dtype=np.int64)
    pidx = np.concatenate(pidx_out) if pidx_out else np.zeros(0, dtype=np.int64)
    brk = np.concatenate(brk_out) if brk_out else np.zeros(0, dtype=bool)
    pairs = np.stack([iu[pidx], ju[pidx]], axis=1) if len(pidx) else np.zeros((0, 2), dtype=np.int64)
    return rows.astype(np.int64), pairs, brk, min_d


def _edges_sparse(q, live, ticks, r, keys, since, until):
    from scipy.spatial import cKDTree

    from pinswarm.network import proximity_edges

    t_rows, n = q.shape[:2]
    min_d = np.full(t_rows, np.nan)
    rows_out, pairs_out, brk_out = [], [], []
    for k in range(t_rows):
        e = proximity_edges(q[k], r, live[k])
        pts = q[k][live[k]]
        if len(pts) >= 2:
            _, nn = cKDTree(pts).query(pts, k=2)
            dq = pts[nn[:, 1]] - pts
            min_d[k] = float(np.hypot(dq[:, 0], dq[:, 1]).min())  # the same rounding as the dense path
        if len(e) == 0:
            continue
        ek = e[:, 0] * n + e[:, 1]
        brk = np.zeros(len(e), dtype=bool)
        if len(keys):
            pos = np.minimum(np.searchsorted(keys, ek), len(keys) - 1)
            hit = keys[pos] == ek
            brk[hit] = (ticks[k] >= since[pos[hit]]) & (ticks[k] < until[pos[hit]])
        rows_out.append(np.full(len(e), k, dtype=np.int64))
        pairs_out.append(e)
        brk_out.append(brk)
    if not rows_out:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 2), dtype=np.int64), np.zeros(0, dtype=bool), min_d
    return np.concatenate(rows_out), np.concatenate(pairs_out), np.concatenate(brk_out), min_d


# ------------------------------------------------------------------------------------------------ series


@dataclass(frozen=True)
class GroupSeries:
    rows: np.ndarray  # row indices where the group has a live member
    tracking_error: np.ndarray  # |centroid - current waypoint of its pin|, NaN without one
    pin_effort: np.ndarray  # |u| of its pin, NaN without a pin


def group_series(
    group: np.ndarray, pin: np.ndarray, q: np.ndarray, u: np.ndarray, q_ref: np.ndarray
) -> dict[int, GroupSeries]:
    """Per-group tracking error and pin effort, for the rows where each group exists."""
    group = np.asarray(group, dtype=np.int64)
    out: dict[int, GroupSeries] = {}
    ids = np.unique(group[group >= 0])
    t_rows = len(group)
    ar = np.arange(t_rows)
    for g in ids.tolist():
        m = group == g
        cnt = m.sum(axis=1)
        rows = np.flatnonzero(cnt > 0)
        centroid = (q * m[..., None]).sum(axis=1)[rows] / cnt[rows, None]
        pm = m & np.asarray(pin, dtype=bool)
        has_pin = pm.any(axis=1)[rows]
        p_idx = np.argmax(pm, axis=1)[rows]
        ref = q_ref[ar[rows], p_idx]
        err = np.linalg.norm(centroid - ref, axis=1)
        effort = np.linalg.norm(u[ar[rows], p_idx], axis=1)
        out[int(g)] = GroupSeries(
            rows=rows,
            tracking_error=np.where(has_pin, err, np.nan),
            pin_effort=np.where(has_pin, effort, np.nan),
        )
    return out


def group_count(group: np.ndarray) -> np.ndarray:
    """Number of distinct group ids >= 0 in each row."""
    s = np.sort(np.asarray(group, dtype=np.int64), axis=1)
    if s.shape[1] == 0:
        return np.zeros(len(s), dtype=np.int64)
    first = s[:, :1] >= 0
    new = (s[:, 1:] != s[:, :-1]) & (s[:, 1:] >= 0)
    return (first.sum(axis=1) + new.sum(axis=1)).astype(np.int64)


def min_clearance(q: np.ndarray, group: np.ndarray, obstacles: ObstacleSet) -> np.ndarray | None:
    """Minimum signed obstacle clearance of a live agent per row (None without obstacles, NaN if no one
    is live)."""
    if obstacles.n_circles + obstacles.n_walls == 0:
        return None
    q = np.asarray(q, dtype=np.float64)
    c = obstacles.clearance(q.reshape(-1, 2)).reshape(q.shape[:2])
    c = np.where(live_mask(group), c, np.inf).min(axis=1)
    return np.where(np.isfinite(c), c, np.nan)


# ------------------------------------------------------------------------------------------------ events

EVENT_LEVELS = {
    "fault": "ERROR",
    "fault_injected": "ERROR",
    "split": "WARN",
    "fragmented": "WARN",
    "group_removed": "WARN",
    "operator_idle": "DEBUG",
}


def _fmt(x: Any) -> str:
    if isinstance(x, float):
        return f"{x:.3f}"
    if isinstance(x, list | tuple):
        return "[" + ", ".join(_fmt(v) for v in x) + "]"
    return str(x)


def event_text(e: Mapping[str, Any]) -> tuple[str, str]:
    """One line of text and a TextLog level for an event dict (``Event.to_dict()``)."""
    kind = str(e.get("kind", "event"))
    g = e.get("group")
    if kind == "split":
        text = (
            f"split: group {g} -> {g} {_fmt(e.get('members'))} + {e.get('new_group')} "
            f"{_fmt(e.get('new_members'))}; broke {len(e.get('broken_edges', ()))} edges "
            f"{_fmt(e.get('broken_edges'))}; cut weight {_fmt(e.get('cut_weight'))}, "
            f"trigger metric {_fmt(e.get('trigger_metric'))}; operator {e.get('new_operator')}"
        )
    elif kind == "pin_change":
        text = (
            f"pin_change: group {g} pin {e.get('old')} -> {e.get('new')} "
            f"({e.get('reason')}, {e.get('method')})"
        )
    elif kind == "group_created":
        text = (
            f"group_created: group {g} {_fmt(e.get('members'))}, pin {e.get('pin')}, "
            f"operator {e.get('operator')} ({e.get('method')})"
        )
    elif kind == "plan":
        wp = e.get("waypoints") or []
        text = f"plan: operator {e.get('operator')} for group {g}: {e.get('status')}, {len(wp)} waypoints"
        if "length" in e:
            text += f", {_fmt(float(e['length']))} m"
        if "planner" in e:
            text += f" ({e.get('planner')}, {e.get('iterations')} iterations)"
        if "source" in e:
            text += f" (from the {e['source']})"
    elif kind == "fault":
        text = f"fault: agent {e.get('agent')} of group {g} failed" + (
            " (the pin)" if e.get("was_pin") else ""
        )
    elif kind == "fault_injected":
        text = f"fault_injected: agent {e.get('agent')}"
    elif kind == "goal":
        text = f"goal: group {g} -> {_fmt(e.get('goal'))}"
    else:
        rest = {k: v for k, v in e.items() if k not in ("tick", "kind")}
        text = kind + (": " + ", ".join(f"{k} {_fmt(v)}" for k, v in sorted(rest.items())) if rest else "")
    return text, EVENT_LEVELS.get(kind, "INFO")


@dataclass(frozen=True)
class PlanFrame:
    tick: int
    operator: int
    group: int  # -1 when idle
    waypoints: np.ndarray  # (M, 2); empty: the operator went idle (path cleared)
    label: str


def plan_frames(events: Iterable[Mapping[str, Any]]) -> list[PlanFrame]:
    """The planned path of each operator at each plan event; an empty path when it goes idle."""
    out = []
    for e in events:
        kind = e.get("kind")
        if kind == "plan":
            wp = np.asarray(e.get("waypoints") or [], dtype=np.float64).reshape(-1, 2)
            label = f"op {e.get('operator')} g{e.get('group')} {e.get('status')}"
            out.append(PlanFrame(int(e["tick"]), int(e["operator"]), int(e.get("group", -1)), wp, label))
        elif kind == "operator_idle":
            out.append(PlanFrame(int(e["tick"]), int(e["operator"]), -1, np.zeros((0, 2)), ""))
    return out


class GoalTracker:
    """The goal of each group, followed through group_created / split / goal / group_removed events.

    :meth:`frames` is incremental: feeding the events in one call or tick by tick gives the same frames.
    """

    def __init__(self, default_goal: Sequence[float]):
        self.default = (float(default_goal[0]), float(default_goal[1]))
        self.goal_of: dict[int, tuple[float, float]] = {}
        self._started = False

    def update(self, e: Mapping[str, Any]) -> bool:
        """Apply one event; True when the set of goals in force may have changed."""
        kind = e.get("kind")
        g = e.get("group")
        if kind == "group_created":
            self.goal_of[int(g)] = self.default
        elif kind == "split":
            self.goal_of[int(e["new_group"])] = self.goal_of.get(int(g), self.default)
        elif kind == "goal":
            self.goal_of[int(g)] = (float(e["goal"][0]), float(e["goal"][1]))
            return True
        elif kind == "group_removed":
            self.goal_of.pop(int(g), None)
            return True
        return False

    def points(self) -> tuple[np.ndarray, list[str]]:
        goals: dict[tuple[float, float], list[int]] = {}
        for g, goal in sorted(self.goal_of.items()):
            goals.setdefault(goal, []).append(g)
        if not goals:
            goals[self.default] = []
        pts = np.array(list(goals), dtype=np.float64).reshape(-1, 2)
        labels = ["goal " + ",".join(f"g{g}" for g in gs) if gs else "goal" for gs in goals.values()]
        return pts, labels

    def frames(self, events: Iterable[Mapping[str, Any]]) -> list[tuple[int, np.ndarray, list[str]]]:
        """``[(tick, points (G, 2), labels)]``: the goals in force at tick 0 and after each tick that
        changes them (events of one tick must come in one call)."""
        by_tick: dict[int, list[Mapping[str, Any]]] = {}
        for e in events:
            by_tick.setdefault(max(0, int(e["tick"])), []).append(e)
        frames = []
        if not self._started and 0 not in by_tick:
            frames.append((0, *self.points()))
        self._started = True
        for tick in sorted(by_tick):
            changed = [self.update(e) for e in by_tick[tick]]
            if tick == 0 or any(changed):
                frames.append((tick, *self.points()))
        return frames


def goal_frames(events: Iterable[Mapping[str, Any]], default_goal: Sequence[float]):
    """All goal frames of a run (see :meth:`GoalTracker.frames`)."""
    return GoalTracker(default_goal).frames(events)
