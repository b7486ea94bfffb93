"""The same planning problem solved by OMPL (``ompl`` 2.0.x nanobind wheel): RRT, RRTConnect, RRT*.

Set-up: ``RealVectorStateSpace(2)`` with the map bounds; state validity = a Python callable over
:meth:`.collision.CollisionChecker.point_valid`; motion validity = a Python subclass of
``ompl.base.MotionValidator`` doing the *exact* segment test (no sampled edge checks, so no clipped
circles). Goals: for RRT a ``GoalSampleableRegion`` whose distance is 0 once the straight segment to
the goal is free (Algorithm 1's stop rule, same as :func:`.rrt.rrt`); for RRTConnect and RRT* the exact
``GoalState``. ``step`` is the planners' range, ``goal_bias`` their goal bias. Every returned path is
re-verified with the exact checker and ends exactly at the goal.

Determinism findings (``ompl`` 2.0.1 wheel, measured on this machine)
--------------------------------------------------------------------
* Termination: ``SimpleSetup.solve(time)`` stops on wall-clock time, hence is load dependent. But
  ``PlannerTerminationCondition`` accepts a Python callable (evaluated synchronously, once per planner
  iteration when built without a period), so an iteration-count condition works; it is used here
  (``max_iterations`` evaluations; for RRT* also ``refine_iterations`` after the first solution, read
  from ``RRTstar.bestCost()`` becoming finite: ``ProblemDefinition.hasExactSolution()`` stays False
  until RRT* returns, so it cannot be used). ``exactSolnPlannerTerminationCondition`` also
  exists, but RRT/RRTConnect already return at their first exact solution, so it adds nothing.
* Seeding: ``ompl.util.RNG.setSeed(s)`` reseeds the *process-global* seed generator from which every
  new ``RNG`` instance (planner, samplers, nearest-neighbour structure) draws its seed. After the first
  planning call OMPL logs "Random number generation already started. Changing seed now will not lead
  to deterministic sampling", yet the generator *is* reseeded: calling ``setSeed`` and then building a
  fresh space/setup/planner gives the same path bit for bit, in-process after other plans, in fresh
  processes, and under CPU load (checked for all three planners). The seed is process-global, so calls
  are serialised by a lock here, and any *other* OMPL use in the same process concurrently with a plan
  would break it. The seed must be in [1, 2**32): ours is mapped by ``1 + seed % (2**32 - 1)``.
* Cross-machine: ``libompl.so`` links the system ``libm``/``libstdc++``; RRT* computes its rewiring
  radius with ``log``/``pow`` from the system ``libm``, so bit-identical RRT* across machines with
  different C libraries is not guaranteed; RRT/RRTConnect use only ``+ - * / sqrt`` and the mt19937
  stream and should match, but this was not verified on a second machine.

Conclusion: OMPL *can* be made deterministic (iteration-count PTC + ``setSeed`` before building each
fresh problem + a lock), but only with process-global state and weaker cross-machine guarantees than
the numpy planners of :mod:`.rrt`, which carry their seed in a local ``Generator``. Hence OMPL is not
the default backend (see :mod:`.planner` for the measured figures).
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import ompl.base as ob
import ompl.geometric as og
import ompl.util as ou

from .collision import CollisionChecker
from .rrt import SearchResult, _finish

__all__ = ["OMPL_PLANNERS", "ompl_seed", "solve_ompl"]

OMPL_PLANNERS = {"rrt": "RRT", "rrtconnect": "RRTConnect", "rrtstar": "RRTstar"}
_LOCK = threading.Lock()
_GOAL_THRESHOLD = 1e-9
_CHECK_CLOCK_EVERY = 64


def ompl_seed(seed: int) -> int:
    """Map a non-negative seed to OMPL's valid range [1, 2**32 - 1]."""
    return 1 + int(seed) % 0xFFFFFFFF


class _ExactMotionValidator(ob.MotionValidator):
    """Exact straight-segment check through :class:`CollisionChecker`."""

    def __init__(self, si, checker: CollisionChecker):
        super().__init__(si)
        self._checker = checker

    def checkMotion(self, s1, s2):
        return self._checker.segment_valid((s1[0], s1[1]), (s2[0], s2[1]))


class _StraightLineGoal(ob.GoalSampleableRegion):
    """Satisfied by any state whose straight segment to the goal is free (within ``connect_radius``)."""

    def __init__(self, si, goal, checker: CollisionChecker, connect_radius: float):
        super().__init__(si)
        self.setThreshold(_GOAL_THRESHOLD)
        self._gx, self._gy = goal
        self._checker = checker
        self._r = connect_radius

    def distanceGoal(self, state):
        x, y = state[0], state[1]
        d = math.sqrt((x - self._gx) * (x - self._gx) + (y - self._gy) * (y - self._gy))
        if d <= self._r and self._checker.segment_valid((x, y), (self._gx, self._gy)):
            return 0.0
        return d

    def sampleGoal(self, state):
        state[0] = self._gx
        state[1] = self._gy

    def maxSampleCount(self):
        return 1


def solve_ompl(
    planner: str,
    start,
    goal,
    checker: CollisionChecker,
    *,
    seed: int,
    step: float = 0.5,
    goal_bias: float = 0.05,
    max_iterations: int = 20000,
    refine_iterations: int = 1000,
    connect_radius: float = math.inf,
    time_limit: float | None = None,
) -> SearchResult:
    """Solve with OMPL ``planner`` in {"rrt", "rrtconnect", "rrtstar"}; same contract as :mod:`.rrt`.

    ``iterations`` counts termination-condition evaluations that returned False (≈ planner
    iterations). ``time_limit`` is only a safety net: when hit the result is ``"timeout"`` with no path.
    """
    if planner not in OMPL_PLANNERS:
        raise ValueError(f"unknown planner {planner!r}; expected one of {sorted(OMPL_PLANNERS)}")
    start = (float(start[0]), float(start[1]))
    goal = (float(goal[0]), float(goal[1]))
    if checker.segment_valid(start, goal):
        return SearchResult(_finish(np.array([start]), goal), 0, 1, "found")
    with _LOCK:
        prev_level = ou.getLogLevel()
        ou.setLogLevel(ou.LOG_NONE)
        try:
            return _solve_locked(
                planner,
                start,
                goal,
                checker,
                seed=seed,
                step=step,
                goal_bias=goal_bias,
                max_iterations=max_iterations,
                refine_iterations=refine_iterations,
                connect_radius=connect_radius,
                time_limit=time_limit,
            )
        finally:
            ou.setLogLevel(prev_level)


def _solve_locked(
    planner: str,
    start: tuple[float, float],
    goal: tuple[float, float],
    checker: CollisionChecker,
    *,
    seed: int,
    step: float,
    goal_bias: float,
    max_iterations: int,
    refine_iterations: int,
    connect_radius: float,
    time_limit: float | None,
) -> SearchResult:
    """Body of :func:`solve_ompl`, run under the process-wide lock with OMPL logging silenced."""
    ou.RNG.setSeed(ompl_seed(seed))
    b = checker.bounds
    space = ob.RealVectorStateSpace(2)
    rb = ob.RealVectorBounds(2)
    rb.setLow(0, b.xmin)
    rb.setHigh(0, b.xmax)
    rb.setLow(1, b.ymin)
    rb.setHigh(1, b.ymax)
    space.setBounds(rb)
    ss = og.SimpleSetup(space)
    ss.setStateValidityChecker(lambda s: checker.point_valid((s[0], s[1])))
    si = ss.getSpaceInformation()
    mv = _ExactMotionValidator(si, checker)
    si.setMotionValidator(mv)
    s0 = space.allocState()
    s0[0], s0[1] = start
    ss.setStartState(s0)
    if planner == "rrt":
        goal_obj = _StraightLineGoal(si, goal, checker, connect_radius)
        ss.setGoal(goal_obj)
    else:
        g0 = space.allocState()
        g0[0], g0[1] = goal
        ss.setGoalState(g0, _GOAL_THRESHOLD)
    algo = getattr(og, OMPL_PLANNERS[planner])(si)
    algo.setRange(step)
    if planner != "rrtconnect":
        algo.setGoalBias(goal_bias)
    ss.setPlanner(algo)

    deadline = None if time_limit is None else time.monotonic() + float(time_limit)
    state = {"n": 0, "found_at": -1, "timeout": False}

    def should_stop() -> bool:
        n = state["n"]
        if n >= max_iterations:
            return True
        if deadline is not None and n % _CHECK_CLOCK_EVERY == 0 and time.monotonic() > deadline:
            state["timeout"] = True
            return True
        if planner == "rrtstar" and math.isfinite(algo.bestCost().value()):
            if state["found_at"] < 0:
                state["found_at"] = n
            elif n - state["found_at"] >= refine_iterations:
                return True
        state["n"] = n + 1
        return False

    ss.solve(ob.PlannerTerminationCondition(should_stop))
    n = state["n"]
    data = ob.PlannerData(si)
    ss.getPlannerData(data)
    size = int(data.numVertices())
    if state["timeout"]:
        return SearchResult(None, n, size, "timeout")
    if not ss.haveExactSolutionPath():
        return SearchResult(None, n, size, "exhausted")
    states = ss.getSolutionPath().getStates()
    pts = np.array([(s[0], s[1]) for s in states], dtype=float).reshape(-1, 2)
    pts[0] = start
    last = pts[-1]
    ex, ey = last[0] - goal[0], last[1] - goal[1]
    if ex * ex + ey * ey <= _GOAL_THRESHOLD * _GOAL_THRESHOLD:
        pts[-1] = goal  # GoalState reached within threshold: end exactly at the goal
    path = _finish(pts, goal)
    if path.shape[0] >= 2 and not checker.segments_valid(path[:-1], path[1:]).all():
        return SearchResult(None, n, size, "rejected")
    return SearchResult(path, n, size, "found")
