"""Routes that lead a group's stranded piece back to the rest (safe model; docs/choices.md, "Navigation").

A group rounding the end of a wall can leave a few members on its far side
(:mod:`pinswarm.components.pieces`: members in one piece are within r of one another with no obstacle
between them). A group-aware operator, which knows the map, then plans a route
for that piece from its centre to the centre of the rest (the group's plan clearance r', a quarter of
the planning budget) and serves it with the group's reference (``Reference.rejoin``): each member of
the piece is steered by eq 16's plain form towards the route's waypoint ``spacing`` ahead of the
piece's progress, in place of eq 15's cohesion, which pulls straight through the wall. Decisions:

* a piece cut off for ``REJOIN_SECONDS`` without closing in by 1 m gets a route (event ``rejoin``);
* a piece whose members change, that makes no progress for ``STUCK_SECONDS``, or that reaches the end
  of its route while still cut off, gets a new route from where it is;
* a piece with no route is left to the plain law and tried again after ``RETRY_SECONDS``
  (event ``rejoin_no_route``);
* once no piece is cut off the guidance ends (event ``rejoined``).

The group is looked at every ``CHECK_TICKS`` ticks; between looks the waypoint follows the piece's
progress every tick. Deterministic: seeds derive from the scenario seed, the operator and a count.
"""

from __future__ import annotations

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


@dataclass
class _Route:
    members: tuple[int, ...]
    waypoints: np.ndarray
    arc: np.ndarray
    progress: float = 0.0
    mark: tuple[int, float] = (0, 0.0)  # (tick, progress) when progress last grew by STUCK_PROGRESS


class RejoinGuide:
    """One operator's rejoin guidance for its group (module docstring)."""

    def __init__(self, op_id: int, config) -> None:
        self.op_id = op_id
        self.config = config  # an OperatorConfig
        self.route: _Route | None = None
        self.mark: tuple[int, float] | None = None  # (tick, gap) since the piece was cut off
        self.retry_at = -1
        self.count = 0

    def reset(self) -> None:
        self.route, self.mark, self.retry_at = None, None, -1

    def step(self, k: int, tick: int, state: WorldState, info: GroupInfo, events: list[Event]):
        """Look at the group (every ``CHECK_TICKS``) and return the rejoin entries for ``tick``:
        ``((agent, x, y), ...)``, empty when no piece is led."""
        if k % CHECK_TICKS == 0 and len(info.members) > 1:
            self._look(k, tick, state, info, events)
        route = self.route
        if route is None:
            return ()
        live = [m for m in route.members if not state.failed[m] and m in info.members]
        if not live:
            self.route = None
            return ()
        centre = state.q[live].mean(axis=0)
        spacing = self.config.spacing
        route.progress = project_progress(route.waypoints, route.arc, centre, route.progress, spacing)
        if route.progress - route.mark[1] >= STUCK_PROGRESS:
            route.mark = (k, route.progress)
        wp = route.waypoints[lookahead_index(route.arc, route.progress, spacing)]
        return tuple((int(m), float(wp[0]), float(wp[1])) for m in live)

    def _look(self, k: int, tick: int, state: WorldState, info: GroupInfo, events: list[Event]) -> None:
        cfg = self.config
        members = np.asarray(info.members, dtype=np.int64)
        pieces = group_pieces(state.q, members, info.pin, cfg.sense_range, cfg.obstacles)
        base = {"operator": self.op_id, "group": info.gid}
        if pieces.whole:
            if self.route is not None:
                events.append(Event(tick, "rejoined", {**base, "members": list(self.route.members)}))
            self.reset()
            return
        if self.mark is None or pieces.gap <= self.mark[1] - CLOSING:
            self.mark = (k, pieces.gap)
        stranded = tuple(int(m) for m in pieces.stranded)
        route = self.route
        if route is not None:
            stuck = (k - route.mark[0]) * cfg.dt >= STUCK_SECONDS
            done = route.progress >= route.arc[-1] - STUCK_PROGRESS
            if route.members == stranded and not stuck and not done:
                return
            reason = "members changed" if route.members != stranded else ("stuck" if stuck else "route ended")
        else:
            if (k - self.mark[0]) * cfg.dt < REJOIN_SECONDS or k < self.retry_at:
                return
            reason = f"cut off for {REJOIN_SECONDS} s without closing in"
        self._plan(k, tick, pieces, stranded, base, reason, events)

    def _plan(self, k, tick, pieces, stranded, base, reason, events) -> None:
        cfg = self.config
        self.count += 1
        request = PlanRequest(
            start=pieces.start,
            goal=self._reachable(pieces.target),
            obstacles=cfg.obstacles,
            bounds=cfg.bounds,
            inflate=cfg.inflate,
            planner=cfg.planner,
            seed=child_seed(cfg.seed, "rejoin", self.op_id, self.count),
            max_iterations=max(1, cfg.max_iterations // 4),
            spacing=cfg.spacing,
        )
        result = plan(request)
        data = {**base, "members": list(stranded), "reason": reason, "message": result.message}
        if result.status != "ok" or len(result.waypoints) < 2:
            self.route = None
            self.retry_at = k + int(round(RETRY_SECONDS / cfg.dt))
            events.append(Event(tick, "rejoin_no_route", data))
            return
        w = np.asarray(result.waypoints, dtype=float)
        self.route = _Route(stranded, w, arc_lengths(w), 0.0, (k, 0.0))
        data.update(length=float(result.length), waypoints=w.tolist())
        events.append(Event(tick, "rejoin", data))

    def _reachable(self, point: tuple[float, float]) -> tuple[float, float]:
        """The point, or the nearest one a plan may end at (r' off obstacles, inside the map)."""
        cfg = self.config
        checker = CollisionChecker(cfg.obstacles, cfg.bounds, cfg.inflate)
        found = recover_start(point, checker)
        return point if found is None else (float(found[0]), float(found[1]))
