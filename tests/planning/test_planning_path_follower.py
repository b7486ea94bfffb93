"""path.py (shortcut, tighten, cut points, resample, length) and the WaypointFollower."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from planning_helpers import BOUNDS, INFLATE, assert_polyline_clear, mixed_map

from pinswarm.geometry import Circle, ObstacleSet
from pinswarm.planning import (
    CollisionChecker,
    WaypointFollower,
    path_length,
    resample,
    rrt,
    shortcut,
    shortcut_indices,
    tighten,
)
from pinswarm.planning.path import cut_points

polyline = st.lists(
    st.tuples(st.floats(-50, 50, allow_nan=False), st.floats(-50, 50, allow_nan=False)),
    min_size=1,
    max_size=12,
)


@settings(max_examples=80)
@given(polyline, st.floats(0.05, 5.0))
def test_resample_properties(points, spacing):
    pts = np.array(points, dtype=float)
    wps = resample(pts, spacing)
    assert np.array_equal(wps[0], pts[0]) and np.array_equal(wps[-1], pts[-1])
    gaps = np.linalg.norm(np.diff(wps, axis=0), axis=1)
    assert np.all(gaps <= spacing + 1e-9)
    assert path_length(wps) == pytest.approx(path_length(pts), rel=1e-9, abs=1e-9)
    # Every polyline vertex is kept, so waypoint chords never cut a corner.
    for p in pts:
        assert np.any(np.all(wps == p, axis=1))


def test_resample_even_pieces_and_degenerate():
    wps = resample([(0.0, 0.0), (2.5, 0.0)], 1.0)
    assert np.allclose(wps[:, 0], [0.0, 2.5 / 3, 5.0 / 3, 2.5]) and wps[-1, 0] == 2.5
    assert resample([(3.0, 4.0)], 1.0).tolist() == [[3.0, 4.0]]
    assert resample([(3.0, 4.0), (3.0, 4.0)], 1.0).tolist() == [[3.0, 4.0]]
    with pytest.raises(ValueError):
        resample([(0.0, 0.0), (1.0, 0.0)], 0.0)
    assert path_length([(0.0, 0.0), (3.0, 4.0), (3.0, 5.0)]) == 6.0
    assert path_length([(1.0, 1.0)]) == 0.0


def test_shortcut_is_deterministic_valid_and_not_longer():
    obs = mixed_map()
    chk = CollisionChecker(obs, BOUNDS, INFLATE)
    raw = rrt((1.0, 1.0), (19.0, 19.0), chk, seed=8).path
    a = shortcut(raw, chk)
    b = shortcut(raw.copy(), chk)
    assert np.array_equal(a, b)
    assert np.array_equal(a[0], raw[0]) and np.array_equal(a[-1], raw[-1])
    assert path_length(a) <= path_length(raw) + 1e-12
    assert a.shape[0] < raw.shape[0]
    assert_polyline_clear(a, obs, BOUNDS, INFLATE, chk)
    # Output vertices are a subsequence of the input.
    idx = [int(np.flatnonzero(np.all(raw == p, axis=1))[0]) for p in a]
    assert idx == sorted(idx)


def test_shortcut_free_space_is_one_segment():
    chk = CollisionChecker(ObstacleSet(), BOUNDS, INFLATE)
    zigzag = np.array([(1.0, 1.0), (3.0, 5.0), (6.0, 2.0), (9.0, 9.0)])
    assert shortcut(zigzag, chk).tolist() == [[1.0, 1.0], [9.0, 9.0]]


@settings(max_examples=60)
@given(polyline, st.floats(0.005, 0.5), st.floats(0.5, 4.0))
def test_cut_points_properties(points, min_cut, max_cut):
    pts = np.array(points, dtype=float)
    cut = cut_points(pts, min_cut, max_cut)
    assert np.array_equal(cut[0], pts[0]) and np.array_equal(cut[-1], pts[-1])
    assert path_length(cut) == pytest.approx(path_length(pts), rel=1e-9, abs=1e-9)
    gaps = np.linalg.norm(np.diff(cut, axis=0), axis=1)
    assert np.all(gaps <= max_cut + 1e-9)
    # The vertices are a subsequence of the cut points (in order).
    k = 0
    for p in cut:
        if k < len(pts) and np.array_equal(p, pts[k]):
            k += 1
            while k < len(pts) and np.array_equal(pts[k], pts[k - 1]):
                k += 1  # repeated vertices collapse into one
    assert k == len(pts)


def test_cut_points_fine_near_vertices():
    cut = cut_points([(0.0, 0.0), (10.0, 0.0)], 0.02, 2.0)
    xs = cut[:, 0]
    assert np.allclose(xs[:8], [0.0, 0.02, 0.04, 0.08, 0.16, 0.32, 0.64, 1.28])
    assert np.allclose(xs[-8:], 10.0 - xs[:8][::-1])
    assert np.all(np.diff(xs) > 0.0) and np.max(np.diff(xs)) <= 2.0


def test_tighten_is_deterministic_valid_and_shorter_than_shortcut():
    obs = mixed_map()
    chk = CollisionChecker(obs, BOUNDS, INFLATE)
    for seed in (8, 9, 10):
        raw = rrt((1.0, 1.0), (19.0, 19.0), chk, seed=seed).path
        a = tighten(raw, chk)
        assert np.array_equal(a, tighten(raw.copy(), chk))
        assert np.array_equal(a[0], raw[0]) and np.array_equal(a[-1], raw[-1])
        assert path_length(a) <= path_length(shortcut(raw, chk)) <= path_length(raw) + 1e-12
        assert_polyline_clear(a, obs, BOUNDS, INFLATE, chk)
        assert path_length(tighten(a, chk)) <= path_length(a)


def test_tighten_wraps_a_circle_close_to_the_arc():
    """Around one circle the optimum is tangent-arc-tangent; tightening a detour gets within 0.1 %."""
    obs = ObstacleSet(circles=(Circle((10.0, 10.0), 3.0),))
    chk = CollisionChecker(obs, BOUNDS, INFLATE)
    start, goal = np.array([2.0, 10.0]), np.array([18.0, 10.0])
    detour = np.array([start, (2.0, 17.0), (18.0, 17.0), goal])
    out = tighten(detour, chk)
    r, d = 3.0 + INFLATE, 8.0
    tangent = np.sqrt(d * d - r * r)
    optimum = 2.0 * tangent + r * (np.pi - 2.0 * np.arccos(r / d))
    assert optimum <= path_length(out) <= 1.001 * optimum
    assert_polyline_clear(out, obs, BOUNDS, INFLATE, chk)


def test_shortcut_indices_strict_reports_uncertified_segments():
    obs = ObstacleSet(circles=(Circle((5.0, 5.0), 1.0),))
    chk = CollisionChecker(obs, BOUNDS, 0.5)
    blocked = np.array([(0.0, 6.4), (9.0, 6.4)])  # through the inflated circle
    assert shortcut_indices(blocked, chk) == [0, 1]  # lenient: trusts the input segment
    assert shortcut_indices(blocked, chk, strict=True) is None
    with pytest.raises(ValueError):
        tighten(blocked, chk, min_cut=0.0)


@settings(max_examples=20, deadline=None)
@given(
    seed=st.integers(0, 2**31),
    circles=st.lists(
        st.tuples(st.floats(3.0, 17.0), st.floats(3.0, 17.0), st.floats(0.3, 1.8)), min_size=1, max_size=8
    ),
)
def test_tighten_random_maps(seed, circles):
    obs = ObstacleSet(circles=tuple(Circle((x, y), r) for x, y, r in circles))
    chk = CollisionChecker(obs, BOUNDS, INFLATE)
    if not (chk.point_valid((1.0, 1.0)) and chk.point_valid((19.0, 19.0))):
        return
    res = rrt((1.0, 1.0), (19.0, 19.0), chk, seed=seed, max_iterations=3000)
    if res.path is None:
        return
    out = tighten(res.path, chk)
    assert tuple(out[0]) == (1.0, 1.0) and tuple(out[-1]) == (19.0, 19.0)
    assert path_length(out) <= path_length(res.path) + 1e-12
    assert_polyline_clear(out, obs, BOUNDS, INFLATE, chk)
    assert np.array_equal(out, tighten(res.path, chk))


# ---------------------------------------------------------------- follower
WPS = np.array([(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (3.0, 0.0)])


def test_follower_advances_only_within_acceptance_radius():
    f = WaypointFollower(WPS)
    assert f.acceptance_radius == 0.5
    assert f.advance(0, (-0.6, 0.0)) == 0  # not yet at waypoint 0
    assert f.advance(0, (0.3, 0.3)) == 1  # within 0.5 of waypoint 0
    assert f.advance(1, (0.6, 0.0)) == 2  # 0.4 from waypoint 1
    assert f.advance(1, (0.4, 0.0)) == 1  # 0.6 from waypoint 1: hold
    assert f.advance(1, (1.0, 0.5)) == 2  # exactly on the radius counts as reached
    assert np.array_equal(f.target(2), [2.0, 0.0])


def test_follower_holds_last_and_chains():
    f = WaypointFollower(WPS, acceptance_radius=1.2)
    assert f.advance(0, (0.5, 0.0)) == 2  # within 1.2 of waypoints 0 and 1 in turn, not of 2
    assert f.advance(3, (3.0, 0.0)) == 3 and f.is_final(3)
    assert f.advance(2, (3.0, 0.0)) == 3
    assert f.advance(3, (100.0, 0.0)) == 3  # never backwards, last waypoint held
    assert f.advance(10, (0.0, 0.0)) == 3 and f.advance(-4, (-9.0, 9.0)) == 0
    # Pushed past waypoints (the next one is closer than the current one): it moves on, never back.
    assert f.advance(0, (9.0, 9.0)) == 3
    single = WaypointFollower([(5.0, 5.0)])
    assert single.advance(0, (5.0, 5.0)) == 0 and single.is_final(0)


def test_follower_validation():
    with pytest.raises(ValueError):
        WaypointFollower(np.zeros((0, 2)))
    with pytest.raises(ValueError):
        WaypointFollower(WPS, acceptance_radius=-1.0)


@settings(max_examples=60)
@given(st.integers(0, 3), st.floats(-1, 4), st.floats(-1, 1), st.floats(0.0, 2.0))
def test_follower_monotone_and_bounded(index, x, y, radius):
    f = WaypointFollower(WPS, acceptance_radius=radius)
    new = f.advance(index, (x, y))
    assert index <= new <= 3
    if new < 3:  # stopped because the current waypoint is out of reach
        assert math.dist((x, y), WPS[new]) > radius
