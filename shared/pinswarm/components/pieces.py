"""A group in pieces, and the stranded piece its operator leads back (safe model; docs/choices.md,
"Navigation").

A group rounding the end of a wall can leave a few members on its far side. Under eq 15 a minimal
group's cohesion term pulls them straight at the wall, towards the group's centre, so they stay there and
anchor the whole group. A group-aware operator then plans a route for them back to the rest
(:class:`pinswarm.components.operator.Operator`, ``Reference.rejoin``); this module finds them. Pure:
positions in, ids out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pinswarm.geometry import ObstacleSet, sight_blocked
from pinswarm.network import components, proximity_edges

__all__ = ["Pieces", "group_pieces", "piece_labels", "pin_cut_off", "sight_blocked"]


@dataclass(frozen=True)
class Pieces:
    """The pieces of a group: members within r of one another (transitively), with no obstacle on the
    straight line between them, form one piece."""

    main: np.ndarray  # member ids of the largest piece
    stranded: np.ndarray  # member ids of the largest other piece without the pin (may be empty)
    gap: float  # distance between the two pieces' centres (0 when whole)
    target: tuple[float, float] | None  # the main piece's centre (None when whole)
    start: tuple[float, float] | None  # the stranded piece's centre (None when whole)
    others: tuple[np.ndarray, ...] = ()  # every piece but the main one and the pin's, largest first

    @property
    def whole(self) -> bool:
        """No piece is cut off (the group is whole, or only its pin is apart)."""
        return len(self.stranded) == 0


def piece_labels(pts: np.ndarray, r: float, obstacles: ObstacleSet | None = None) -> np.ndarray:
    """(M,) piece label of each point: points within ``r`` of one another (transitively) with no
    obstacle on the straight line between them share a label."""
    edges = proximity_edges(pts, r)
    if obstacles is not None and len(edges):
        edges = edges[~sight_blocked(pts[edges[:, 0]], pts[edges[:, 1]], obstacles)]
    return components(len(pts), edges)


def pin_cut_off(
    q: np.ndarray, members: np.ndarray, pin: int, r: float, obstacles: ObstacleSet | None = None
) -> tuple[np.ndarray, np.ndarray] | None:
    """``(main, pin_piece)`` when the group's pin is cut off from its largest piece: the largest piece
    (member ids; ties: the smallest member id) is strictly larger than the piece holding the pin.
    None when the pin is in a largest piece, or is not a member."""
    members = np.asarray(members, dtype=np.int64)
    where = np.flatnonzero(members == pin)
    if len(where) == 0 or len(members) < 2:
        return None
    labels = piece_labels(np.asarray(q, dtype=float)[members], r, obstacles)
    counts = np.bincount(labels)
    main_label = int(np.argmax(counts))
    pin_label = int(labels[where[0]])
    if counts[pin_label] >= counts[main_label]:
        return None
    return members[labels == main_label], members[labels == pin_label]


def group_pieces(
    q: np.ndarray, members: np.ndarray, pin: int, r: float, obstacles: ObstacleSet | None = None
) -> Pieces:
    """The group's pieces (members in sight of one another through ``obstacles``, if given).

    ``q`` is every agent's position, ``members`` the group's ids (ascending), ``pin`` its pin (-1: none).
    The main piece is the largest (ties: the one with the smallest member id); the stranded piece is
    the largest of the others (same tie rule) that does not hold the pin: a pin that leads its group
    is where the group is going, not a piece cut off from it. ``others`` lists all such pieces in that
    order.
    """
    members = np.asarray(members, dtype=np.int64)
    pts = np.asarray(q, dtype=float)[members]
    labels = piece_labels(pts, r, obstacles)
    counts = np.bincount(labels)
    if len(counts) < 2:
        return Pieces(members, members[:0], 0.0, None, None)
    main_label = int(np.argmax(counts))  # argmax: the first (smallest member id) among ties
    others = counts.copy()
    others[main_label] = -1
    where = np.flatnonzero(members == pin)
    if len(where):
        others[labels[where[0]]] = -1
    if others.max() <= 0:
        return Pieces(members, members[:0], 0.0, None, None)
    order = sorted(np.flatnonzero(others > 0).tolist(), key=lambda label: (-counts[label], label))
    stranded_label = order[0]  # labels number pieces by their smallest member: the tie rule
    main = labels == main_label
    stranded = labels == stranded_label
    c_main = pts[main].mean(axis=0)
    c_stranded = pts[stranded].mean(axis=0)
    gap = float(np.hypot(*(c_stranded - c_main)))
    return Pieces(
        members[main],
        members[stranded],
        gap,
        (float(c_main[0]), float(c_main[1])),
        (float(c_stranded[0]), float(c_stranded[1])),
        tuple(members[labels == label] for label in order),
    )
