"""Exact collision checks against an independent dense-sampling oracle."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from planning_helpers import BOUNDS, INFLATE, dense_min_clearance, eight_circles, mixed_map

from pinswarm.geometry import Bounds, Circle, ObstacleSet, Wall
from pinswarm.planning import CollisionChecker, points_valid, segments_valid
from pinswarm.planning.collision import (
    SCALAR_MAX_CIRCLES,
    SPARSE_MIN_SEGMENTS,
    point_segment_distance2,
    segment_segment_distance2,
)

coord = st.floats(min_value=-1.0, max_value=21.0, allow_nan=False)
point = st.tuples(coord, coord)


def test_point_validity_basic_cases():
    obs = ObstacleSet(circles=(Circle((5.0, 5.0), 1.0),), walls=(Wall((10.0, 0.0), (10.0, 8.0)),))
    chk = CollisionChecker(obs, BOUNDS, 0.5)
    assert chk.point_valid((5.0, 6.5))  # exactly on the inflated circle: valid (closed free space)
    assert not chk.point_valid((5.0, 6.49))
    assert not chk.point_valid((9.6, 4.0))  # 0.4 from the wall
    assert chk.point_valid((9.5, 4.0))  # exactly inflate from the wall
    assert chk.point_valid((10.0, 8.5))  # beyond the wall's end, 0.5 from its end point
    assert not chk.point_valid((10.0, 8.4))
    assert not chk.point_valid((-0.1, 3.0))  # out of bounds
    assert chk.point_valid((0.0, 0.0))  # bounds are closed
    assert list(points_valid([(5.0, 6.5), (5.0, 5.0)], obs, BOUNDS, 0.5)) == [True, False]


def test_segment_grazing_and_crossing():
    obs = ObstacleSet(circles=(Circle((5.0, 5.0), 1.0),), walls=(Wall((10.0, 2.0), (10.0, 8.0)),))
    chk = CollisionChecker(obs, BOUNDS, 0.5)
    # Endpoints far away and valid, the middle passes through the inflated circle: sampled endpoint
    # checks would accept it, the exact test must not.
    assert chk.point_valid((0.0, 6.4)) and chk.point_valid((9.0, 6.4))
    assert not chk.segment_valid((0.0, 6.4), (9.0, 6.4))
    assert chk.segment_valid((0.0, 6.5), (9.0, 6.5))  # tangent to the inflated circle
    # Crossing a wall, both endpoints clear of it.
    assert not chk.segment_valid((8.0, 5.0), (12.0, 5.0))
    # Passing the wall's end with 0.5 m to spare / 0.4 m.
    assert chk.segment_valid((8.0, 8.5), (12.0, 8.5))
    assert not chk.segment_valid((8.0, 8.4), (12.0, 8.4))
    # Leaving the bounds.
    assert not chk.segment_valid((1.0, 1.0), (21.0, 1.0))
    # Degenerate segment == point test.
    assert chk.segment_valid((1.0, 1.0), (1.0, 1.0)) == chk.point_valid((1.0, 1.0))


def test_segment_segment_distance_cases():
    d2 = segment_segment_distance2(0.0, 0.0, 2.0, 0.0, 1.0, -1.0, 1.0, 1.0)
    assert d2 == 0.0  # proper crossing
    d2 = segment_segment_distance2(0.0, 0.0, 2.0, 0.0, 3.0, 0.0, 4.0, 0.0)
    assert d2 == 1.0  # collinear, disjoint
    d2 = segment_segment_distance2(0.0, 0.0, 2.0, 0.0, 1.0, 0.0, 5.0, 0.0)
    assert d2 == 0.0  # collinear overlap
    d2 = segment_segment_distance2(0.0, 0.0, 2.0, 0.0, 1.0, 0.5, 1.0, 3.0)
    assert d2 == 0.25  # T above the segment
    assert point_segment_distance2(1.0, 1.0, 0.0, 0.0, 0.0, 0.0) == 2.0


@settings(max_examples=200)
@given(point, point, point, point)
def test_segment_segment_distance_matches_sampling(a, b, c, d):
    got = float(np.sqrt(segment_segment_distance2(*a, *b, *c, *d)))
    t = np.linspace(0.0, 1.0, 401)[:, None]
    p = np.array(a) * (1 - t) + np.array(b) * t
    q = np.array(c) * (1 - t) + np.array(d) * t
    pq = np.sqrt(point_segment_distance2(p[:, :1], p[:, 1:], *c, *d)).min()
    qp = np.sqrt(point_segment_distance2(q[:, :1], q[:, 1:], *a, *b)).min()
    sampled = min(pq, qp)
    step = max(np.hypot(*np.subtract(b, a)), np.hypot(*np.subtract(d, c))) / 400
    assert got <= sampled + 1e-9
    assert sampled <= got + step + 1e-9


@settings(max_examples=150)
@given(point, point, st.sampled_from([0.0, 0.3, INFLATE]))
def test_segments_valid_agrees_with_dense_sampling(a, b, inflate):
    obs = mixed_map()
    chk = CollisionChecker(obs, BOUNDS, inflate)
    exact = chk.segment_valid(a, b)
    h = 0.005
    clearance, inside = dense_min_clearance(a, b, obs, BOUNDS, h=h)
    if exact:
        # Soundness: an exactly-valid segment has no sampled point closer than inflate.
        assert inside and clearance >= inflate - 1e-9
    else:
        # Completeness: clearance is 1-Lipschitz, so a truly invalid segment shows up within h/2
        # (bounds are convex: out of bounds means an endpoint is out).
        in_bounds = BOUNDS.contains(*a) and BOUNDS.contains(*b)
        assert (not in_bounds) or clearance < inflate + h
    # Fast single-segment path and vectorised path agree bit for bit on the decision.
    assert exact == bool(chk.segments_valid(np.array([a]), np.array([b]))[0])
    assert exact == bool(segments_valid([a], [b], obs, BOUNDS, inflate)[0])


@settings(max_examples=100)
@given(point, st.sampled_from([0.0, INFLATE]))
def test_point_valid_agrees_with_geometry_clearance(p, inflate):
    obs = mixed_map()
    chk = CollisionChecker(obs, BOUNDS, inflate)
    expected = BOUNDS.contains(*p) and float(obs.clearance(np.array([p]))[0]) >= inflate
    margin = abs(float(obs.clearance(np.array([p]))[0]) - inflate)
    if margin > 1e-9:
        assert chk.point_valid(p) == expected
        assert bool(chk.points_valid([p])[0]) == expected


def test_vectorised_over_many_segments():
    rng = np.random.default_rng(0)
    a = rng.uniform(0, 20, size=(500, 2))
    b = rng.uniform(0, 20, size=(500, 2))
    chk = CollisionChecker(mixed_map(), BOUNDS, INFLATE)
    vec = chk.segments_valid(a, b)
    one = np.array([chk.segment_valid(p, q) for p, q in zip(a, b, strict=True)])
    assert vec.shape == (500,)
    assert np.array_equal(vec, one)
    assert 0 < vec.sum() < 500


def test_empty_obstacles_and_bounds_only():
    chk = CollisionChecker(ObstacleSet(), Bounds(0.0, 1.0, 0.0, 1.0), 0.78)
    assert chk.segment_valid((0.0, 0.0), (1.0, 1.0))
    assert not chk.segment_valid((0.0, 0.0), (1.0, 1.1))
    assert chk.points_valid(np.zeros((0, 2))).shape == (0,)


# ------------------------------------------------ fast paths == the dense vectorised formulas
def _dense_reference(obs: ObstacleSet, bounds: Bounds, inflate: float, a, b) -> np.ndarray:
    """Segment validity from the plain broadcast formulas (``segment_distance2``), no fast path."""
    chk = CollisionChecker(obs, bounds, inflate)
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    ok = np.array([bounds.contains(*p) and bounds.contains(*q) for p, q in zip(a, b, strict=True)])
    cd2, wd2 = chk.segment_distance2(a, b)
    rr = np.asarray(obs.circle_radii, dtype=float).reshape(-1) + float(inflate)
    ok &= np.all(cd2 >= (rr * rr)[None, :], axis=1)
    ok &= np.all(wd2 >= float(inflate) * float(inflate), axis=1)
    return ok


def _tangent_segments(obs: ObstacleSet, inflate: float, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Segments tangent to the inflated circles (up to rounding), nudged by +-1e-12..1e-9, plus
    zero-length ones on the inflated boundary: the cases where rounding decides."""
    rng = np.random.default_rng(seed)
    cc = np.asarray(obs.circle_centers, dtype=float)
    rr = np.asarray(obs.circle_radii, dtype=float) + inflate
    k = rng.integers(0, cc.shape[0], n)
    ang = rng.uniform(0.0, 2.0 * np.pi, n)
    normal = np.column_stack([np.cos(ang), np.sin(ang)])
    nudge = rng.choice([-1e-9, -1e-12, 0.0, 1e-12, 1e-9], n)
    touch = cc[k] + (rr[k] + nudge)[:, None] * normal
    half = np.column_stack([-normal[:, 1], normal[:, 0]]) * rng.uniform(0.05, 6.0, (n, 1))
    half[: n // 10] = 0.0
    return touch - half, touch + half


@pytest.mark.parametrize("obs", [eight_circles(), mixed_map()], ids=["circles", "mixed"])
def test_fast_paths_equal_dense_formula_bit_for_bit(obs):
    rng = np.random.default_rng(7)
    ta, tb = _tangent_segments(obs, INFLATE, 3000, 1)
    ra = rng.uniform(-1.0, 21.0, (3000, 2))
    rb = ra + rng.uniform(-4.0, 4.0, (3000, 2))
    a, b = np.vstack([ta, ra]), np.vstack([tb, rb])
    ref = _dense_reference(obs, BOUNDS, INFLATE, a, b)
    chk = CollisionChecker(obs, BOUNDS, INFLATE)
    assert chk._circles_py is not None  # the scalar loops are in use for these maps
    assert a.shape[0] >= SPARSE_MIN_SEGMENTS  # ... and the sparse vectorised path
    assert np.array_equal(chk.segments_valid(a, b), ref)
    small = np.concatenate([chk.segments_valid(a[i : i + 50], b[i : i + 50]) for i in range(0, len(a), 50)])
    assert np.array_equal(small, ref)  # dense path (fewer than SPARSE_MIN_SEGMENTS per call)
    assert np.array_equal(np.array([chk.segment_valid(p, q) for p, q in zip(a, b, strict=True)]), ref)
    assert 0 < ref[:3000].sum() < 3000  # the tangent set really straddles the boundary
    pts = np.vstack([ta, tb])
    assert np.array_equal(np.array([chk.point_valid(p) for p in pts]), chk.points_valid(pts))


def test_many_circles_use_the_vectorised_fallback():
    rng = np.random.default_rng(3)
    circles = tuple(
        Circle((float(x), float(y)), 0.3) for x, y in rng.uniform(1, 19, (SCALAR_MAX_CIRCLES + 6, 2))
    )
    obs = ObstacleSet(circles=circles)
    chk = CollisionChecker(obs, BOUNDS, INFLATE)
    assert chk._circles_py is None
    a = rng.uniform(0, 20, (400, 2))
    b = a + rng.uniform(-2, 2, (400, 2))
    ref = _dense_reference(obs, BOUNDS, INFLATE, a, b)
    assert np.array_equal(chk.segments_valid(a, b), ref)
    assert np.array_equal(np.array([chk.segment_valid(p, q) for p, q in zip(a, b, strict=True)]), ref)


@settings(max_examples=150)
@given(point, point, st.sampled_from([0.0, 0.3, INFLATE]), st.integers(0, 3))
def test_scalar_segment_equals_dense_formula(a, b, inflate, which):
    obs = [eight_circles(), mixed_map(), ObstacleSet(circles=(Circle((10.0, 10.0), 3.0),)), ObstacleSet()][
        which
    ]
    chk = CollisionChecker(obs, BOUNDS, inflate)
    assert chk.segment_valid(a, b) == bool(_dense_reference(obs, BOUNDS, inflate, [a], [b])[0])


def test_scalar_wall_path_matches_the_vectorised_one_on_wall_maps():
    """The Python-float wall loop (point and segment fast paths) gives the vectorised answers, also for
    motions grazing the inflated walls and walls crossing each other."""
    rng = np.random.default_rng(11)
    for trial in range(20):
        starts = rng.uniform(0, 20, size=(12, 2))
        ends = starts + rng.normal(0, 6, size=(12, 2))
        obs = ObstacleSet(walls=tuple(Wall(tuple(s), tuple(e)) for s, e in zip(starts, ends, strict=True)))
        for inflate in (0.0, 0.5, 0.78):
            chk = CollisionChecker(obs, BOUNDS, inflate)
            a = rng.uniform(0, 20, size=(300, 2))
            b = a + rng.normal(0, 2, size=(300, 2))
            # Grazing motions: parallel to a wall at exactly the inflation distance.
            w = rng.integers(0, 12, size=50)
            d = ends[w] - starts[w]
            n = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.linalg.norm(d, axis=1)[:, None]
            a = np.vstack([a, starts[w] + inflate * n])
            b = np.vstack([b, ends[w] + inflate * n])
            vec = chk.segments_valid(a, b)
            one = np.array([chk.segment_valid(p, q) for p, q in zip(a, b, strict=True)])
            assert np.array_equal(vec, one), (trial, inflate)
            pts = np.vstack([a, b])
            assert np.array_equal(chk.points_valid(pts), [chk.point_valid(p) for p in pts]), (trial, inflate)
