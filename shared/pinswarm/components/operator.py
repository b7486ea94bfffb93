"""Operator: plans its group's path with RRT (Algorithm 1) and serves it as waypoints (§3.1).

* The tracked point is the pin's position, or the group's centre (eq 13) in a minimal group, where the
  navigation term steers the virtual node.
* It acts on tick k on the assignment in force at k and serves the reference for k+1; so a new group (in
  force from k+1) is planned for on tick k+1 and navigates from k+2.
* It replans when it gets a new group, when its group's membership changes (a split) and on a new goal,
  always from the tracked point. Plan seeds derive from the scenario seed, the operator id and the plan
  count, so every wiring plans the same path.
* It advances to the next waypoint once the tracked point is within the acceptance radius of the
  current one; the last waypoint (the goal) is held. With ``advance_on = "centroid"`` (scenario
  ``control.waypoint_advance``) the group's centre is tested instead of the pin: §4.2's "the waypoints
  define the desired position of the geometric center of the group" read with γ on the pin's state.
* The reference velocity p_goal of eq 16 is 0, or with ``reference_speed`` > 0 (scenario
  ``control.reference_speed``) the path's velocity at that speed: the unit direction of the path leg
  that ends at the current waypoint, times the speed (0 at the held goal).
* No path within the iteration budget is a reported state ("no_path"): the pin gets no navigation term
  and the operator retries every ``retry_ticks``.
* An external operator may claim the group (``claim``); the RRT operator then yields and serves the
  claimant's references instead.

Group-aware operators (``OperatorConfig.group_aware``, on under the safe model; docs/choices.md,
"Navigation"), each a departure from the paper's literal operator:

* the plan is for the group's footprint (``footprint``, scenario ``control.plan_clearance``): it
  keeps ``r' + s·R`` off obstacles (R the group's radius about its centre, capped at
  ``MAX_FOOTPRINT``) for the largest share s of ``CLEARANCE_LADDER`` (1, 1/2, 1/4, 1/8) that has a
  route, else r' (a passage too narrow for the group, where the split or a single file is expected),
  and last ``NARROW_SHARE · r'`` (a gap narrower than 2 r', which the agents pass in single file: they
  keep only the safety clearance). In a passage a little narrower than the group, the route thus runs
  as far from its ends as the passage allows instead of hugging them at r' (a group whose centre grazes
  a wall's end straddles it and stalls there). Wider attempts get ``WIDE_BUDGET`` of the iteration
  budget; a failed plan's message lists the clearances tried;
* the served waypoint follows the group's progress along the path (:mod:`pinswarm.planning.progress`):
  the first waypoint ``lookahead`` (the spacing, or R/2 if larger) beyond the centre's progress;
* a group whose progress grows by less than ``STUCK_PROGRESS`` in ``STUCK_SECONDS`` is stuck: event
  ``stuck``, and the operator replans from the centre with the stretch just failed blocked (a circle
  of ``BLOCK_RADIUS`` around the waypoint it was led to), falling back to an unblocked plan;
* a non-minimal group's pin is served the centre drive's reference (:mod:`pinswarm.planning.drive`,
  ``OperatorConfig.drive``): the one for which its eq 16 term is the force that takes the group's centre
  towards the served waypoint at a speed it can turn and brake from, and to rest on the goal (a minimal
  group steers its centre already);
* without the drive, at the last waypoint (the goal), once the group's centre is within the arrival
  radius of it, the pin of a non-minimal group is led to goal + (pin - centre);
* a goal with no route is reported once (event ``no_route``); the operator then backs off, doubling
  the wait between attempts up to ``MAX_RETRY_TICKS``;
* members cut off from the rest of the group (typically behind a wall whose end the group rounded) are
  led back along a route of their own (:mod:`pinswarm.components.rejoin`, ``Reference.rejoin``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from pinswarm.arrival import arrival_radius
from pinswarm.components.messages import Assignment, Event, GroupInfo, Reference, WorldState
from pinswarm.components.rejoin import RejoinGuide
from pinswarm.geometry import Bounds, Circle, ObstacleSet
from pinswarm.planning import PlanRequest, WaypointFollower, drive, path_velocity, plan, refined
from pinswarm.planning.progress import arc_lengths, lookahead_index, project_progress
from pinswarm.seeding import child_seed

MAX_FOOTPRINT = 3.0  # m: the largest group radius a plan keeps off obstacles beyond r'
WIDE_BUDGET = 0.25  # part of the iteration budget for each wider-than-r' attempt
STUCK_PROGRESS = 0.5  # m
STUCK_SECONDS = 8.0
BLOCK_RADIUS = 1.0  # m
MAX_RETRY_TICKS = 3000
CLEARANCE_LADDER = (1.0, 0.5, 0.25, 0.125, 0.0)  # parts of the footprint the plans try, widest first
NARROW_SHARE = 0.5  # part of r' the last plan keeps off obstacles (a passage narrower than 2 r')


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
    group_aware: bool = False  # the safe model's operator (module docstring)
    d: float = 1.0  # lattice distance (the arrival radius)
    footprint: bool = True  # group-aware plans keep the group's footprint off obstacles (else r')
    dt: float = 0.02
    sense_range: float = 1.3  # r: members within it of one another are in one piece (rejoin)
    advance_on: str = "pin"  # the paper's operator: "pin" (a minimal group's centre) or "centroid"
    reference_speed: float = 0.0  # m/s: p_goal along the path (0: the paper's p_goal = 0)
    drive: bool = True  # group-aware: serve the centre drive's reference (pinswarm.planning.drive)
    c1_gamma: float = 1.0  # eq 16's c1 (the centre drive encodes its force through it)
    u_max: float = 3.0  # the safety layer's input bound (the centre drive's force budget)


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
        self.arc = np.zeros(0)  # arc length of each waypoint (group-aware)
        self.progress = 0.0
        self.mark = (0, 0.0)  # (tick, progress) when progress last grew by STUCK_PROGRESS
        self.failures = 0  # consecutive plans without a route
        self.retry = config.retry_ticks
        self.block: tuple[float, float] | None = None  # the stretch a stuck group failed on
        self.rejoin = RejoinGuide(self.op_id, config)
        self.gathered_led: tuple[int, ...] = ()  # the members the goal gathering led on the last tick

    @staticmethod
    def tracked_point(info: GroupInfo, state: WorldState, on: str = "pin") -> np.ndarray:
        """The pin's position, or the group's centre (eq 13) in a minimal group, without a pin or with
        ``on = "centroid"``."""
        members = np.asarray(info.members, dtype=np.int64)
        if info.minimal or info.pin < 0 or on == "centroid":
            return state.q[members].mean(axis=0)
        return state.q[info.pin]

    def _plan(self, tick: int, start: np.ndarray, goal: tuple[float, float], radius: float = 0.0) -> Event:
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
        if cfg.group_aware:
            b, pad = cfg.bounds, cfg.inflate
            inside = (
                min(max(request.start[0], b.xmin + pad), b.xmax - pad),
                min(max(request.start[1], b.ymin + pad), b.ymax - pad),
            )
            if inside != request.start:  # a group that drifted off the map plans from its edge
                request = dataclasses.replace(request, start=inside)
            return self._plan_for_group(tick, request, radius)
        result = plan(refined(request) if cfg.refine else request)
        self._take(tick, result)
        return self._plan_event(tick, request, result, int(result.iterations))

    def _take(self, tick: int, result) -> None:
        """Adopt a plan result: the waypoints, the status, index 0."""
        self.plan_count += 1
        self.last_plan_tick = tick
        self.status = "ok" if result.status == "ok" else "no_path"
        self.waypoints = np.asarray(result.waypoints, dtype=float).reshape(-1, 2)
        self.index = 0

    def _plan_event(self, tick: int, request: PlanRequest, result, iterations: int, **extra) -> Event:
        cfg = self.config
        return Event(
            tick,
            "plan",
            {
                "operator": self.op_id,
                "group": self.gid,
                "status": result.status,
                "message": result.message,
                "start": [float(request.start[0]), float(request.start[1])],
                "goal": list(request.goal),
                "length": float(result.length),
                "iterations": iterations,
                "planner": cfg.planner,
                "seed": int(request.seed),
                **extra,
                "waypoints": self.waypoints.tolist(),
            },
        )

    def _plan_for_group(self, tick: int, request: PlanRequest, radius: float) -> Event:
        """The group-aware plan (module docstring): widest clearance first, the failed stretch blocked."""
        cfg = self.config
        footprint = min(max(radius, 0.0), MAX_FOOTPRINT) if cfg.footprint else 0.0
        wide = int(max(1, WIDE_BUDGET * cfg.max_iterations))
        blocked = None
        if self.block is not None:
            circles = (*cfg.obstacles.circles, Circle(self.block, BLOCK_RADIUS))
            blocked = dataclasses.replace(cfg.obstacles, circles=circles)
        extras = sorted({footprint * share for share in CLEARANCE_LADDER}, reverse=True)
        attempts = [
            (obstacles, cfg.inflate + extra, wide if extra > 0 else cfg.max_iterations)
            for obstacles in ([blocked] if blocked is not None else []) + [cfg.obstacles]
            for extra in extras
        ]
        # Last, a passage narrower than 2 r' (single file: the agents keep only the safety clearance).
        attempts.append((cfg.obstacles, NARROW_SHARE * cfg.inflate, cfg.max_iterations))
        result, used = None, None
        iterations = 0
        for obstacles, inflate, budget in attempts:
            req = dataclasses.replace(request, obstacles=obstacles, inflate=inflate, max_iterations=budget)
            result = plan(refined(req) if cfg.refine else req)
            iterations += int(result.iterations)
            if result.status == "ok":
                used = (inflate, obstacles is blocked)
                break
        self.block = None
        if result.status != "ok":
            tried = ", ".join(f"{inflate:.2f}" for inflate in sorted({a[1] for a in attempts}, reverse=True))
            result = dataclasses.replace(
                result, message=f"{result.message} (clearances tried: {tried} m off obstacles)"
            )
        self._take(tick, result)
        ok = result.status == "ok"
        self.arc = arc_lengths(self.waypoints)
        self.progress = 0.0
        self.mark = (tick, 0.0)
        self.failures = 0 if ok else self.failures + 1
        self.retry = (
            cfg.retry_ticks if ok else min(cfg.retry_ticks * 2 ** (self.failures - 1), MAX_RETRY_TICKS)
        )
        return self._plan_event(
            tick,
            request,
            result,
            iterations,
            clearance=float(used[0]) if used else None,
            route_blocked=bool(used[1]) if used else False,
            group_radius=float(radius),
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
        the operators off the tick's critical path in the distributed runtime (docs/model.md §2: fixed
        latencies).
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
        if self.config.group_aware:
            return self._step_group_aware(k, tick, state, info, events)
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
        advancing = self.tracked_point(info, state, self.config.advance_on)
        self.index = follower.advance(self.index, advancing)
        wp = self.waypoints[self.index]
        status = "arrived" if self.index == len(self.waypoints) - 1 else "ok"
        p_ref = path_velocity(self.waypoints, self.index, self.config.reference_speed)
        return Reference(
            tick, self.op_id, info.gid, (float(wp[0]), float(wp[1])), p_ref, self.index, status
        ), events

    def _step_group_aware(
        self, k: int, tick: int, state: WorldState, info: GroupInfo, events: list[Event]
    ) -> tuple[Reference, list[Event]]:
        """:meth:`step` for a group-aware operator (module docstring)."""
        cfg = self.config
        members = np.asarray(info.members, dtype=np.int64)
        centre = state.q[members].mean(axis=0)
        offsets = state.q[members] - centre
        radius = float(np.sqrt((offsets[:, 0] ** 2 + offsets[:, 1] ** 2).max())) if len(members) else 0.0
        new_goal = info.goal != self.goal
        replan = info.gid != self.gid or info.members != self.members or new_goal
        if new_goal:
            self.failures, self.retry = 0, cfg.retry_ticks
        if info.gid != self.gid:
            self.rejoin.reset()
            self.gathered_led = ()
        if self.status == "no_path" and k - self.last_plan_tick >= self.retry:
            replan = True
        self.gid, self.members, self.goal = info.gid, info.members, info.goal
        if self.claimed_by is not None:
            if self.external is None:
                return Reference(tick, self.op_id, info.gid, tuple(centre), (0.0, 0.0), -1, "idle"), events
            return Reference(tick, self.op_id, info.gid, self.external, (0.0, 0.0), -1, "external"), events
        lookahead = max(cfg.spacing, radius / 2)
        if not replan and self.status == "ok" and len(self.waypoints):
            self.progress = project_progress(self.waypoints, self.arc, centre, self.progress, lookahead)
            if self.progress - self.mark[1] >= STUCK_PROGRESS:
                self.mark = (k, self.progress)
            final = self.index >= len(self.waypoints) - 1
            if not final and (k - self.mark[0]) * cfg.dt >= STUCK_SECONDS:
                wp = self.waypoints[self.index]
                self.block = (float(wp[0]), float(wp[1]))
                events.append(
                    Event(
                        tick,
                        "stuck",
                        {
                            "operator": self.op_id,
                            "group": info.gid,
                            "progress": float(self.progress),
                            "path_length": float(self.arc[-1]),
                            "seconds": STUCK_SECONDS,
                            "blocked": list(self.block),
                            "reason": f"progress grew by less than {STUCK_PROGRESS} m in {STUCK_SECONDS} s",
                        },
                    )
                )
                replan = True
        if replan:
            event = self._plan(tick, centre, info.goal, radius)
            events.append(event)
            if self.status == "no_path" and self.failures == 1:
                events.append(
                    Event(
                        tick,
                        "no_route",
                        {
                            "operator": self.op_id,
                            "group": info.gid,
                            "goal": list(info.goal),
                            "message": event.data.get("message"),
                            "retry_backoff": "the wait between attempts doubles up to "
                            f"{MAX_RETRY_TICKS} ticks",
                        },
                    )
                )
        rejoin = self.rejoin.step(k, tick, state, info, events)
        if self.status != "ok" or len(self.waypoints) == 0:
            return Reference(
                tick, self.op_id, info.gid, tuple(map(float, centre)), (0.0, 0.0), -1, self.status, rejoin
            ), events
        self.index = max(self.index, lookahead_index(self.arc, self.progress, lookahead))
        wp = self.waypoints[self.index]
        final = self.index == len(self.waypoints) - 1
        status = "arrived" if final else "ok"
        if cfg.drive and not info.minimal and info.pin >= 0:
            v_centre = state.p[members].mean(axis=0)
            q_ref, p_ref = self._drive(state, info, members, centre, v_centre, radius, wp, final)
            if final:
                rejoin = rejoin + self._gather(
                    tick, state, info, members, centre, v_centre, wp, rejoin, events
                )
            return Reference(tick, self.op_id, info.gid, q_ref, p_ref, self.index, status, rejoin), events
        near_goal = np.hypot(*(centre - wp)) <= arrival_radius(len(members), cfg.d)
        if final and near_goal and not info.minimal and info.pin >= 0:
            # At the goal the group's centre, not its pin, should come to rest on it (only once the
            # centre is within the arrival radius: a pin that leads a moving group must not drag the
            # reference along).
            wp = wp + (state.q[info.pin] - centre)
        return Reference(
            tick, self.op_id, info.gid, (float(wp[0]), float(wp[1])), (0.0, 0.0), self.index, status, rejoin
        ), events

    def _drive(self, state: WorldState, info: GroupInfo, members, centre, v_centre, radius, target, final):
        """The centre drive's reference for the pin (:mod:`pinswarm.planning.drive`)."""
        cfg = self.config
        n = len(members)
        a = drive.group_deceleration(n, cfg.u_max)
        v_limit = drive.speed_limit(self.waypoints, self.arc, self.progress, a, max(radius, cfg.d))
        v_des = drive.desired_velocity(centre, target, v_limit, a, final)
        force = drive.drive_force(n, v_centre, v_des, drive.F_SHARE * cfg.u_max)
        return drive.pin_reference(force, cfg.c1_gamma, state.q[info.pin], state.p[info.pin])

    def _gather(self, tick, state, info, members, centre, v_centre, goal, rejoin, events) -> tuple:
        """Members the gathering leads onto the goal (:func:`pinswarm.planning.drive.gather`), minus those
        already led back to the group; events ``gather`` when it starts and ``gathered`` when it ends."""
        led = {a for a, _, _ in rejoin}
        radius = arrival_radius(len(members), self.config.d)
        entries = tuple(
            e
            for e in drive.gather(
                state.q, members, info.pin, goal, centre, v_centre, radius, self.gathered_led
            )
            if e[0] not in led
        )
        was_gathering = bool(self.gathered_led)
        self.gathered_led = tuple(a for a, _, _ in entries)
        if bool(entries) != was_gathering:
            data = {"operator": self.op_id, "group": info.gid}
            if entries:
                data |= {
                    "members": [a for a, _, _ in entries],
                    "reason": "at rest on the goal, members outside",
                }
            events.append(Event(tick, "gather" if entries else "gathered", data))
        return entries
