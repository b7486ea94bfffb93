"""Routes that lead a group's stranded pieces back to the rest (safe model; docs/choices.md, "Navigation").

A group rounding the end of a wall can leave a few members on its far side
(:mod:`pinswarm.components.pieces`: members in one piece are within r of one another with no obstacle
between them). A group-aware operator, which knows the map, then plans a route for such a piece from
its centre to the centre of the rest (the group's plan clearance r', a quarter of the planning budget,
then the whole budget if that found none) and serves it with the group's reference
(``Reference.rejoin``): each member of the piece is steered by eq 16's plain form towards the route's
waypoint ``spacing`` ahead of the piece's progress, in place of eq 15's cohesion, which pulls straight
through the wall. Decisions:

* up to ``MAX_PIECES`` pieces are led at once, each on its own route (the largest first: a piece
  without a route does not hold up the others);
* a piece cut off for ``REJOIN_SECONDS`` without closing in by 1 m gets a route (event ``rejoin``);
* a piece whose members change, that makes no progress for ``STUCK_SECONDS``, or that reaches the end
  of its route while still cut off, gets a new route from where it is;
* a piece with no route is left to the plain law and tried again after ``RETRY_SECONDS``
  (event ``rejoin_no_route``);
* a led piece that is no longer cut off has rejoined (event ``rejoined``), and once no piece is cut
  off the guidance ends.

The group is looked at every ``CHECK_TICKS`` ticks; between looks the waypoint follows the piece's
progress every tick. Deterministic: seeds derive from the scenario seed, the operator and a count.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from pinswarm.components.messages import Event, GroupInfo, WorldState
from pinswarm.components.pieces import group_pieces
from pinswarm.planning import PlanRequest, plan, recover_start
from pinswarm.planning.collision import CollisionChecker
from pinswarm.planning.progress import arc_lengths, lookahead_index, project_progress
from pinswarm.seeding import child_seed

__all__ = ["RejoinGuide", "CHECK_TICKS"]

REJOIN_SECONDS = 3.0  # s cut off without closing in before the piece gets a route
CHECK_TICKS = 25  # ticks between two looks at the group's pieces
STUCK_SECONDS = 8.0
STUCK_PROGRESS = 0.5  # m
RETRY_SECONDS = 10.0
CLOSING = 1.0  # m: a gap that shrank this much since the last mark is closing by itself
MAX_PIECES = 4  # stranded pieces led back at once


@dataclass
class _Route:
    members: tuple[int, ...]
    waypoints: np.ndarray
    arc: np.ndarray
    progress: float = 0.0
    mark: tuple[int, float] = (0, 0.0)  # (tick, progress) when progress last grew by STUCK_PROGRESS


@dataclass
class _Piece:
    """A stranded piece the guide follows from look to look."""

    members: tuple[int, ...]
    mark: tuple[int, float]  # (tick, gap) since it was cut off without closing in by CLOSING
    route: _Route | None = None
    retry_at: int = -1


class RejoinGuide:
    """One operator's rejoin guidance for its group (module docstring)."""

    def __init__(self, op_id: int, config) -> None:
        self.op_id = op_id
        self.config = config  # an OperatorConfig
        self.pieces: list[_Piece] = []
        self.count = 0

    @property
    def routes(self) -> tuple[_Route, ...]:
        """The routes being served, largest piece first."""
        return tuple(p.route for p in self.pieces if p.route is not None)

    def reset(self) -> None:
        self.pieces = []

    def step(self, k: int, tick: int, state: WorldState, info: GroupInfo, events: list[Event]):
        """Look at the group (every ``CHECK_TICKS``) and return the rejoin entries for ``tick``:
        ``((agent, x, y), ...)``, empty when no piece is led."""
        if k % CHECK_TICKS == 0 and len(info.members) > 1:
            self._look(k, tick, state, info, events)
        entries: list[tuple[int, float, float]] = []
        spacing = self.config.spacing
        in_group = set(info.members)
        for piece in self.pieces:
            route = piece.route
            if route is None:
                continue
            live = [m for m in route.members if not state.failed[m] and m in in_group]
            if not live:
                piece.route = None
                continue
            centre = state.q[live].mean(axis=0)
            route.progress = project_progress(route.waypoints, route.arc, centre, route.progress, spacing)
            if route.progress - route.mark[1] >= STUCK_PROGRESS:
                route.mark = (k, route.progress)
            wp = route.waypoints[lookahead_index(route.arc, route.progress, spacing)]
            entries.extend((int(m), float(wp[0]), float(wp[1])) for m in live)
        return tuple(entries)

    def _look(self, k: int, tick: int, state: WorldState, info: GroupInfo, events: list[Event]) -> None:
        cfg = self.config
        members = np.asarray(info.members, dtype=np.int64)
        pieces = group_pieces(state.q, members, info.pin, cfg.sense_range, cfg.obstacles)
        base = {"operator": self.op_id, "group": info.gid}
        if pieces.whole:
            led = sorted(m for p in self.pieces if p.route is not None for m in p.route.members)
            if led:
                events.append(Event(tick, "rejoined", {**base, "members": led}))
            self.reset()
            return
        target = np.asarray(pieces.target)
        previous, now = list(self.pieces), []
        for ids in pieces.others[:MAX_PIECES]:
            stranded = tuple(int(m) for m in ids)
            centre = state.q[ids].mean(axis=0)
            gap = float(np.hypot(*(centre - target)))
            piece = self._match(previous, stranded)
            if piece is None:
                piece = _Piece(stranded, (k, gap))
            elif gap <= piece.mark[1] - CLOSING:
                piece.mark = (k, gap)
            now.append(piece)
            piece.members = stranded
            route = piece.route
            if route is not None:
                stuck = (k - route.mark[0]) * cfg.dt >= STUCK_SECONDS
                done = route.progress >= route.arc[-1] - STUCK_PROGRESS
                if route.members == stranded and not stuck and not done:
                    continue
                reason = (
                    "members changed" if route.members != stranded else ("stuck" if stuck else "route ended")
                )
            else:
                if (k - piece.mark[0]) * cfg.dt < REJOIN_SECONDS or k < piece.retry_at:
                    continue
                reason = f"cut off for {REJOIN_SECONDS} s without closing in"
            self._plan(
                k, tick, piece, (float(centre[0]), float(centre[1])), pieces.target, base, reason, events
            )
        for gone in previous:  # a led piece no longer cut off has rejoined
            if gone.route is not None:
                events.append(Event(tick, "rejoined", {**base, "members": list(gone.route.members)}))
        self.pieces = now

    @staticmethod
    def _match(previous: list[_Piece], stranded: tuple[int, ...]) -> _Piece | None:
        """Take from ``previous`` the piece sharing the most members with ``stranded`` (first on ties)."""
        ids = set(stranded)
        best, shared = None, 0
        for piece in previous:
            n = len(ids.intersection(piece.members))
            if n > shared:
                best, shared = piece, n
        if best is not None:
            previous.remove(best)
        return best

    def _plan(self, k, tick, piece: _Piece, start, target, base, reason, events) -> None:
        cfg = self.config
        self.count += 1
        request = PlanRequest(
            start=start,
            goal=self._reachable(target),
            obstacles=cfg.obstacles,
            bounds=cfg.bounds,
            inflate=cfg.inflate,
            planner=cfg.planner,
            seed=child_seed(cfg.seed, "rejoin", self.op_id, self.count),
            max_iterations=max(1, cfg.max_iterations // 4),
            spacing=cfg.spacing,
        )
        result = plan(request)
        if result.status != "ok" and request.max_iterations < cfg.max_iterations:
            # A winding channel can take RRT more than the quarter budget: then the whole budget.
            result = plan(dataclasses.replace(request, max_iterations=cfg.max_iterations))
        data = {**base, "members": list(piece.members), "reason": reason, "message": result.message}
        if result.status != "ok" or len(result.waypoints) < 2:
            piece.route = None
            piece.retry_at = k + int(round(RETRY_SECONDS / cfg.dt))
            events.append(Event(tick, "rejoin_no_route", data))
            return
        w = np.asarray(result.waypoints, dtype=float)
        piece.route = _Route(piece.members, w, arc_lengths(w), 0.0, (k, 0.0))
        data.update(length=float(result.length), waypoints=w.tolist())
        events.append(Event(tick, "rejoin", data))

    def _reachable(self, point: tuple[float, float]) -> tuple[float, float]:
        """The point, or the nearest one a plan may end at (r' off obstacles, inside the map)."""
        cfg = self.config
        checker = CollisionChecker(cfg.obstacles, cfg.bounds, cfg.inflate)
        found = recover_start(point, checker)
        return point if found is None else (float(found[0]), float(found[1]))
