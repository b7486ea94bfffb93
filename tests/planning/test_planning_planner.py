"""plan(): determinism, exact collision-freedom, endpoints, spacing, failure statuses, recovery."""

import subprocess
import sys
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from planning_helpers import (
    BOUNDS,
    INFLATE,
    assert_polyline_clear,
    digest,
    eight_circles,
    mixed_map,
    walled_off_goal,
)

from pinswarm.geometry import Circle, ObstacleSet, Wall
from pinswarm.planning import (
    DEFAULT_BACKEND,
    PLANNERS,
    CollisionChecker,
    PlanRequest,
    plan,
    rrt,
)

START, GOAL = (1.0, 1.0), (19.0, 19.0)


def _request(obs=None, planner="rrt", seed=0, **kw):
    obs = eight_circles() if obs is None else obs
    return PlanRequest(
        kw.pop("start", START), kw.pop("goal", GOAL), obs, BOUNDS, INFLATE, planner, seed, **kw
    )


def _check_ok(req, res, skip_prefix=0):
    assert res.status == "ok", res.message
    chk = CollisionChecker(req.obstacles, req.bounds, req.inflate)
    for path in (res.waypoints, res.raw_path):
        assert tuple(path[0]) == req.start
        assert tuple(path[-1]) == req.goal  # exactly the goal, bit for bit
        assert_polyline_clear(path[skip_prefix:], req.obstacles, req.bounds, req.inflate, chk)
    gaps = np.linalg.norm(np.diff(res.waypoints, axis=0), axis=1)
    assert np.all(gaps <= req.spacing + 1e-9)
    assert res.length == pytest.approx(float(gaps.sum()))
    assert res.waypoints.shape[1] == 2 and not res.waypoints.flags.writeable


def test_default_backend_is_numpy_rrt():
    req = _request()
    assert DEFAULT_BACKEND == "numpy" and req.backend == "numpy" and req.planner == "rrt"


@pytest.mark.parametrize("planner", PLANNERS)
@pytest.mark.parametrize("obs", [eight_circles(), mixed_map()], ids=["circles", "mixed"])
def test_paths_are_exactly_collision_free(planner, obs):
    req = _request(obs, planner, seed=3)
    _check_ok(req, plan(req))


@pytest.mark.parametrize("planner", PLANNERS)
def test_same_seed_same_path_different_seed_may_differ(planner):
    obs = mixed_map()
    a = plan(_request(obs, planner, seed=11))
    b = plan(_request(obs, planner, seed=11))
    assert a.status == b.status == "ok"
    assert digest(a.waypoints, a.raw_path) == digest(b.waypoints, b.raw_path)
    assert a.iterations == b.iterations and a.length == b.length
    others = {digest(plan(_request(obs, planner, seed=s)).raw_path) for s in (12, 13, 14)}
    assert len(others | {digest(a.raw_path)}) > 1


_SUBPROCESS = """
import sys
sys.path.insert(0, {helpers!r})
from planning_helpers import BOUNDS, INFLATE, digest, mixed_map
from pinswarm.planning import PlanRequest, plan
for backend, planner in [("numpy", "rrt"), ("numpy", "rrtconnect"), ("ompl", "rrt")]:
    r = plan(PlanRequest((1.0, 1.0), (19.0, 19.0), mixed_map(), BOUNDS, INFLATE, planner, 7, backend=backend))
    print(digest(r.waypoints, r.raw_path))
"""


def test_same_plan_in_another_process():
    """The distributed run computes the same plan in two processes: the digests must match."""
    here = str(__import__("pathlib").Path(__file__).parent)
    # Warm this process up with other plans first (OMPL's seeding is process-global).
    plan(_request(mixed_map(), "rrt", seed=99, backend="ompl"))
    expected = [
        digest(*(lambda r: (r.waypoints, r.raw_path))(plan(_request(mixed_map(), p, seed=7, backend=b))))
        for b, p in [("numpy", "rrt"), ("numpy", "rrtconnect"), ("ompl", "rrt")]
    ]
    out = subprocess.run(
        [sys.executable, "-c", _SUBPROCESS.format(helpers=here)], capture_output=True, text=True, check=True
    )
    assert out.stdout.split() == expected


def test_rrt_edges_respect_step():
    """Algorithm 1: tree edges are at most Δq; only the final straight connection to the goal is longer."""
    chk = CollisionChecker(mixed_map(), BOUNDS, INFLATE)
    res = rrt(START, GOAL, chk, seed=5, step=0.5)
    assert res.status == "found"
    edges = np.linalg.norm(np.diff(res.path, axis=0), axis=1)
    assert np.all(edges[:-1] <= 0.5 + 1e-12)


@pytest.mark.parametrize("spacing", [0.3, 1.0, 2.5])
def test_spacing(spacing):
    req = _request(mixed_map(), seed=2, spacing=spacing)
    _check_ok(req, plan(req))


@pytest.mark.parametrize("backend", ["numpy", "ompl"])
@pytest.mark.parametrize("planner", PLANNERS)
def test_no_path_walled_off_goal(planner, backend):
    obs, goal = walled_off_goal()
    req = _request(obs, planner, seed=1, goal=goal, max_iterations=1500, backend=backend)
    t0 = time.process_time()  # CPU time: the work done, whatever else the machine is running
    res = plan(req)
    assert time.process_time() - t0 < 5.0
    assert res.status == "no_path", res.message
    assert res.waypoints.shape == (0, 2) and res.raw_path.shape == (0, 2)
    assert res.iterations == 1500 and res.length == 0.0
    assert "max_iterations" in res.message


@pytest.mark.parametrize(
    "goal, obs",
    [
        ((5.0, 6.0), eight_circles()),  # inside the inflated (not the physical) circle
        ((5.0, 5.0), eight_circles()),  # inside the circle itself
        ((7.0, 10.5), mixed_map()),  # 0.5 m from a wall
        ((25.0, 5.0), eight_circles()),  # out of bounds
    ],
)
def test_goal_invalid(goal, obs):
    res = plan(_request(obs, goal=goal))
    assert res.status == "goal_invalid"
    assert res.waypoints.shape == (0, 2) and "goal" in res.message


@pytest.mark.parametrize("backend", ["numpy", "ompl"])
def test_start_inside_inflation_recovers(backend):
    obs = eight_circles()
    start = (5.0, 7.0)  # 2.0 m from the centre of a 1.5 m circle: inside r' = 0.78
    req = _request(obs, start=start, seed=4, backend=backend)
    chk = CollisionChecker(obs, BOUNDS, INFLATE)
    assert not chk.point_valid(start)
    res = plan(req)
    _check_ok(req, res, skip_prefix=1)  # the segment out of the inflation band is the only exception
    assert chk.point_valid(res.waypoints[1]) and chk.point_valid(res.raw_path[1])
    assert np.linalg.norm(res.raw_path[1] - np.array(start)) <= 0.35  # nearest valid point ~0.28 m away
    assert "invalid" in res.message and "nearest valid point" in res.message


def test_recovery_does_not_cross_a_wall():
    obs = ObstacleSet(walls=(Wall((0.0, 10.0), (20.0, 10.0)),))
    res = plan(_request(obs, start=(10.0, 10.3), goal=(10.0, 18.0)))
    assert res.status == "ok"
    assert res.raw_path[1, 1] > 10.0  # recovered on the start's side of the wall (y >= 10.78)
    res = plan(_request(obs, start=(10.0, 9.7), goal=(10.0, 18.0), max_iterations=300))
    assert res.status == "no_path"  # recovered below the wall; the goal is unreachable above it


def test_start_too_deep_is_start_invalid():
    obs = ObstacleSet(circles=(Circle((10.0, 10.0), 3.0),))
    res = plan(_request(obs, start=(10.0, 10.0)))
    assert res.status == "start_invalid" and res.waypoints.shape == (0, 2)
    assert "start" in res.message


def test_start_equals_goal_and_straight_line():
    obs = eight_circles()
    res = plan(_request(obs, start=(1.0, 1.0), goal=(1.0, 1.0)))
    assert res.status == "ok" and res.waypoints.tolist() == [[1.0, 1.0]] and res.length == 0.0
    res = plan(_request(obs, start=(1.0, 1.0), goal=(1.0, 4.5)))
    assert res.status == "ok" and res.iterations == 0
    assert res.waypoints.shape == (5, 2) and res.length == pytest.approx(3.5)


@pytest.mark.parametrize(
    "kw",
    [
        {"planner": "prm"},
        {"backend": "ros"},
        {"step": 0.0},
        {"spacing": -1.0},
        {"goal_bias": 1.5},
        {"seed": -1},
        {"max_iterations": -5},
        {"start": (1.0, float("nan"))},
    ],
)
def test_request_validation(kw):
    with pytest.raises(ValueError):
        _request(**kw)


@settings(max_examples=12)
@given(
    seed=st.integers(0, 2**31),
    circles=st.lists(
        st.tuples(st.floats(3.0, 17.0), st.floats(3.0, 17.0), st.floats(0.3, 1.5)), min_size=0, max_size=8
    ),
    planner=st.sampled_from(PLANNERS),
)
def test_random_maps_properties(seed, circles, planner):
    obs = ObstacleSet(circles=tuple(Circle((x, y), r) for x, y, r in circles))
    req = _request(obs, planner, seed=seed, max_iterations=3000)
    res = plan(req)
    assert res.status in ("ok", "no_path")
    if res.status == "ok":
        _check_ok(req, res)
