"""Operator: plans its group's path with RRT (Algorithm 1) and serves it as waypoints (§3.1).

* The tracked point is the pin's position, or the group's centre (eq 13) in a minimal group, where the
  navigation term steers the virtual node.
* It acts on tick k on the assignment in force at k and serves the reference for k+1; so a new group (in
  force from k+1) is planned for on tick k+1 and navigates from k+2.
* It replans when it gets a new group, when its group's membership changes (a split) and on a new goal,
  always from the tracked point. Plan seeds derive from the scenario seed, the operator id and the plan
  count, so every wiring plans the same path.
* It advances to the next waypoint once the tracked point is within the acceptance radius of the
  current one; the last waypoint (the goal) is held.
* No path within the iteration budget is a reported state ("no_path"): the pin gets no navigation term
  and the operator retries every ``retry_ticks``.
* An external operator may claim the group (``claim``); the RRT operator then yields and serves the
  claimant's references instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pinswarm.components.messages import Assignment, Event, GroupInfo, Reference, WorldState
from pinswarm.geometry import Bounds, ObstacleSet
from pinswarm.planning import PlanRequest, WaypointFollower, plan, refined
from pinswarm.seeding import child_seed


@dataclass(frozen=True)
class OperatorConfig:
    obstacles: ObstacleSet
    bounds: Bounds
    inflate: float
    planner: str = "rrt"
    max_iterations: int = 20000
    spacing: float = 1.0
    acceptance_radius: float = 0.5
    seed: int = 0
    explicit_waypoints: tuple[tuple[float, float], ...] | None = None
    retry_ticks: int = 50
    refine: bool = False  # plan with pinswarm.planning.refined (taut, shortest routes)


class Operator:
    def __init__(self, op_id: int, config: OperatorConfig):
        self.op_id = int(op_id)
        self.config = config
        self.gid: int | None = None
        self.members: tuple[int, ...] = ()
        self.goal: tuple[float, float] | None = None
        self.waypoints = np.zeros((0, 2))
        self.index = 0
        self.status = "idle"
        self.plan_count = 0
        self.last_plan_tick = -(10**9)
        self.external: tuple[float, float] | None = None
        self.claimed_by: str | None = None
        self._pending: list[tuple[str, dict]] = []  # claims, releases, references: logged with the next tick

    @staticmethod
    def tracked_point(info: GroupInfo, state: WorldState) -> np.ndarray:
        members = np.asarray(info.members, dtype=np.int64)
        if info.minimal or info.pin < 0:
            return state.q[members].mean(axis=0)
        return state.q[info.pin]

    def _plan(self, tick: int, start: np.ndarray, goal: tuple[float, float]) -> Event:
        cfg = self.config
        if cfg.explicit_waypoints is not None and self.plan_count == 0:
            self.waypoints = np.asarray(cfg.explicit_waypoints, dtype=float).reshape(-1, 2)
            self.index = 0
            self.status = "ok"
            self.plan_count += 1
            self.last_plan_tick = tick
            return Event(
                tick,
                "plan",
                {
                    "operator": self.op_id,
                    "group": self.gid,
                    "status": "ok",
                    "source": "scenario",
                    "waypoints": self.waypoints.tolist(),
                },
            )
        seed = child_seed(cfg.seed, "operator", self.op_id, self.plan_count)
        request = PlanRequest(
            start=(float(start[0]), float(start[1])),
            goal=(float(goal[0]), float(goal[1])),
            obstacles=cfg.obstacles,
            bounds=cfg.bounds,
            inflate=cfg.inflate,
            planner=cfg.planner,
            seed=seed,
            max_iterations=cfg.max_iterations,
            spacing=cfg.spacing,
        )
        result = plan(refined(request) if cfg.refine else request)
        self.plan_count += 1
        self.last_plan_tick = tick
        self.status = "ok" if result.status == "ok" else "no_path"
        self.waypoints = np.asarray(result.waypoints, dtype=float).reshape(-1, 2)
        self.index = 0
        return Event(
            tick,
            "plan",
            {
                "operator": self.op_id,
                "group": self.gid,
                "status": result.status,
                "message": result.message,
                "start": [float(start[0]), float(start[1])],
                "goal": list(goal),
                "length": float(result.length),
                "iterations": int(result.iterations),
                "planner": cfg.planner,
                "seed": int(seed),
                "waypoints": self.waypoints.tolist(),
            },
        )

    def claim(self, claimant: str) -> None:
        self.claimed_by = claimant
        self._pending.append(("operator_claimed", {"claimant": claimant}))

    def release(self) -> None:
        self._pending.append(("operator_released", {"claimant": self.claimed_by}))
        self.claimed_by = None
        self.external = None
        self.gid = None  # replan from where the group is now

    def set_external_reference(self, q_ref: tuple[float, float]) -> None:
        self.external = (float(q_ref[0]), float(q_ref[1]))
        self._pending.append(("operator_external_reference", {"q_ref": list(self.external)}))

    def step(
        self, state: WorldState, assignment: Assignment, tick: int | None = None
    ) -> tuple[Reference | None, list[Event]]:
        """Observe tick k and the assignment in force at k; return the reference for ``tick`` (k+1).

        The operator acts on the assignment in force at k, not on the monitor's decision of the same
        tick: a group created at k+1 is planned for on tick k+1 and gets its reference from k+2. This keeps
        the operators off the tick's critical path in the distributed runtime (DESIGN §3: fixed latencies).
        """
        k = state.tick
        tick = k + 1 if tick is None else int(tick)
        events: list[Event] = [
            Event(tick, kind, {"operator": self.op_id, "group": self.gid, **data})
            for kind, data in self._pending
        ]
        self._pending = []
        info = next((g for g in assignment.groups if g.operator == self.op_id), None)
        if info is None:
            if self.gid is not None:
                events.append(Event(tick, "operator_idle", {"operator": self.op_id, "group": self.gid}))
            self.gid, self.members, self.status = None, (), "idle"
            return None, events
        tracked = self.tracked_point(info, state)
        replan = info.gid != self.gid or info.members != self.members or info.goal != self.goal
        if self.status == "no_path" and k - self.last_plan_tick >= self.config.retry_ticks:
            replan = True
        self.gid, self.members, self.goal = info.gid, info.members, info.goal
        if self.claimed_by is not None:
            if self.external is None:
                return Reference(tick, self.op_id, info.gid, tuple(tracked), (0.0, 0.0), -1, "idle"), events
            return Reference(tick, self.op_id, info.gid, self.external, (0.0, 0.0), -1, "external"), events
        if replan:
            events.append(self._plan(tick, tracked, info.goal))
        if self.status != "ok" or len(self.waypoints) == 0:
            return Reference(
                tick, self.op_id, info.gid, tuple(map(float, tracked)), (0.0, 0.0), -1, self.status
            ), events
        follower = WaypointFollower(self.waypoints, self.config.acceptance_radius)
        self.index = follower.advance(self.index, tracked)
        wp = self.waypoints[self.index]
        status = "arrived" if self.index == len(self.waypoints) - 1 else "ok"
        return Reference(
            tick, self.op_id, info.gid, (float(wp[0]), float(wp[1])), (0.0, 0.0), self.index, status
        ), events
