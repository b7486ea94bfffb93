"""Path planning for the swarm's operators (paper §3.1, Algorithm 1) and waypoint following.

Entry point: :func:`plan` (``PlanRequest`` -> ``PlanResult``). Exact collision checking lives in
:mod:`.collision`; our deterministic numpy planners (RRT, RRT-Connect, RRT*) in :mod:`.rrt`, the RRT's
informed refinement in :mod:`.refine`; the OMPL equivalents in :mod:`.ompl_backend` (imported lazily:
``solve_ompl`` is resolved on first access); shortcutting/tightening/resampling in :mod:`.path`; start
recovery in :mod:`.recovery`; the waypoint follower in :mod:`.follower`; the backend benchmark in
:mod:`.benchmark`.
"""

from .collision import CollisionChecker, points_valid, segments_valid
from .follower import DEFAULT_ACCEPTANCE_RADIUS, WaypointFollower, path_velocity
from .path import path_length, resample, shortcut, shortcut_indices, tighten
from .planner import (
    BACKENDS,
    DEFAULT_BACKEND,
    PLANNERS,
    REFINE,
    STATUSES,
    PlanRequest,
    PlanResult,
    plan,
    refined,
)
from .recovery import RECOVERY_RADIUS, RECOVERY_RESOLUTION, recover_start
from .rrt import SearchResult, rrt, rrt_connect, rrt_star

__all__ = [
    "BACKENDS",
    "DEFAULT_ACCEPTANCE_RADIUS",
    "DEFAULT_BACKEND",
    "PLANNERS",
    "RECOVERY_RADIUS",
    "RECOVERY_RESOLUTION",
    "REFINE",
    "STATUSES",
    "CollisionChecker",
    "PlanRequest",
    "PlanResult",
    "SearchResult",
    "WaypointFollower",
    "path_length",
    "path_velocity",
    "plan",
    "refined",
    "points_valid",
    "recover_start",
    "resample",
    "rrt",
    "rrt_connect",
    "rrt_star",
    "segments_valid",
    "shortcut",
    "shortcut_indices",
    "solve_ompl",
    "tighten",
]


def __getattr__(name: str):
    if name == "solve_ompl":
        from .ompl_backend import solve_ompl

        return solve_ompl
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
