"""The numpy RRT's informed refinement (refine.py), the stream's block draws, and plan()'s use of them."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from planning_helpers import BOUNDS, INFLATE, assert_polyline_clear, digest, eight_circles, mixed_map
from scipy.sparse.csgraph import dijkstra

from pinswarm.geometry import Circle, ObstacleSet
from pinswarm.planning import REFINE, CollisionChecker, PlanRequest, path_length, plan, refined, rrt, shortcut
from pinswarm.planning.benchmark import BENCH_BOUNDS, BENCH_GOAL, BENCH_START, benchmark_maps
from pinswarm.planning.refine import (
    MAX_NODES,
    boundary_samples,
    focal_sum,
    graph_nodes,
    shortest_visible_path,
)
from pinswarm.planning.sampling import UniformStream, make_generator

START, GOAL = (1.0, 1.0), (19.0, 19.0)


@settings(max_examples=40)
@given(st.integers(0, 2**32), st.integers(1, 9), st.lists(st.integers(0, 600), min_size=1, max_size=6))
def test_next_rows_is_the_same_stream_as_next_row(seed, block, counts):
    one = UniformStream(make_generator(seed), 3, block=block)
    many = UniformStream(make_generator(seed), 3, block=block)
    for n in counts:
        expected = np.array([one.next_row().copy() for _ in range(n)]).reshape(-1, 3)
        assert np.array_equal(many.next_rows(n), expected)
        assert np.array_equal(many.next_row(), one.next_row())  # and they stay in step


def test_boundary_samples_are_valid_and_next_to_obstacles():
    chk = CollisionChecker(eight_circles(), BOUNDS, INFLATE)
    rows = UniformStream(make_generator(3), 3).next_rows(4000)
    pts = boundary_samples(rows, chk, offset=1.0)
    assert pts.shape[0] > 50 and chk.points_valid(pts).all()
    # A kept point has an invalid partner at most sqrt(2) * offset away, so it is that close to an
    # inflated obstacle or to the bounds.
    obs = eight_circles()
    near_circle = obs.clearance(pts) <= INFLATE + np.sqrt(2.0)
    b = BOUNDS
    near_edge = np.minimum.reduce(
        [pts[:, 0] - b.xmin, b.xmax - pts[:, 0], pts[:, 1] - b.ymin, b.ymax - pts[:, 1]]
    ) <= np.sqrt(2.0)
    assert np.all(near_circle | near_edge)
    assert np.array_equal(pts, boundary_samples(rows.copy(), chk, offset=1.0))
    assert boundary_samples(rows[:1], chk).shape == (0, 2)  # an odd last row is unused


def test_graph_nodes_layout_and_cap():
    rng = np.random.default_rng(0)
    tree = np.vstack([[START], rng.uniform(0, 20, (300, 2)), [GOAL]])  # the last one equals the goal
    samples = rng.uniform(0, 20, (400, 2))
    route = [0, 5, 17]
    bound = 27.0
    nodes, path_route = graph_nodes(tree, samples, route, START, GOAL, bound)
    assert nodes.shape[0] == MAX_NODES
    assert np.array_equal(nodes[:3], tree[route]) and tuple(nodes[-1]) == GOAL
    assert path_route == [0, 1, 2, MAX_NODES - 1]
    inner = nodes[3:-1]
    assert np.all(focal_sum(inner, START, GOAL) < bound)
    assert not np.any(np.all(inner == np.array(GOAL), axis=1))
    small, _ = graph_nodes(tree[:20], samples[:10], route, START, GOAL, bound)
    everything = np.vstack([tree[:20], samples[:10]])
    keep = focal_sum(everything, START, GOAL) < bound
    keep[route] = False
    assert small.shape[0] == len(route) + int(keep.sum()) + 1


def _oracle_length(nodes, chk, bound, route):
    """Shortest path length by scipy's Dijkstra over every valid pair (no pair filter)."""
    n = nodes.shape[0]
    i, j = np.triu_indices(n, 1)
    ok = chk.segments_valid(nodes[i], nodes[j])
    w = np.zeros((n, n))
    d = np.linalg.norm(nodes[j[ok]] - nodes[i[ok]], axis=1)
    w[i[ok], j[ok]] = d
    w[j[ok], i[ok]] = d
    return float(dijkstra(w, directed=False, indices=0)[n - 1])


@pytest.mark.parametrize("seed", range(6))
def test_shortest_visible_path_is_optimal_valid_and_never_longer(seed):
    obs = eight_circles()
    chk = CollisionChecker(obs, BOUNDS, INFLATE)
    first = rrt(START, GOAL, chk, seed=seed).path
    pts = np.vstack(
        [first[:-1], boundary_samples(UniformStream(make_generator(seed), 3).next_rows(600), chk)]
    )
    route = list(range(first.shape[0] - 1))
    nodes = np.vstack([pts, [GOAL]])
    bound = path_length(first)
    out = shortest_visible_path(nodes, chk, bound, [*route, nodes.shape[0] - 1])
    assert tuple(out[0]) == START and tuple(out[-1]) == GOAL
    assert chk.segments_valid(out[:-1], out[1:]).all()
    assert path_length(out) <= bound + 1e-9
    oracle = _oracle_length(nodes, chk, bound, route)
    assert path_length(out) == pytest.approx(min(oracle, bound), rel=1e-9)


def test_shortest_visible_path_keeps_the_route_when_nothing_else_is_visible():
    # Nodes on both sides of a wall-like row of circles: only the given route crosses the gap.
    obs = ObstacleSet(circles=(Circle((10.0, 10.0), 4.0),))
    chk = CollisionChecker(obs, BOUNDS, INFLATE)
    nodes = np.array([START, (1.0, 19.0), GOAL])
    out = shortest_visible_path(nodes, chk, 36.0, [0, 1, 2])
    assert out.tolist() == nodes.tolist()


@pytest.mark.parametrize("obs", [eight_circles(), mixed_map()], ids=["circles", "mixed"])
def test_refined_rrt_valid_deterministic_and_not_longer(obs):
    chk = CollisionChecker(obs, BOUNDS, INFLATE)
    for seed in range(5):
        plain = rrt(START, GOAL, chk, seed=seed)
        better = rrt(START, GOAL, chk, seed=seed, refine=REFINE)
        again = rrt(START, GOAL, chk, seed=seed, refine=REFINE)
        assert better.status == "found" and digest(better.path) == digest(again.path)
        assert tuple(better.path[0]) == START and tuple(better.path[-1]) == GOAL
        assert_polyline_clear(better.path, obs, BOUNDS, INFLATE, chk)
        assert path_length(better.path) <= path_length(shortcut(plain.path, chk)) + 1e-9
        # The first phase is Algorithm 1 unchanged; the refinement draws 2 rows per pair on top.
        assert better.iterations == plain.iterations + 2 * int(np.ceil(REFINE * plain.iterations))


def test_refinement_respects_max_iterations():
    chk = CollisionChecker(mixed_map(), BOUNDS, INFLATE)
    plain = rrt(START, GOAL, chk, seed=2)
    budget = plain.iterations + 11
    res = rrt(START, GOAL, chk, seed=2, refine=REFINE, max_iterations=budget)
    assert res.status == "found" and res.iterations == plain.iterations + 10  # 5 pairs fit
    with pytest.raises(ValueError):
        rrt(START, GOAL, chk, seed=2, refine=-1.0)


def test_refinement_finds_better_routes_on_the_benchmark_maps():
    """On (three of) the benchmark maps the refined plan, after the shared tightening, is shorter on
    average than Algorithm 1's first solution tightened, and nowhere longer by more than the
    tightening's residual (millimetres: both are local optima, reached from different paths)."""
    lengths = {0.0: [], REFINE: []}
    for obs in benchmark_maps(n_maps=3):
        for seed in range(4):
            for refine in lengths:
                req = PlanRequest(
                    BENCH_START,
                    BENCH_GOAL,
                    obs,
                    BENCH_BOUNDS,
                    INFLATE,
                    "rrt",
                    seed,
                    refine=refine,
                    tighten=True,
                )
                lengths[refine].append(plan(req).length)
    plain, better = np.array(lengths[0.0]), np.array(lengths[REFINE])
    assert better.mean() < plain.mean()
    assert np.all(better <= plain * (1.0 + 1e-3))


def test_plan_request_settings_and_validation():
    req = PlanRequest(START, GOAL, eight_circles(), BOUNDS, INFLATE)
    assert req.refine == 0.0 and req.tighten is False  # plain: Algorithm 1 + the vertex shortcut
    ref = refined(req)
    assert ref.refine == REFINE > 0.0 and ref.tighten is True and ref.start == req.start
    for bad in (-0.5, float("nan"), float("inf")):
        with pytest.raises(ValueError):
            PlanRequest(START, GOAL, eight_circles(), BOUNDS, INFLATE, refine=bad)
    with pytest.raises(ValueError):
        PlanRequest(START, GOAL, eight_circles(), BOUNDS, INFLATE, tighten="yes")
    first = plan(PlanRequest(START, GOAL, eight_circles(), BOUNDS, INFLATE, seed=1))
    better = plan(refined(PlanRequest(START, GOAL, eight_circles(), BOUNDS, INFLATE, seed=1)))
    assert first.ok and better.ok and better.iterations > first.iterations
    assert better.length <= first.length + 1e-9


# Digests of plan() before the refinement, the tightening and the fast collision paths existed
# (computed with that code): refine=0, tighten=False must reproduce it bit for bit, which also
# shows the fast collision paths take exactly the same decisions (OMPL included).
_BEFORE = {
    ("mixed", "rrt", "numpy", 3): "771696f4d8a982cc7a30c122c76f1ec0622f0f6acee1b1e9da246fe3588d2e9c",
    ("mixed", "rrtconnect", "numpy", 4): "773c4bbfa23c18b900c827d5cd2d4345b6b0cead8336c704631b894fb338e57e",
    ("mixed", "rrtstar", "numpy", 5): "3b91e37393e99d32078aba7c0d2338a29dde3d24a650fa272b516e41fc532d1a",
    ("mixed", "rrt", "ompl", 6): "54aa64f0bf5425cc517b4eb88baa9ad1181b4f483910315a684a5b20a2c26395",
    ("circles", "rrt", "numpy", 3): "e1f9e289cc49eea4118d494bf3e9e61d41bf6a95c4f537609afdaeed4f9df671",
    ("circles", "rrtconnect", "numpy", 4): "1e2e2ce63a55343539da82a82675daa22bfc60bcf0a71def70db1e5b6f8af94f",
    ("circles", "rrtstar", "numpy", 5): "d3a5a437a9dbd3beadb700c5806f1095c52835157c73431dd2aa58567f5ada26",
    ("circles", "rrt", "ompl", 6): "c29be92bbca75b8991ecde896da498a7d068d684b8d16f65f7eb9939adec17aa",
}


@pytest.mark.parametrize("key", sorted(_BEFORE))
def test_refine_0_without_tightening_reproduces_the_previous_planner(key):
    name, planner, backend, seed = key
    obs = {"mixed": mixed_map(), "circles": eight_circles()}[name]
    req = PlanRequest(
        START, GOAL, obs, BOUNDS, INFLATE, planner, seed, backend=backend, refine=0.0, tighten=False
    )
    res = plan(req)
    assert digest(res.waypoints, res.raw_path) == _BEFORE[key]
