"""Public entry point of the planning module: :class:`PlanRequest` -> :func:`plan` -> :class:`PlanResult`.

Pipeline: validate the goal (``goal_invalid`` if it lies in an inflated obstacle or out of bounds) ->
recover an invalid start (below) -> tree search (``planner`` on ``backend``) -> deterministic
post-processing -> resampling into waypoints at most ``spacing`` apart, the last being exactly the goal
(:func:`.path.resample`).

Two settings (``PlanRequest.refine`` / ``tighten``):

* plain (the default, what the operators use unless a scenario sets ``control.planner_refine``):
  Algorithm 1's first solution and the greedy vertex shortcut (:func:`.path.shortcut`);
* refined (:func:`refined`, ``refine = REFINE``, ``tighten = True``): the numpy ``"rrt"`` adds the
  informed refinement of :mod:`.refine`, and the post-processing is :func:`.path.tighten` (shortcuts
  between points on the segments, the same for every backend).

Start recovery. A pin inside the r' band of an obstacle is normal during avoidance, so an invalid start
does not fail the plan: :func:`.recovery.recover_start` finds the nearest valid point within
``RECOVERY_RADIUS`` (2 m, 5 cm grid, straight-line reachable without crossing a physical obstacle),
the search runs from there and the real start is prepended to the path (``status="ok"``, the message
says so; that first segment is the only one that is not collision-free, by construction). Only when no
such point exists is the status ``"start_invalid"``.

Determinism. Everything is bounded by ``max_iterations`` (no wall clock); the numpy planners draw from
``PCG64(seed)`` and use elementwise IEEE arithmetic, so the same request gives the same result bit for
bit in any process on any machine. That is why the DEFAULT backend is ``"numpy"``.

Backend choice (determinism first, then speed). Measured with :mod:`.benchmark` (``pinswarm bench
--only planning``: 20 x 20 m, 8 circles of radius 0.8-1.8 m, r' = 0.78, start (1, 1), goal (19, 19),
straight line blocked; 5 maps x 10 seeds = 50 runs each; median time of the whole :func:`plan` call,
median and mean length of the final path; OMPL's raw path goes through the same post-processing as
ours in each setting; this machine, 2 cores, quiet)::

    backend  planner     setting   median ms  median len m  mean len m
    numpy    rrt         plain          0.94         27.01       27.18
    numpy    rrt         refined        3.85         26.07       26.26
    numpy    rrtconnect  plain          3.80         26.95       27.28
    numpy    rrtstar     plain         57.04         26.34       26.46
    ompl     rrt         plain          0.60         27.26       27.34
    ompl     rrtconnect  plain          0.95         27.00       26.98
    ompl     rrtconnect  refined        3.24         26.07       26.30
    ompl     rrtstar     plain         35.65         26.75       27.04

(RRT* runs ``refine_iterations = 1000`` iterations past its first solution on both backends; OMPL's
C++ loop calls our Python validity and motion checkers.) Refined numpy RRT against OMPL's RRT-Connect
with the same tightening: 1.19x the median time at the same median length (ratio 1.000006: both end
on the shortest route of the median map, 0.16 mm apart) and a 0.13 % shorter mean (the refinement
finds the shortest route around circle clusters far more often: over seeds 10-59, 5 of 250 runs more
than 0.5 % above the best route found, against 80 for OMPL's RRT-Connect). Plain against plain: the
same time at 1.0005x the median length. The tightening costs ~2 ms of each refined plan. The whole
no-path case (walled-off goal, 20000 iterations) takes about 2 s.

Why plain is the operators' default. Tightened paths are locally shortest, so where they wrap an
obstacle they run at exactly r' from it for a while, where a greedy vertex shortcut touches r' at
isolated points. A pin on such a path leads a 10-agent group along the obstacle: in
``paper-navigation`` (default seed) agents beside the pin then dip up to ~7 cm into the big circle and
the split comes later (between 48 and 60 s). Scenarios opt in with ``control.planner_refine = true``.

OMPL is deterministic only through process-global seeding and a lock, with weaker cross-machine
guarantees (see :mod:`.ompl_backend`), so determinism decides for ``"numpy"`` before speed is
considered; ``backend="ompl"`` remains available.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pinswarm.geometry import Bounds, ObstacleSet
from pinswarm.registry import Registry

from .collision import CollisionChecker
from .path import path_length, resample, shortcut, tighten
from .recovery import RECOVERY_RADIUS, RECOVERY_RESOLUTION, recover_start
from .rrt import SearchResult, rrt, rrt_connect, rrt_star

__all__ = [
    "BACKENDS",
    "DEFAULT_BACKEND",
    "PLANNERS",
    "REFINE",
    "Planner",
    "STATUSES",
    "PlanRequest",
    "PlanResult",
    "plan",
    "refined",
]


@dataclass(frozen=True)
class Planner:
    """One tree search, registered in :data:`PLANNERS`.

    ``search(start, goal, checker, *, seed, step, goal_bias, max_iterations, refine)`` returns a
    :class:`.rrt.SearchResult`; it must be deterministic in ``seed`` and bounded by ``max_iterations``.
    ``refine`` is the informed-refinement effort (planners without one ignore it).
    """

    name: str
    search: Callable[..., SearchResult]
    description: str = ""


PLANNERS: Registry[Planner] = Registry("planner", "planner")
PLANNERS.register(Planner("rrt", rrt, "Algorithm 1, the paper's (with optional informed refinement)"))
PLANNERS.register(
    Planner("rrtconnect", lambda *a, refine=0.0, **k: rrt_connect(*a, **k), "bidirectional RRT-Connect")
)
PLANNERS.register(Planner("rrtstar", lambda *a, refine=0.0, **k: rrt_star(*a, **k), "RRT* (rewiring)"))
BACKENDS = ("numpy", "ompl")
DEFAULT_BACKEND = "numpy"
STATUSES = ("ok", "no_path", "start_invalid", "goal_invalid")
REFINE = 4.0
"""Default ``PlanRequest.refine``: boundary-sample pairs per Algorithm 1 sample (see :mod:`.refine`)."""


def _point(name: str, value) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a pair of numbers, got {value!r}") from exc
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return x, y


@dataclass(frozen=True)
class PlanRequest:
    """One planning problem. Malformed values raise ``ValueError``; infeasible problems do not.

    ``inflate`` is r' (the safe distance to obstacles, Table 1); ``step`` is Δq; ``max_iterations``
    bounds the samples drawn; ``spacing`` is the waypoint spacing; ``backend`` is ``"numpy"`` (own
    planners, default) or ``"ompl"``; ``refine`` (>= 0) is the numpy RRT's informed refinement effort
    (:func:`.rrt.rrt`; ``0``, the default = Algorithm 1's first solution; ignored by the other planners
    and by OMPL); ``tighten`` selects :func:`.path.tighten` or (default) only the greedy vertex
    shortcut (:func:`.path.shortcut`) as post-processing. :func:`refined` gives the refined setting.
    ``start``/``goal`` are normalised to ``(float, float)``.
    """

    start: tuple[float, float]
    goal: tuple[float, float]
    obstacles: ObstacleSet
    bounds: Bounds
    inflate: float = 0.78
    planner: str = "rrt"
    seed: int = 0
    max_iterations: int = 20000
    step: float = 0.5
    goal_bias: float = 0.05
    spacing: float = 1.0
    backend: str = DEFAULT_BACKEND
    refine: float = 0.0
    tighten: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _point("start", self.start))
        object.__setattr__(self, "goal", _point("goal", self.goal))
        if not isinstance(self.obstacles, ObstacleSet):
            raise ValueError(f"obstacles must be an ObstacleSet, got {type(self.obstacles).__name__}")
        if not isinstance(self.bounds, Bounds):
            raise ValueError(f"bounds must be a Bounds, got {type(self.bounds).__name__}")
        b = self.bounds
        if not (b.xmin < b.xmax and b.ymin < b.ymax):
            raise ValueError(f"bounds must have xmin < xmax and ymin < ymax, got {b!r}")
        if not (math.isfinite(self.inflate) and self.inflate >= 0.0):
            raise ValueError(f"inflate must be finite and >= 0, got {self.inflate!r}")
        if self.planner not in PLANNERS:
            raise ValueError(f"planner must be one of {PLANNERS.names()}, got {self.planner!r}")
        if self.backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, got {self.backend!r}")
        for name in ("seed", "max_iterations"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
                raise ValueError(f"{name} must be a non-negative int, got {value!r}")
            object.__setattr__(self, name, int(value))
        for name in ("step", "spacing"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
        if not 0.0 <= self.goal_bias <= 1.0:
            raise ValueError(f"goal_bias must lie in [0, 1], got {self.goal_bias!r}")
        if not (math.isfinite(self.refine) and self.refine >= 0.0):
            raise ValueError(f"refine must be finite and >= 0, got {self.refine!r}")
        if not isinstance(self.tighten, bool | np.bool_):
            raise ValueError(f"tighten must be a bool, got {self.tighten!r}")
        object.__setattr__(self, "tighten", bool(self.tighten))


@dataclass(frozen=True, eq=False)
class PlanResult:
    """Outcome of :func:`plan`.

    ``status`` in ``STATUSES``. When ``"ok"``: ``waypoints`` (K, 2) start at the request's start and
    end exactly at its goal, consecutive ones at most ``spacing`` apart; ``raw_path`` (L, 2) is the
    search path before post-processing (for the refined numpy RRT: the refinement's path; with the
    real start prepended after a start recovery); ``length`` is the length of the waypoint polyline.
    Otherwise both arrays are empty (0, 2) and ``length`` is 0.
    ``iterations`` is the number of samples drawn; ``message`` explains the outcome. Arrays are
    read-only.
    """

    status: str
    waypoints: np.ndarray
    raw_path: np.ndarray
    length: float
    iterations: int
    message: str

    def __post_init__(self) -> None:
        for name in ("waypoints", "raw_path"):
            arr = np.array(getattr(self, name), dtype=float).reshape(-1, 2)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def _failure(status: str, iterations: int, message: str) -> PlanResult:
    return PlanResult(status, np.zeros((0, 2)), np.zeros((0, 2)), 0.0, iterations, message)


def _search(request: PlanRequest, start, checker: CollisionChecker) -> SearchResult:
    kwargs = {
        "seed": request.seed,
        "step": request.step,
        "goal_bias": request.goal_bias,
        "max_iterations": request.max_iterations,
    }
    if request.backend == "ompl":
        from .ompl_backend import solve_ompl

        return solve_ompl(request.planner, start, request.goal, checker, **kwargs)
    return PLANNERS.get(request.planner).search(start, request.goal, checker, refine=request.refine, **kwargs)


def refined(request: PlanRequest) -> PlanRequest:
    """The same request with the refined setting: ``refine = REFINE`` and ``tighten = True``."""
    return dataclasses.replace(request, refine=REFINE, tighten=True)


def plan(request: PlanRequest) -> PlanResult:
    """Plan a collision-free path for ``request`` (see the module docstring). Never raises for an
    infeasible problem: the status and message say what happened."""
    checker = CollisionChecker(request.obstacles, request.bounds, request.inflate)
    goal = request.goal
    if not checker.point_valid(goal):
        where = "outside the bounds" if not request.bounds.contains(*goal) else "inside an inflated obstacle"
        return _failure("goal_invalid", 0, f"goal {goal} is {where} (inflate={request.inflate})")
    start = request.start
    notes = []
    recovered = False
    if not checker.point_valid(start):
        found = recover_start(start, checker, radius=RECOVERY_RADIUS, resolution=RECOVERY_RESOLUTION)
        if found is None:
            return _failure(
                "start_invalid",
                0,
                f"start {start} is within inflate={request.inflate} of an obstacle or out of bounds, and "
                f"no reachable valid point lies within {RECOVERY_RADIUS} m",
            )
        recovered = True
        notes.append(f"start {start} was invalid; planned from the nearest valid point {found}")
        start = found
    result = _search(request, start, checker)
    label = f"{request.backend}/{request.planner}"
    if result.path is None:
        why = {
            "exhausted": f"no path found within max_iterations={request.max_iterations}",
            "timeout": "wall-clock safety net hit (no path reported, to stay deterministic)",
            "rejected": "the backend's path failed the exact collision re-check",
        }.get(result.status, result.status)
        return _failure("no_path", result.iterations, f"{label}: {why}")
    simplified = tighten(result.path, checker) if request.tighten else shortcut(result.path, checker)
    raw = result.path
    if recovered:
        head = np.array([request.start])
        raw = np.vstack([head, raw])
        simplified = np.vstack([head, simplified])
    waypoints = resample(simplified, request.spacing)
    length = path_length(waypoints)
    notes.insert(0, f"{label}: path found after {result.iterations} iterations")
    return PlanResult("ok", waypoints, raw, length, result.iterations, "; ".join(notes))
