"""Path post-processing: deterministic shortcutting, tightening, resampling into waypoints, length.

* :func:`shortcut` — greedy visibility shortcut: from the current vertex jump to the *farthest* later
  vertex whose straight segment is exactly collision-free (all later vertices are tested in one
  vectorised call); if none is visible keep the next vertex. No randomness, so the result is a pure
  function of the input path (:func:`shortcut_indices` gives the kept vertex indices; with
  ``strict=True`` it refuses to fall back on an unchecked segment).
* :func:`tighten` — the post-processing :func:`.planner.plan` applies to every backend's path, towards
  the locally shortest (taut) path around the inflated obstacles, in two phases:

  1. *Sliding* (shortcuts between points on the segments, not only between vertices): the path is cut
     at :func:`cut_points` (2 cm from each vertex, doubling towards the middle of each segment, at
     most 2 m apart) and shortcut greedily forwards, then backwards. Each pass lets a corner slide
     along the obstacle it wraps; repeated while a pass gains more than ``rtol`` of the length.
  2. *Corner cutting*: the greedy shortcut stops at a polygon whose segments are tangent to the
     obstacle, with one corner per wrapped obstacle. :func:`_corner_cut_pass` replaces every corner
     that turns by more than ~0.05 rad by the longest exactly valid symmetric chord (one vectorised
     check for all corners and 16 candidate cuts each), so the polygon approaches the arc; repeated
     while a pass gains more than ``rtol``.

  Every output segment was accepted by the exact checker (a pass that cannot certify one, e.g.
  because a cut point rounded into the obstacle, is discarded), and a pass is kept only if it
  shortens the path, so the output is never longer than the input and keeps its first and last
  vertex bit for bit. No randomness: a pure function of the input path.
* :func:`resample` — waypoints every at most ``spacing`` metres *along* the polyline. Each polyline
  segment of length ``l`` is cut into ``ceil(l / spacing)`` equal pieces, so every polyline vertex is a
  waypoint (the chords never cut a corner: each waypoint segment lies on a checked segment), the first
  waypoint is the first vertex and the last waypoint is exactly the last vertex (the goal).
* :func:`path_length` — polyline length (``math.fsum`` of exactly rounded segment lengths).
"""

from __future__ import annotations

import math

import numpy as np

from .collision import CollisionChecker

__all__ = [
    "TIGHTEN_MAX_CUT",
    "TIGHTEN_MIN_CUT",
    "TIGHTEN_PASSES",
    "TIGHTEN_RTOL",
    "cut_points",
    "path_length",
    "resample",
    "shortcut",
    "shortcut_indices",
    "tighten",
]

TIGHTEN_MIN_CUT = 0.02
"""First cut (m) of :func:`tighten` from each end of a segment; the cuts double from there."""

TIGHTEN_MAX_CUT = 2.0
"""Largest gap (m) between cuts of :func:`tighten` (the middle of long segments)."""


def _fractions(first: float, ratio: float, count: int) -> np.ndarray:
    out = [first]
    for _ in range(count - 1):
        out.append(out[-1] * ratio)  # repeated IEEE products, no pow(): the same bits everywhere
    return np.array(out)


CORNER_FRACTIONS = _fractions(0.5, 0.7, 16)
"""Candidate corner cuts of :func:`tighten`, as fractions of the shorter leg (0.5 down to ~0.002)."""

CORNER_MIN_COS = 0.99875
"""Corners whose turning angle has a cosine above this (turning less than ~0.05 rad) are not cut:
cutting one at distance ``t`` gains at most about ``t * turn**2 / 4``. A literal, not ``cos(0.05)``,
so the threshold has the same bits on every machine."""

TIGHTEN_PASSES = 8
"""Default maximum number of passes of each phase of :func:`tighten`."""

TIGHTEN_RTOL = 3e-4
"""Default relative length gain of one pass below which a phase of :func:`tighten` stops."""


def path_length(points) -> float:
    """Length of the polyline through ``points`` (L, 2); 0.0 for fewer than two points."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if pts.shape[0] < 2:
        return 0.0
    d = pts[1:] - pts[:-1]
    return math.fsum(np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]).tolist())


def shortcut_indices(path, checker: CollisionChecker, *, strict: bool = False) -> list[int] | None:
    """Indices of the vertices :func:`shortcut` keeps (increasing, first 0 and last ``L - 1``).

    With ``strict`` every kept segment must be accepted by ``checker``: when no later vertex is
    visible the result is ``None`` instead of falling back to the (assumed valid) next vertex.
    """
    pts = np.asarray(path, dtype=float).reshape(-1, 2)
    n = pts.shape[0]
    if n <= 1:
        return list(range(n))
    keep = [0]
    i = 0
    while i < n - 1:
        later = pts[i + 1 :]
        ok = checker.segments_valid(np.broadcast_to(pts[i], later.shape), later)
        visible = np.flatnonzero(ok)
        if visible.size:
            j = i + 1 + int(visible[-1])
        elif strict:
            return None
        else:
            j = i + 1
        keep.append(j)
        i = j
    return keep


def shortcut(path, checker: CollisionChecker) -> np.ndarray:
    """Greedy farthest-visible shortcut of ``path`` (L, 2); keeps the first and last vertex.

    The input's consecutive segments are assumed valid; every segment of the output is either one of
    them or was checked exactly by ``checker``.
    """
    pts = np.asarray(path, dtype=float).reshape(-1, 2)
    if pts.shape[0] <= 2:
        return pts.copy()
    return pts[shortcut_indices(pts, checker)].copy()


def _segments(pts: np.ndarray):
    """(a, b, dx, dy, length) of every segment of ``pts`` with a != b, in order."""
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        dx = b[0] - a[0]
        dy = b[1] - a[1]
        if dx == 0.0 and dy == 0.0:
            continue
        yield a, b, dx, dy, math.sqrt(dx * dx + dy * dy)


def cut_points(path, min_cut: float = TIGHTEN_MIN_CUT, max_cut: float = TIGHTEN_MAX_CUT) -> np.ndarray:
    """The vertices of ``path`` (L, 2) plus cut points on every segment, in path order.

    From each end of a segment of length ``l`` the cuts lie at ``min_cut * 2**k`` while that is below
    ``l / 2`` and at most ``max_cut``; the rest of the segment is cut evenly at most ``max_cut`` apart.
    Fine near the vertices (where a shortcut lands when it slides a corner along an obstacle), coarse
    in between. The first and last vertex are kept bit for bit; zero-length segments are skipped.
    """
    pts = np.asarray(path, dtype=float).reshape(-1, 2)
    if pts.shape[0] == 0:
        return np.zeros((0, 2))
    out = [pts[:1]]
    for a, b, dx, dy, length in _segments(pts):
        ends = []
        d = min_cut
        while d < 0.5 * length and d <= max_cut:
            ends.append(d)
            d *= 2.0
        inner = ends[-1] if ends else 0.0
        pieces = max(1, math.ceil((length - 2.0 * inner) / max_cut))
        middle = inner + (length - 2.0 * inner) * np.arange(1, pieces) / pieces
        near = np.array(ends)
        frac = np.unique(np.concatenate([near, middle, length - near]) / length)
        frac = frac[(frac > 0.0) & (frac < 1.0)]
        if frac.size:
            out.append(np.column_stack([a[0] + dx * frac, a[1] + dy * frac]))
        out.append(b[None, :])
    cut = np.vstack(out)
    cut[-1] = pts[-1]
    return cut


def _tighten_pass(
    pts: np.ndarray, checker: CollisionChecker, min_cut: float, max_cut: float
) -> np.ndarray | None:
    """One forward and one backward strict greedy shortcut over the cut points of ``pts``."""
    for _ in range(2):
        cut = cut_points(pts, min_cut, max_cut)
        keep = shortcut_indices(cut, checker, strict=True)
        if keep is None:
            return None
        pts = cut[keep][::-1]
    return pts.copy()


def _corner_cut_pass(pts: np.ndarray, checker: CollisionChecker) -> np.ndarray | None:
    """Cut every interior corner ``v`` (between ``a`` and ``b``) by the chord ``p -> q``, ``p`` on
    ``v -> a`` and ``q`` on ``v -> b`` both at distance ``t`` from ``v``, with the largest
    ``t = f * min(|va|, |vb|)``, ``f`` in ``CORNER_FRACTIONS``, whose chord the checker accepts (all
    candidates in one call; ``f <= 1/2`` keeps neighbouring cuts apart). Corners without a valid
    chord stay. The new path is re-checked exactly; None if any segment fails (rounding of the cut
    points) or nothing was cut."""
    if pts.shape[0] < 3:
        return None
    a, v, b = pts[:-2], pts[1:-1], pts[2:]
    va, vb = a - v, b - v
    la = np.sqrt(va[:, 0] * va[:, 0] + va[:, 1] * va[:, 1])
    lb = np.sqrt(vb[:, 0] * vb[:, 0] + vb[:, 1] * vb[:, 1])
    short = np.minimum(la, lb)
    # cos(turning angle) = -cos(angle a-v-b) = -dot / (la * lb); cut only corners that really turn
    dot = va[:, 0] * vb[:, 0] + va[:, 1] * vb[:, 1]
    live = (short > 0.0) & (-dot < CORNER_MIN_COS * la * lb)
    if not live.any():
        return None
    f = CORNER_FRACTIONS[None, :]
    ta = np.where(live, short / np.where(live, la, 1.0), 0.0)[:, None] * f  # (m, K) fractions of va
    tb = np.where(live, short / np.where(live, lb, 1.0), 0.0)[:, None] * f
    p = v[:, None, :] + va[:, None, :] * ta[:, :, None]
    q = v[:, None, :] + vb[:, None, :] * tb[:, :, None]
    ok = checker.segments_valid(p.reshape(-1, 2), q.reshape(-1, 2)).reshape(p.shape[0], -1)
    ok &= live[:, None]
    cut = ok.any(axis=1)
    if not cut.any():
        return None
    k = np.argmax(ok, axis=1)  # the largest valid fraction (fractions decrease)
    pieces = [pts[:1]]
    for i in range(v.shape[0]):
        if cut[i]:
            pieces.append(np.vstack([p[i, k[i]], q[i, k[i]]]))
        else:
            pieces.append(v[i : i + 1])
    pieces.append(pts[-1:])
    new = np.vstack(pieces)
    if not checker.segments_valid(new[:-1], new[1:]).all():
        return None
    return new


def _shorter(pts: np.ndarray, length: float, new: np.ndarray | None) -> tuple[np.ndarray, float]:
    """``(new, its length)`` if ``new`` exists and is strictly shorter, else ``(pts, length)``."""
    if new is None:
        return pts, length
    new_length = path_length(new)
    return (new, new_length) if new_length < length else (pts, length)


def tighten(
    path,
    checker: CollisionChecker,
    *,
    min_cut: float = TIGHTEN_MIN_CUT,
    max_cut: float = TIGHTEN_MAX_CUT,
    max_passes: int = TIGHTEN_PASSES,
    rtol: float = TIGHTEN_RTOL,
) -> np.ndarray:
    """Tighten ``path`` (L, 2) towards the taut path: sliding, then corner cutting (module docstring).

    The input's consecutive segments are assumed valid; the first and last vertex are kept bit for
    bit. A single point or a path whose shortcut is one segment comes back as that shortcut.
    """
    if not (0.0 < min_cut <= max_cut and math.isfinite(max_cut)):
        raise ValueError(f"need 0 < min_cut <= max_cut < inf, got {min_cut!r}, {max_cut!r}")
    pts = shortcut(path, checker)
    if pts.shape[0] <= 2:
        return pts
    length = path_length(pts)
    for _ in range(max_passes):
        before = length
        pts, length = _shorter(pts, length, _tighten_pass(pts, checker, min_cut, max_cut))
        if pts.shape[0] <= 2 or not before - length > rtol * length:
            break
    for _ in range(max_passes):
        before = length
        pts, length = _shorter(pts, length, _corner_cut_pass(pts, checker))
        if not before - length > rtol * length:
            break
    return pts


def resample(path, spacing: float = 1.0) -> np.ndarray:
    """Waypoints (K, 2) along ``path`` with consecutive spacing ``<= spacing`` (see module docstring).

    Zero-length segments (identical consecutive vertices) are skipped; a path that is a single point
    gives that one waypoint.
    """
    if not (spacing > 0.0 and math.isfinite(spacing)):
        raise ValueError(f"spacing must be a positive finite number, got {spacing!r}")
    pts = np.asarray(path, dtype=float).reshape(-1, 2)
    if pts.shape[0] == 0:
        return np.zeros((0, 2))
    out = [pts[:1]]
    for a, b, dx, dy, length in _segments(pts):  # length may underflow to 0: one piece
        pieces = max(1, math.ceil(length / spacing))
        if pieces > 1:
            frac = np.arange(1, pieces, dtype=float) / pieces
            out.append(np.column_stack([a[0] + dx * frac, a[1] + dy * frac]))
        out.append(b[None, :])
    wps = np.vstack(out)
    wps[-1] = pts[-1]
    return wps
