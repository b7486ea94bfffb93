"""Tests of pinswarm.scenario: bundled files, determinism, validation errors, to_dict round trip."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from pinswarm.geometry import Bounds, ObstacleSet
from pinswarm.params import Params
from pinswarm.scenario import (
    Scenario,
    ScenarioError,
    apply_overrides,
    is_connected,
    lattice_points,
    list_bundled,
    load_scenario,
    parse_scenario,
    start_rng,
)


def base() -> dict:
    """A small valid mapping with an explicit start and one circle."""
    return {
        "seed": 3,
        "scenario": {"name": "t", "description": "test"},
        "agents": {"count": 3, "positions": [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]},
        "obstacles": {"circle": [{"center": [5.0, 0.0], "radius": 1.0}]},
        "goal": {"position": [9.0, 0.0]},
        "world": {"bounds": {"xmin": -2, "xmax": 10, "ymin": -3, "ymax": 3}, "duration": 2.0},
        "control": {"operators": 1},
    }


def random_mapping(seed: int = 0, start: str = "random-connected") -> dict:
    m = base()
    m["seed"] = seed
    region = {"xmin": -2, "xmax": 1, "ymin": -1.5, "ymax": 1.5}
    if start == "lattice":
        region = {"xmin": -2, "xmax": 2, "ymin": -2, "ymax": 2}
    m["agents"] = {"count": 9, "region": region, "start": start}
    return m


def raises(mapping: dict, field: str, match: str | None = None) -> ScenarioError:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(mapping)
    assert info.value.field == field, str(info.value)
    assert str(info.value).startswith(f"{field}: ")
    if match is not None:
        assert match in str(info.value)
    return info.value


# ------------------------------------------------------------------------------------------- bundled


@pytest.mark.parametrize("name", ["paper-navigation", "paper-pin-selection", "showcase-60"])
def test_bundled_loads(name):
    s = load_scenario(name)
    assert s.name == name
    assert s.source == f"bundled:{name}"
    assert s.description
    assert s.initial_q.shape == (s.n_agents, 2) and s.initial_p.shape == (s.n_agents, 2)
    assert is_connected(s.initial_q, s.params.r)
    if s.obstacles.n_circles or s.obstacles.n_walls:
        assert (s.obstacles.clearance(s.initial_q) > 0).all()
    assert all(s.bounds.contains(x, y) for x, y in s.initial_q)


def test_list_bundled():
    names = [n for n, _ in list_bundled()]
    assert {"paper-navigation", "paper-pin-selection", "showcase-60"} <= set(names)
    assert all(desc for _, desc in list_bundled())


def test_paper_navigation_matches_section_4_1():
    s = load_scenario("paper-navigation")
    assert (s.n_agents, s.operators, s.n_min, s.seed, s.dt) == (10, 3, 3, 1, 0.02)
    assert s.start == "lattice" and s.n_ticks == round(s.duration / s.dt) and s.obstacles.n_circles >= 2
    assert s.goal[0] > s.initial_q[:, 0].max()


def test_paper_pin_selection_matches_section_4_2():
    s = load_scenario("paper-pin-selection")
    assert (s.n_agents, s.operators, s.obstacles.n_circles, s.obstacles.n_walls) == (9, 1, 0, 0)
    assert s.n_min == 9 and s.duration == 30.0 and s.dt == 0.02
    wp = s.explicit_waypoints
    assert wp.shape == (30, 2)
    np.testing.assert_allclose(np.diff(wp, axis=0), [[1.0, 0.0]] * 29)
    np.testing.assert_allclose(wp[0] - s.initial_q.mean(axis=0), [1.0, 0.0])
    assert s.goal == tuple(wp[-1])


def test_showcase():
    s = load_scenario("showcase-60")
    assert (s.n_agents, s.operators, s.duration) == (60, 4, 240.0)
    assert s.obstacles.n_walls >= 2 and s.obstacles.n_circles >= 1
    assert s.params.c1_beta == 10.0  # the one documented departure from Table 1 (see its description)


def test_load_from_path_and_overrides(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(
        "[agents]\ncount = 2\npositions = [[0, 0], [1, 0]]\n[goal]\nposition = [5, 0]\n"
        "[world]\nbounds = { xmin = -1, xmax = 6, ymin = -1, ymax = 1 }\nduration = 1\n"
    )
    s = load_scenario(str(path), overrides={"seed": 4, "world.duration": 2, "params": {"c1_alpha": 3}})
    assert s.name == "mine" and s.source == str(path)
    assert (s.seed, s.n_ticks, s.params.c1_alpha) == (4, 100, 3.0)
    assert s.delay_ticks == 1 and s.record_every == 1 and s.pin_selection == "gramian"
    assert s.faults == () and s.explicit_waypoints is None and s.gramian_horizon is None


def test_unknown_bundled_name():
    with pytest.raises(ScenarioError, match="no such bundled scenario"):
        load_scenario("no-such-scenario")


# --------------------------------------------------------------------------------------- determinism


def test_random_start_deterministic_and_connected():
    a, b = parse_scenario(random_mapping(5)), parse_scenario(random_mapping(5))
    np.testing.assert_array_equal(a.initial_q, b.initial_q)
    assert is_connected(a.initial_q, a.params.r)
    c = parse_scenario(random_mapping(6))
    assert not np.array_equal(a.initial_q, c.initial_q)
    for seed in range(20):
        s = parse_scenario(random_mapping(seed))
        assert is_connected(s.initial_q, s.params.r)
        assert (s.initial_q >= [-2, -1.5]).all() and (s.initial_q <= [1, 1.5]).all()


def test_start_rng_is_a_seed_sequence_child():
    expected = np.random.default_rng(np.random.SeedSequence(11).spawn(1)[0]).uniform(size=4)
    np.testing.assert_array_equal(start_rng(11).uniform(size=4), expected)


def test_lattice_start():
    s = parse_scenario(random_mapping(2, "lattice"))
    base_pts = lattice_points(9, Bounds(-2, 2, -2, 2), 1.0)
    assert np.abs(s.initial_q - base_pts).max() <= 0.1
    np.testing.assert_allclose(base_pts.mean(axis=0), [0.0, 0.0], atol=1e-12)
    d = np.linalg.norm(base_pts[:, None] - base_pts[None], axis=2)
    assert d[d > 0].min() == pytest.approx(1.0)
    np.testing.assert_array_equal(s.initial_q, parse_scenario(random_mapping(2, "lattice")).initial_q)


def test_random_start_avoids_obstacles():
    m = random_mapping(1)
    m["obstacles"] = {"circle": [{"center": [-0.5, 0.0], "radius": 0.6}]}
    s = parse_scenario(m)
    assert (s.obstacles.clearance(s.initial_q) > 0).all()


def test_random_start_gives_up():
    m = random_mapping(0)
    m["agents"]["region"] = {"xmin": -2, "xmax": 10, "ymin": -3, "ymax": 3}
    m["agents"]["max_attempts"] = 3
    raises(m, "agents.start", "3 attempts")


# ---------------------------------------------------------------------------------------------- errors


def test_negative_radius():
    m = base()
    m["obstacles"]["circle"] = [{"center": [5, 2], "radius": 1}, {"center": [6, 2], "radius": 1}]
    m["obstacles"]["circle"].append({"center": [7, 2], "radius": -1})
    raises(m, "obstacles.circle[2].radius", "must be > 0")


def test_operators_exceed_agents():
    m = base()
    m["control"]["operators"] = 5
    raises(m, "control.operators", "5 operators for 3 agents")


def test_goal_inside_obstacle():
    m = base()
    m["goal"]["position"] = [5.2, 0.1]
    raises(m, "goal.position", "inside obstacle obstacles.circle[0]")


def test_goal_outside_bounds():
    m = base()
    m["goal"]["position"] = [50, 0]
    raises(m, "world.bounds", "goal")


@pytest.mark.parametrize(
    ("section", "key", "field"),
    [
        ("agents", "colour", "agents.colour"),
        ("world", "gravity", "world.gravity"),
        ("control", "pilots", "control.pilots"),
        (None, "extra", "extra"),
    ],
)
def test_unknown_key(section, key, field):
    m = base()
    (m[section] if section else m)[key] = 1
    raises(m, field, "unknown key")


def test_unknown_key_in_array_of_tables():
    m = base()
    m["obstacles"]["circle"][0]["colour"] = "red"
    raises(m, "obstacles.circle[0].colour", "unknown key")


def test_unknown_param():
    m = base()
    m["params"] = {"c1_alhpa": 1.0}
    raises(m, "params.c1_alhpa", "unknown")


def test_bad_param_value():
    m = base()
    m["params"] = {"c1_alpha": -1.0}
    raises(m, "params.c1_alpha", "must be > 0")


@pytest.mark.parametrize(
    ("dt", "match"), [(0.1, "unstable"), (0.0, "must be > 0"), (-0.02, "> 0"), ("x", "number")]
)
def test_bad_dt(dt, match):
    m = base()
    m["world"]["dt"] = dt
    raises(m, "world.dt", match)


def test_comm_delay_multiple():
    m = base()
    m["world"]["comm_delay"] = 0.03
    raises(m, "world.comm_delay", "multiple")
    m["world"]["comm_delay"] = 0.06
    assert parse_scenario(m).delay_ticks == 3
    m["world"]["comm_delay"] = 0
    assert parse_scenario(m).delay_ticks == 0


def test_positions_count_mismatch():
    m = base()
    m["agents"]["count"] = 4
    raises(m, "agents.positions", "3 positions for count = 4")


def test_positions_inside_obstacle_and_outside_bounds():
    m = base()
    m["agents"]["positions"][2] = [5.0, 0.5]
    raises(m, "agents.positions[2]", "inside obstacle obstacles.circle[0]")
    m = base()
    m["agents"]["positions"][1] = [40.0, 1.0]
    raises(m, "agents.positions[1]", "outside world.bounds")


def test_wrong_types_and_structure():
    m = base()
    m["agents"]["count"] = 0
    raises(m, "agents.count", "must be >= 1")
    m = base()
    m["agents"]["count"] = 2.5
    raises(m, "agents.count", "integer")
    m = base()
    m["control"]["split"] = "yes"
    raises(m, "control.split", "true or false")
    m = base()
    m["control"]["pin_selection"] = "best"
    raises(m, "control.pin_selection", "one of")
    m = base()
    m["agents"]["region"] = {"xmin": 0, "xmax": 1, "ymin": 0, "ymax": 1}
    raises(m, "agents", "exactly one")
    m = base()
    m["obstacles"]["wall"] = [{"start": [1, 1], "end": [1, 1]}]
    raises(m, "obstacles.wall[0].end", "degenerate")
    m = base()
    m["goal"]["position"] = [1]
    raises(m, "goal.position", "point")
    m = base()
    del m["world"]["duration"]
    raises(m, "world.duration", "required")
    m = base()
    m["faults"] = {"agent": [{"id": 3, "at": 1.0}]}
    raises(m, "faults.agent[0].id", "no agent 3")


def test_toml_syntax_error(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("[agents]\ncount = 3\nregion = {xmin = \n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(str(path))
    assert info.value.field == str(path)
    assert "line 3" in str(info.value)


def test_error_pickles():
    import pickle

    err = pickle.loads(pickle.dumps(ScenarioError("a.b", "bad")))
    assert (err.field, str(err)) == ("a.b", "a.b: bad")


# -------------------------------------------------------------------------------- to_dict / replace


def full_mapping() -> dict:
    m = random_mapping(7)
    m["obstacles"]["wall"] = [{"start": [2, -2], "end": [2, -1]}]
    m["world"].update(dt=0.01, comm_delay=0.03, record_every=2)
    m["control"].update(gramian_horizon=4, pin_selection="random", split_debounce=0.25, informed=True)
    m["params"] = {"c1_gamma": 1.5, "gamma_form": "eq3"}
    m["faults"] = {"agent": [{"id": 4, "at": 1.5}, {"id": 1, "at": 0.5}]}
    m["waypoints"] = {"path": [[1, 0], [2, 0]], "origin": "centroid"}
    return m


@pytest.mark.parametrize("name", ["paper-navigation", "paper-pin-selection", "showcase-60", None])
def test_to_dict_round_trip(name):
    s = load_scenario(name) if name else parse_scenario(full_mapping(), "<test>")
    d = s.to_dict()
    text = json.dumps(d)
    back = parse_scenario(json.loads(text), "<json>")
    assert back == s
    np.testing.assert_array_equal(back.initial_q, s.initial_q)
    np.testing.assert_array_equal(back.initial_p, s.initial_p)
    assert back.params == s.params and back.obstacles == s.obstacles and back.faults == s.faults
    assert back.to_dict()["resolved"]["start"] == "explicit"
    # The re-parsed dict is identical except for the informational start/source.
    expected = json.loads(text)
    expected["resolved"].update(start="explicit", source="<json>")
    assert json.loads(json.dumps(back.to_dict())) == expected


def test_to_dict_is_complete():
    s = parse_scenario(full_mapping())
    d = s.to_dict()
    assert d["seed"] == 7 and len(d["agents"]["positions"]) == 9
    assert d["params"] == Params(c1_gamma=1.5, gamma_form="eq3").to_dict()
    assert d["world"]["comm_delay"] == pytest.approx(0.03) and d["resolved"]["delay_ticks"] == 3
    assert d["resolved"]["faults"] == [[1, 50], [4, 150]] and s.faults == ((1, 50), (4, 150))
    assert d["resolved"]["n_ticks"] == 200 and d["resolved"]["split_debounce_ticks"] == 25
    assert d["control"]["gramian_horizon"] == 4 and d["control"]["informed"] is True
    assert len(d["obstacles"]["circle"]) == 1 and len(d["obstacles"]["wall"]) == 1


def test_resolved_mismatch_detected():
    d = parse_scenario(base()).to_dict()
    d["resolved"]["n_ticks"] = 7
    raises(d, "resolved.n_ticks", "recorded 7")
    assert parse_scenario(d, overrides={"world.duration": 1.0}).n_ticks == 50


def test_scenario_is_frozen():
    s = parse_scenario(base())
    with pytest.raises(AttributeError):
        s.seed = 4  # type: ignore[misc]
    with pytest.raises(ValueError):
        s.initial_q[0, 0] = 1.0


def test_replace():
    s = parse_scenario(random_mapping(1), "<test>")
    t = s.replace(seed=2, duration=5.0, pin_selection="random")
    assert (t.seed, t.n_ticks, t.pin_selection, t.source) == (2, 250, "random", "<test>")
    assert not np.array_equal(t.initial_q, s.initial_q)  # a new seed redraws the random start
    assert is_connected(t.initial_q, t.params.r)
    assert s.replace(seed=1) == s
    u = s.replace(dt=0.01)
    assert (u.n_ticks, u.delay_ticks) == (200, 1)  # comm_delay defaults to dt
    v = s.replace(initial_q=s.initial_q + 0.1, params={"c1_alpha": 2.5}, faults=((0, 10),))
    assert v.start == "explicit" and v.params.c1_alpha == 2.5 and v.faults == ((0, 10),)
    np.testing.assert_allclose(v.initial_q, s.initial_q + 0.1)
    with pytest.raises(ScenarioError, match="control.operators"):
        s.replace(operators=10)
    with pytest.raises(TypeError):
        s.replace(colour="red")
    w = s.replace(obstacles=ObstacleSet(), explicit_waypoints=np.array([[0.0, 0.0], [3.0, 0.0]]))
    assert w.obstacles.n_circles == 0 and w.explicit_waypoints.shape == (2, 2)


def test_overrides_delete_and_merge():
    m = apply_overrides(
        base(), {"agents.positions": None, "agents.region": {"xmin": -1, "xmax": 1, "ymin": -1, "ymax": 1}}
    )
    assert "positions" not in m["agents"] and m["agents"]["count"] == 3
    original = base()
    snapshot = copy.deepcopy(original)
    s = parse_scenario(original, overrides={"control.operators": 2})
    assert s.operators == 2 and original == snapshot


def test_scenario_type():
    assert isinstance(parse_scenario(base()), Scenario)
