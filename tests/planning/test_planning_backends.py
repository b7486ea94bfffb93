"""Backend-level behaviour: iteration termination, the wall-clock safety net, OMPL determinism."""

import numpy as np
import pytest
from planning_helpers import (
    BOUNDS,
    INFLATE,
    assert_polyline_clear,
    digest,
    eight_circles,
    mixed_map,
    walled_off_goal,
)

from pinswarm.planning import CollisionChecker, rrt, rrt_connect, rrt_star, solve_ompl
from pinswarm.planning.ompl_backend import ompl_seed
from pinswarm.planning.sampling import UniformStream, make_generator

NUMPY = {"rrt": rrt, "rrtconnect": rrt_connect, "rrtstar": rrt_star}


def test_uniform_stream_matches_generator_random_and_block_size():
    a = UniformStream(make_generator(5), 3, block=7)
    b = UniformStream(make_generator(5), 3, block=256)
    rows_a = np.array([a.next_row().copy() for _ in range(50)])
    rows_b = np.array([b.next_row().copy() for _ in range(50)])
    assert np.array_equal(rows_a, rows_b)
    assert np.array_equal(rows_a.ravel(), make_generator(5).random(150))


@pytest.mark.parametrize("planner", ["rrt", "rrtconnect", "rrtstar"])
def test_numpy_and_ompl_paths_valid(planner):
    obs = mixed_map()
    chk = CollisionChecker(obs, BOUNDS, INFLATE)
    for res in (
        NUMPY[planner]((1.0, 1.0), (19.0, 19.0), chk, seed=21),
        solve_ompl(planner, (1.0, 1.0), (19.0, 19.0), chk, seed=21),
    ):
        assert res.status == "found"
        assert tuple(res.path[0]) == (1.0, 1.0) and tuple(res.path[-1]) == (19.0, 19.0)
        assert_polyline_clear(res.path, obs, BOUNDS, INFLATE, chk)


@pytest.mark.parametrize("planner", ["rrt", "rrtconnect", "rrtstar"])
def test_ompl_same_seed_same_path(planner):
    chk = CollisionChecker(eight_circles(), BOUNDS, INFLATE)
    runs = [
        solve_ompl(planner, (1.0, 1.0), (19.0, 19.0), chk, seed=s, max_iterations=3000) for s in (3, 4, 3)
    ]
    assert digest(runs[0].path) == digest(runs[2].path) and runs[0].iterations == runs[2].iterations
    assert digest(runs[0].path) != digest(runs[1].path)


@pytest.mark.parametrize("planner", ["rrt", "rrtconnect", "rrtstar"])
def test_iteration_budget_terminates(planner):
    obs, goal = walled_off_goal()
    chk = CollisionChecker(obs, BOUNDS, INFLATE)
    for res in (
        NUMPY[planner]((1.0, 1.0), goal, chk, seed=0, max_iterations=700),
        solve_ompl(planner, (1.0, 1.0), goal, chk, seed=0, max_iterations=700),
    ):
        assert res.status == "exhausted" and res.path is None and res.iterations == 700


@pytest.mark.parametrize("planner", ["rrt", "rrtconnect", "rrtstar"])
def test_wall_clock_safety_net_reports_failure(planner):
    obs, goal = walled_off_goal()
    chk = CollisionChecker(obs, BOUNDS, INFLATE)
    for res in (
        NUMPY[planner]((1.0, 1.0), goal, chk, seed=0, max_iterations=10**6, time_limit=0.0),
        solve_ompl(planner, (1.0, 1.0), goal, chk, seed=0, max_iterations=10**6, time_limit=0.0),
    ):
        assert res.status == "timeout" and res.path is None and res.iterations < 10**6


def test_rrt_star_not_longer_than_rrt_on_average():
    chk = CollisionChecker(eight_circles(), BOUNDS, INFLATE)

    def length(p):
        return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())

    plain = [length(rrt((1.0, 1.0), (19.0, 19.0), chk, seed=s).path) for s in range(4)]
    star = [
        length(rrt_star((1.0, 1.0), (19.0, 19.0), chk, seed=s, refine_iterations=300).path) for s in range(4)
    ]
    assert np.mean(star) < np.mean(plain)


def test_ompl_seed_range():
    assert ompl_seed(0) == 1 and 1 <= ompl_seed(2**40 + 3) <= 2**32 - 1
