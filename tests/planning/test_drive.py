"""The centre drive (pinswarm.planning.drive): hand-computed speed limits, the force, and its encoding
as the pin's eq 16 reference; end to end, a non-minimal group comes to rest on its goal."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import pinswarm.engine.build as build
from pinswarm.model import gamma_term
from pinswarm.params import Params
from pinswarm.planning import drive
from pinswarm.planning.progress import arc_lengths
from pinswarm.scenario import parse_scenario


def test_straight_path_limit_is_the_braking_curve_to_the_goal():
    w = np.array([[0.0, 0.0], [5.0, 0.0], [10.0, 0.0]])  # a collinear vertex does not limit
    s = arc_lengths(w)
    assert drive.speed_limit(w, s, 0.0, a=0.1, radius=2.0) == drive.V_CRUISE  # √(2·0.1·10) > 1
    assert drive.speed_limit(w, s, 9.5, a=0.1, radius=2.0) == pytest.approx(math.sqrt(2 * 0.1 * 0.5))
    assert drive.speed_limit(w, s, 10.0, a=0.1, radius=2.0) == 0.0


def test_a_right_angle_is_taken_at_its_turn_speed():
    w = np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 5.0]])
    s = arc_lengths(w)
    turn = math.sqrt(0.1 * 2.0 / (2 * math.sin(math.pi / 4)))  # v_j = √(a ρ / (2 sin(θ/2)))
    assert drive.speed_limit(w, s, 4.0, a=0.1, radius=2.0) == pytest.approx(math.sqrt(turn**2 + 2 * 0.1 * 1))
    assert drive.speed_limit(w, s, 5.0 - 1e-9, a=0.1, radius=2.0) == pytest.approx(turn, abs=1e-6)
    # past the corner only the goal limits
    assert drive.speed_limit(w, s, 8.0, a=0.1, radius=2.0) == pytest.approx(math.sqrt(2 * 0.1 * 2))


def test_desired_velocity_slows_to_rest_on_the_goal():
    v = drive.desired_velocity([0.0, 0.0], [3.0, 4.0], 1.0, a=0.1, final=False)
    np.testing.assert_allclose(v, [0.6, 0.8])
    v = drive.desired_velocity([0.0, 0.0], [0.0, 1.0], 1.0, a=0.1, final=True)
    np.testing.assert_allclose(v, [0.0, min(math.sqrt(0.2), 1 / drive.TAU_GOAL)])
    assert drive.desired_velocity([2.0, 2.0], [2.0, 2.0], 1.0, a=0.1, final=True).tolist() == [0.0, 0.0]


def test_force_is_n_times_the_velocity_error_over_tau_capped():
    np.testing.assert_allclose(drive.drive_force(10, [0, 0], [0.1, 0], f_max=2.4), [10 * 0.1 / drive.TAU, 0])
    f = drive.drive_force(40, [0.0, 0.5], [0.5, 0.0], f_max=2.4)
    assert math.hypot(*f) == pytest.approx(2.4)
    np.testing.assert_allclose(f / np.linalg.norm(f), np.array([0.5, -0.5]) / math.sqrt(0.5))


finite = st.floats(-50, 50, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(st.tuples(finite, finite), st.tuples(finite, finite), st.tuples(finite, finite), st.floats(0.1, 5))
def test_the_reference_makes_the_pins_eq16_term_equal_the_force(force, q_pin, p_pin, c1):
    params = Params(c1_gamma=c1)
    q_ref, p_ref = drive.pin_reference(force, c1, q_pin, p_pin)
    term = gamma_term(np.array([q_pin]), np.array([p_pin]), np.array([q_ref]), np.array([p_ref]), params)
    np.testing.assert_allclose(term[0], force, atol=1e-9 * (1 + np.abs(force).max()))


def open_field(goal=(22.0, 8.0)) -> dict:
    return {
        "seed": 5,
        "scenario": {"name": "drive-open-field"},
        "agents": {"count": 24, "region": {"xmin": 2, "xmax": 7, "ymin": 5, "ymax": 11}, "start": "lattice"},
        "world": {"bounds": {"xmin": 0, "xmax": 30, "ymin": 0, "ymax": 16}, "dt": 0.02, "duration": 70.0},
        "goal": {"position": list(goal)},
        "control": {"operators": 2},  # N_min = 12: the 24-agent group is not minimal
    }


def centre_run(drive_on: bool, monkeypatch):
    from pinswarm.engine import Engine

    original = build.operator_config
    monkeypatch.setattr(
        build, "operator_config", lambda sc: dataclasses.replace(original(sc), drive=drive_on)
    )
    scenario = parse_scenario(open_field())
    res = Engine(scenario).run()
    live = res.arrays["group"] >= 0
    assert live.all() and (res.arrays["group"] == 0).all(), "one group all run long"
    assert not res.arrays["minimal"].any()
    c = res.arrays["q"].mean(axis=1)
    return np.hypot(*(c - np.asarray(scenario.goal)).T), res


def test_a_large_group_comes_to_rest_on_its_goal_under_the_drive(monkeypatch):
    dist, res = centre_run(True, monkeypatch)
    first = int(np.argmax(dist < 0.5))
    assert dist[first] < 0.5, "the centre reaches the goal"
    assert dist[first:].max() < 1.0, "and does not overshoot it by a metre"
    speed = np.hypot(*res.arrays["p"][-1].mean(axis=0))
    assert speed < 0.05
    # the pin's eq 16 reference is its drive force: within F_SHARE·u_max / c1 of the pin (members
    # gathered onto the goal at the end have the goal as theirs)
    rows, agents = np.nonzero(np.isfinite(res.arrays["q_ref"][..., 0]) & res.arrays["pin"])
    offset = np.hypot(*(res.arrays["q_ref"][rows, agents] - res.arrays["q"][rows, agents]).T)
    assert offset.max() <= drive.F_SHARE * 3.0 / 1.0 + 0.1


def test_without_the_drive_the_same_group_swings_past_its_goal(monkeypatch):
    dist, _ = centre_run(False, monkeypatch)
    first = int(np.argmax(dist < 0.5))
    assert dist[first:].max() > 1.0


def test_gather_leads_the_outer_members_but_not_the_pin_once_the_centre_rests_on_the_goal():
    q = np.array([[0.0, 0.0], [3.0, 0.0], [-1.0, 0.0], [0.0, -3.5], [0.5, 0.5]])
    members, goal, radius = [0, 1, 2, 3, 4], (0.0, 0.0), 4.0  # gathered beyond 0.7 · 4 = 2.8 m
    centre = q.mean(axis=0)
    assert drive.gather(q, members, 4, goal, centre, (0.0, 0.0), radius) == ((1, 0.0, 0.0), (3, 0.0, 0.0))
    assert drive.gather(q, members, 1, goal, centre, (0.0, 0.0), radius) == ((3, 0.0, 0.0),)  # not the pin
    assert drive.gather(q, members, 4, goal, centre, (0.2, 0.0), radius) == ()  # still moving
    assert drive.gather(q, members, 4, (5.0, 0.0), centre, (0.0, 0.0), radius) == ()  # not on the goal


def test_a_gathering_under_way_leads_its_members_into_the_inner_band_and_holds_through_small_drift():
    q = np.array([[0.0, 0.0], [2.5, 0.0], [-1.0, 0.0], [0.0, -1.0], [0.5, 0.5]])
    members, goal, radius = [0, 1, 2, 3, 4], (0.0, 0.0), 4.0  # start beyond 2.8 m, release within 2.0 m
    centre = q.mean(axis=0)
    assert drive.gather(q, members, 4, goal, centre, (0.0, 0.0), radius) == ()  # 2.5 m: not started
    # agent 1 was led and is still beyond 2.0 m: it is led on, even with the centre drifting at 0.15 m/s
    assert drive.gather(q, members, 4, goal, centre, (0.15, 0.0), radius, led=(1,)) == ((1, 0.0, 0.0),)
    assert drive.gather(q, members, 4, goal, centre, (0.25, 0.0), radius, led=(1,)) == ()  # beyond the hold
    q[1] = (1.9, 0.0)
    assert drive.gather(q, members, 4, goal, q.mean(axis=0), (0.0, 0.0), radius, led=(1,)) == ()  # released
