"""Measures of one run, computed from its recorded arrays (``pinswarm.record``) and events.

Row k of the arrays is the state at tick k with the grouping and the reference in force at k, so the
"current waypoint" of a pin at row k is ``q_ref[k, pin]`` (eq 16's q_goal) and the group at row k is
``group[k]``. All functions are pure and vectorised; they never look at wall-clock time.
"""

from __future__ import annotations

import warnings

import numpy as np

from pinswarm.network import components

__all__ = [
    "broken_edges_by_row",
    "centroid_progress",
    "distance_travelled",
    "graph_components",
    "lead_pin",
    "network_edges",
    "pin_effort",
    "pin_group_centroid",
    "rms",
    "spread",
    "tracking_error",
    "vn_estimate_error",
]


def rms(x: np.ndarray) -> float:
    """Root mean square of the finite entries of ``x`` (NaN if none)."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x * x))) if x.size else float("nan")


def lead_pin(pin: np.ndarray) -> np.ndarray:
    """(T,) the lowest-id pin of each row, -1 where no agent is a pin."""
    pin = np.asarray(pin, dtype=bool)
    first = np.argmax(pin, axis=1)
    return np.where(pin.any(axis=1), first, -1)


def pin_group_centroid(arrays: dict[str, np.ndarray], pin_row: np.ndarray | None = None) -> np.ndarray:
    """(T, 2) centroid of the live members of the group holding ``pin_row`` (default: the lead pin).

    Eq 13 over the group's members in row k (failed agents have group -1 and are left out); NaN where the
    row has no pin.
    """
    q, group = arrays["q"], arrays["group"]
    rows = np.arange(len(q))
    pins = lead_pin(arrays["pin"]) if pin_row is None else np.asarray(pin_row)
    has = pins >= 0
    gid = np.where(has, group[rows, np.maximum(pins, 0)], -2)
    members = (group == gid[:, None]) & (group >= 0)
    count = members.sum(axis=1)
    total = (q * members[..., None]).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        centroid = total / count[:, None]
    centroid[~has | (count == 0)] = np.nan
    return centroid


def tracking_error(arrays: dict[str, np.ndarray]) -> np.ndarray:
    """(T,) ‖centroid − current waypoint‖ for the lead pin's group (§4.2, Fig 6).

    The waypoint is the pin's navigation reference ``q_ref`` in force at the row; NaN where there is none.
    """
    pins = lead_pin(arrays["pin"])
    rows = np.arange(len(pins))
    ref = arrays["q_ref"][rows, np.maximum(pins, 0)]
    ref = np.where((pins >= 0)[:, None], ref, np.nan)
    return np.linalg.norm(pin_group_centroid(arrays, pins) - ref, axis=1)


def pin_effort(arrays: dict[str, np.ndarray]) -> np.ndarray:
    """(T,) ‖u_pin‖, the lead pin's whole input (eq 17) at each row (Fig 7); NaN without a pin."""
    pins = lead_pin(arrays["pin"])
    rows = np.arange(len(pins))
    eff = np.linalg.norm(arrays["u"][rows, np.maximum(pins, 0)], axis=1)
    return np.where(pins >= 0, eff, np.nan)


def centroid_progress(arrays: dict[str, np.ndarray], goal) -> float:
    """How much closer the lead pin's group centroid got to ``goal`` from the first to the last row [m]."""
    c = pin_group_centroid(arrays)
    g = np.asarray(goal, dtype=float)
    ok = np.flatnonzero(np.isfinite(c).all(axis=1))
    if len(ok) < 2:
        return float("nan")
    return float(np.linalg.norm(g - c[ok[0]]) - np.linalg.norm(g - c[ok[-1]]))


def distance_travelled(q: np.ndarray) -> np.ndarray:
    """(N,) path length of each agent: the sum of ‖q[k+1] − q[k]‖ over the recorded rows (Fig 8)."""
    q = np.asarray(q, dtype=float)
    if len(q) < 2:
        return np.zeros(q.shape[1])
    return np.linalg.norm(np.diff(q, axis=0), axis=2).sum(axis=0)


def spread(arrays: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Cohesion of the lead pin's group per row: (mean, max) distance of its live members to its centroid."""
    q, group = arrays["q"], arrays["group"]
    pins = lead_pin(arrays["pin"])
    rows = np.arange(len(q))
    gid = np.where(pins >= 0, group[rows, np.maximum(pins, 0)], -2)
    members = (group == gid[:, None]) & (group >= 0)
    centroid = pin_group_centroid(arrays, pins)
    dist = np.linalg.norm(q - centroid[:, None, :], axis=2)
    dist = np.where(members, dist, np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # rows without a pin are all-NaN
        return np.nanmean(dist, axis=1), np.nanmax(dist, axis=1)


def vn_estimate_error(arrays: dict[str, np.ndarray]) -> np.ndarray:
    """(T,) mean over minimal-group members of ‖own virtual-node estimate (eq 14) − true centre (eq 13)‖.

    The true centre is the centroid of the agent's own group at the row; NaN in rows without a minimal
    group.
    """
    q, group, q_vn = arrays["q"], arrays["group"], arrays["q_vn"]
    t, n = group.shape
    err = np.full((t, n), np.nan)
    for gid in np.unique(group[group >= 0]):
        members = group == gid
        count = members.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            centre = (q * members[..., None]).sum(axis=1) / count[:, None]
        e = np.linalg.norm(q_vn - centre[:, None, :], axis=2)
        sel = members & np.isfinite(e)
        err[sel] = e[sel]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # rows without a minimal group are all-NaN
        return np.nanmean(err, axis=1)


def broken_edges_by_row(events: list[dict], ticks: np.ndarray) -> list[np.ndarray]:
    """For each recorded row, the (E, 2) edges broken by the splits in force at that row's tick.

    A split event's tick is when the new grouping applies; its ``broken_edges`` stay broken from then on,
    until a merge event (safe model) restores the broken edges among its ``members``.
    """
    changes = sorted(
        ((e["tick"], e["kind"], e) for e in events if e["kind"] in ("split", "merge")), key=lambda c: c[0]
    )
    out: list[np.ndarray] = []
    acc = np.zeros((0, 2), dtype=np.int64)
    j = 0
    for k in np.asarray(ticks):
        while j < len(changes) and changes[j][0] <= k:
            _, kind, e = changes[j]
            if kind == "split":
                edges = np.asarray(e.get("broken_edges", []), dtype=np.int64).reshape(-1, 2)
                acc = np.unique(np.vstack([acc, np.sort(edges, axis=1)]), axis=0)
            elif len(acc):
                inside = np.isin(acc, np.asarray(e.get("members", []), dtype=np.int64)).all(axis=1)
                acc = acc[~inside]
            j += 1
        out.append(acc)
    return out


def network_edges(q: np.ndarray, live: np.ndarray, r: float, broken: np.ndarray | None = None) -> np.ndarray:
    """(E, 2) edges ``i < j`` of the proximity graph (‖q_i − q_j‖ < r, §2.2) among ``live`` agents, minus
    the ``broken`` edges (the monitor's network graph)."""
    q = np.asarray(q, dtype=float)
    live = np.asarray(live, dtype=bool)
    n = len(q)
    ids = np.flatnonzero(live)
    if ids.size < 2:
        return np.zeros((0, 2), dtype=np.int64)
    from scipy.spatial.distance import pdist

    close = pdist(q[ids]) < r
    ii, jj = np.triu_indices(ids.size, k=1)
    a, b = ids[ii[close]], ids[jj[close]]
    if broken is not None and len(broken):
        bk = np.asarray(broken, dtype=np.int64).reshape(-1, 2)
        keep = ~np.isin(a * n + b, bk.min(axis=1) * n + bk.max(axis=1))
        a, b = a[keep], b[keep]
    return np.stack([a, b], axis=1).astype(np.int64)


def graph_components(
    q: np.ndarray, live: np.ndarray, r: float, broken: np.ndarray | None = None
) -> tuple[int, np.ndarray]:
    """Components of :func:`network_edges` among the ``live`` agents: ``(count, labels)``, label -1 for
    agents that are not live."""
    live = np.asarray(live, dtype=bool)
    n = len(live)
    if not live.any():
        return 0, np.full(n, -1, dtype=np.int64)
    labels = components(n, network_edges(q, live, r, broken), live)
    return int(labels.max()) + 1, labels
