"""The obstacle-shape registry's built-in shapes: hand-checked lowerings, hostile entries named by field,
solid insides, round trips, and a rectangle that runs bit for bit like its four walls."""

import copy
import math

import numpy as np
import pytest

from pinswarm.engine import Engine
from pinswarm.engine.safety_figures import clearance_by_obstacle
from pinswarm.geometry import ObstacleSet
from pinswarm.planning.collision import CollisionChecker
from pinswarm.scenario import ScenarioError, parse_scenario
from pinswarm.scenario.model import json_schema, ranges_table
from pinswarm.shapes import OBSTACLE_SHAPES, ObstacleShape, primitives_mapping
from pinswarm.shapes.polygon import MAX_VERTICES

BASE = {
    "seed": 1,
    "agents": {"count": 4, "positions": [[0.0, 0.0], [0.8, 0.0], [0.0, 0.8], [0.8, 0.8]]},
    "world": {"bounds": {"xmin": -3.0, "xmax": 15.0, "ymin": -6.0, "ymax": 6.0}, "duration": 1.0},
    "goal": {"position": [12.0, 0.0]},
}
L_SHAPE = [[4, -2], [8, -2], [8, 2], [6, 2], [6, 0], [4, 0]]  # not convex: the notch is (4..6, 0..2)


def scenario(**obstacles):
    return parse_scenario({**copy.deepcopy(BASE), "obstacles": obstacles})


def errors(**obstacles) -> dict:
    with pytest.raises(ScenarioError) as info:
        scenario(**obstacles)
    return dict(info.value.errors)


def edges(s):
    return [(w.start, w.end) for w in s.obstacles.walls]


def test_builtins_registered_in_order():
    assert OBSTACLE_SHAPES.names()[:5] == ("circle", "wall", "polygon", "polyline", "rectangle")


def test_rectangle_lowers_to_its_four_walls_and_a_solid_area():
    s = scenario(rectangle=[{"center": [5, 0], "size": [2, 1]}])
    corners = [(4.0, -0.5), (6.0, -0.5), (6.0, 0.5), (4.0, 0.5)]
    assert edges(s) == list(zip(corners, corners[1:] + corners[:1], strict=True))
    assert s.obstacles.areas == (tuple(corners),) and s.obstacles.n_circles == 0


def test_rectangle_turned_a_right_angle_is_exact():
    s = scenario(rectangle=[{"center": [5, 0], "size": [2, 1], "angle": 90}])
    assert s.obstacles.areas == (((5.5, -1.0), (5.5, 1.0), (4.5, 1.0), (4.5, -1.0)),)


def test_rectangle_turned_30_degrees():
    (a,) = scenario(rectangle=[{"center": [5, 0], "size": [2, 0.5], "angle": 30}]).obstacles.areas
    c, s = math.cos(math.pi / 6), 0.5
    expected = [
        (5 + u * c - v * s, u * s + v * c) for u, v in ((-1, -0.25), (1, -0.25), (1, 0.25), (-1, 0.25))
    ]
    np.testing.assert_allclose(a, expected, rtol=0, atol=1e-15)


def test_polygon_lowers_to_its_closed_outline():
    s = scenario(polygon=[{"vertices": L_SHAPE}])
    pts = [tuple(map(float, v)) for v in L_SHAPE]
    assert edges(s) == list(zip(pts, pts[1:] + pts[:1], strict=True))
    closed = scenario(polygon=[{"vertices": [*L_SHAPE, L_SHAPE[0]]}])  # a repeated first vertex is dropped
    assert closed.obstacles == s.obstacles


def test_polyline_is_walls_only():
    s = scenario(polyline=[{"vertices": [[4, -2], [6, -2], [6, 2]]}])
    assert edges(s) == [((4.0, -2.0), (6.0, -2.0)), ((6.0, -2.0), (6.0, 2.0))] and s.obstacles.areas == ()


def test_shapes_come_after_the_primitives_in_registry_order():
    s = scenario(
        rectangle=[{"center": [5, 3], "size": [1, 1]}],
        wall=[{"start": [9, -1], "end": [9, 1]}],
        circle=[{"center": [5, -3], "radius": 1}],
    )
    assert edges(s)[0] == ((9.0, -1.0), (9.0, 1.0)) and len(edges(s)) == 5  # the wall, then the box's four


def test_inside_a_non_convex_polygon():
    s = scenario(polygon=[{"vertices": L_SHAPE}])
    pts = np.array([[5.0, -1.0], [7.0, 1.0], [5.0, 1.0], [3.0, 0.0], [9.0, 0.0]])
    assert s.obstacles.inside_area(pts)[:, 0].tolist() == [True, True, False, False, False]
    clearance = s.obstacles.clearance(pts)
    np.testing.assert_allclose(clearance, [-1.0, -1.0, 1.0, 1.0, 1.0])
    np.testing.assert_array_equal(clearance_by_obstacle(pts, s.obstacles)[0], clearance)  # the run figures
    checker = CollisionChecker(s.obstacles, s.bounds, 0.1)
    assert checker.points_valid(pts).tolist() == [False, False, True, True, True]
    assert [checker.point_valid(p) for p in pts] == [False, False, True, True, True]


def test_points_inside_a_solid_shape_are_refused_by_name():
    spec = copy.deepcopy(BASE)
    spec["agents"]["positions"][3] = [5.0, -1.0]
    spec["obstacles"] = {
        "polygon": [{"vertices": L_SHAPE}],
        "rectangle": [{"center": [12, 0], "size": [1, 1]}],
    }
    with pytest.raises(ScenarioError) as info:
        parse_scenario(spec)
    errs = dict(info.value.errors)
    assert errs["agents.positions[3]"] == "inside obstacle obstacles.polygon[0]"
    assert errs["goal.position"] == "inside obstacle obstacles.rectangle[0]"


def test_a_closed_polyline_is_a_room_agents_may_be_inside():
    room = [[-1, -1], [2, -1], [2, 2], [-1, 2], [-1, -1]]
    s = scenario(polyline=[{"vertices": room}])
    assert s.obstacles.n_walls == 4 and (s.obstacles.clearance(s.initial_q) > 0).all()


def test_random_start_never_inside_a_polygon():
    spec = copy.deepcopy(BASE)
    spec["agents"] = {"count": 30, "region": {"xmin": 3.0, "xmax": 9.0, "ymin": -3.0, "ymax": 3.0}}
    spec["obstacles"] = {"polygon": [{"vertices": [[5, -1], [7, -1], [7, 1], [5, 1]]}]}
    spec["params"] = {"r": 2.5}
    s = parse_scenario(spec)
    assert not s.obstacles.inside_area(s.initial_q).any() and (s.obstacles.clearance(s.initial_q) > 0).all()


@pytest.mark.parametrize(
    "obstacles, field, words",
    [
        ({"polygon": [{"vertices": [[4, 0], [5, 1], [6, 2]]}]}, "obstacles.polygon[0].vertices", "no area"),
        (
            {"polygon": [{"vertices": [[4, 0], [5, 0], [5, 0], [5, 1]]}]},
            "obstacles.polygon[0].vertices[2]",
            "zero-length",
        ),
        (
            {"polygon": [{"vertices": [[4, 0], [6, 2], [6, 0], [4, 2]]}]},
            "obstacles.polygon[0].vertices",
            "crosses itself",
        ),
        (
            {"polygon": [{"vertices": [[4, 0], [6, 0], [6, 2], [5, 0]]}]},
            "obstacles.polygon[0].vertices",
            "crosses itself",
        ),
        (
            {"polygon": [{"vertices": [[4, 0], [6, 0], [4, 0]]}]},
            "obstacles.polygon[0].vertices",
            "at least 3",
        ),
        ({"polygon": [{"vertices": [[4, 0], [6, 0]]}]}, "obstacles.polygon[0].vertices", "at least 3"),
        (
            {"polygon": [{"vertices": [[4, float("nan")], [6, 0], [5, 1]]}]},
            "obstacles.polygon[0].vertices[0][1]",
            "finite",
        ),
        (
            {"polygon": [{"vertices": [[4, 0], [6, 0], [5, "1"]]}]},
            "obstacles.polygon[0].vertices[2][1]",
            "number",
        ),
        (
            {"polygon": [{"vertices": [[4, 0], [6, 0], [5, 1]], "filled": True}]},
            "obstacles.polygon[0].filled",
            "unknown key",
        ),
        ({"polygon": [{}]}, "obstacles.polygon[0].vertices", "required"),
        (
            {
                "polygon": [
                    {"vertices": [[math.cos(t), math.sin(t)] for t in np.linspace(0, 6, MAX_VERTICES + 1)]}
                ]
            },
            "obstacles.polygon[0].vertices",
            f"at most {MAX_VERTICES}",
        ),
        ({"rectangle": [{"center": [5, 0], "size": [0, 1]}]}, "obstacles.rectangle[0].size[0]", "> 0"),
        ({"rectangle": [{"center": [5, 0], "size": [1, -2]}]}, "obstacles.rectangle[0].size[1]", "> 0"),
        ({"rectangle": [{"center": [5, 0], "size": [1]}]}, "obstacles.rectangle[0].size", "at least 2"),
        (
            {"rectangle": [{"center": [5, 0], "size": [1, 1], "angle": float("inf")}]},
            "obstacles.rectangle[0].angle",
            "finite",
        ),
        (
            {"rectangle": [{"center": [9e5, 0], "size": [4e5, 1]}]},
            "obstacles.rectangle[0].size",
            "coordinate range",
        ),
        (
            {"rectangle": [{"centre": [5, 0], "size": [1, 1]}]},
            "obstacles.rectangle[0].centre",
            "did you mean 'center'",
        ),
        ({"polyline": [{"vertices": [[4, 0], [4, 0]]}]}, "obstacles.polyline[0].vertices[1]", "zero-length"),
        ({"wall": [{"start": [4, 0], "end": [4, 0]}]}, "obstacles.wall[0].end", "degenerate wall"),
        ({"hexagon": [{"center": [4, 0]}]}, "obstacles.hexagon", "unknown key"),
        ({"polygon": {"vertices": [[4, 0], [6, 0], [5, 1]]}}, "obstacles.polygon", "array"),
    ],
)
def test_hostile_entries_are_named_by_field(obstacles, field, words):
    errs = errors(**obstacles)
    assert field in errs, errs
    assert words in errs[field], errs[field]


def test_every_bad_entry_is_reported_at_once():
    errs = errors(
        polygon=[{"vertices": [[4, 0], [5, 1], [6, 2]]}, {"vertices": [[4, 0], [6, 2], [6, 0], [4, 2]]}],
        wall=[{"start": [4, 0], "end": [4, 0]}],
    )
    assert {"obstacles.polygon[0].vertices", "obstacles.polygon[1].vertices", "obstacles.wall[0].end"} <= set(
        errs
    )


def test_too_many_primitives_in_all():
    boxes = [{"center": [4 + 0.001 * i, 0], "size": [1e-4, 1e-4]} for i in range(5001)]
    assert "above 20000" in errors(rectangle=boxes)["obstacles"]


def test_round_trip_keeps_the_shapes_as_written():
    s = scenario(
        circle=[{"center": [5, 4], "radius": 1}],
        rectangle=[{"center": [5, 0], "size": [2, 1], "angle": 15}],
        polygon=[{"vertices": L_SHAPE}],
    )
    d = s.to_dict()
    assert list(d["obstacles"]) == ["circle", "wall", "polygon", "rectangle"]
    assert d["obstacles"]["rectangle"] == [{"center": [5.0, 0.0], "size": [2.0, 1.0], "angle": 15.0}]
    again = parse_scenario(d)
    assert again == s and again.obstacles == s.obstacles


def test_primitive_only_scenarios_write_what_they_always_wrote():
    d = scenario(circle=[{"center": [5, 4], "radius": 1}]).to_dict()["obstacles"]
    assert d == {"circle": [{"center": [5.0, 4.0], "radius": 1.0}], "wall": []}


def test_replace_with_an_obstacle_set_keeps_areas_solid():
    s = scenario(polygon=[{"vertices": L_SHAPE}], wall=[{"start": [10, -1], "end": [10, 1]}])
    base = scenario()
    r = base.replace(obstacles=s.obstacles)
    assert r.obstacles == s.obstacles
    assert len(r.to_dict()["obstacles"]["wall"]) == 1 and len(r.to_dict()["obstacles"]["polygon"]) == 1
    assert base.replace(obstacles={"rectangle": [{"center": [5, 0], "size": [1, 1]}]}).obstacles.n_areas == 1


def test_primitives_mapping_is_what_drawings_get():
    m = primitives_mapping(scenario(rectangle=[{"center": [5, 0], "size": [2, 1]}]).to_dict()["obstacles"])
    assert (
        m["circle"] == []
        and len(m["wall"]) == 4
        and m["area"] == [[[4, -0.5], [6, -0.5], [6, 0.5], [4, 0.5]]]
    )


def test_a_rectangle_runs_bit_for_bit_like_its_four_walls():
    """The kernels (beta-agents, safety rows, sight) see the same primitives. Explicit waypoints: the
    planner alone also reads the area (it refuses samples inside it), so planned paths may differ."""

    def run(**obstacles):
        spec = {
            **copy.deepcopy(BASE),
            "obstacles": obstacles,
            "waypoints": {"path": [[2.5, 2.0], [12.0, 0.0]]},
        }
        spec["world"]["duration"] = 3.0
        sc = parse_scenario(spec)
        return sc, Engine(sc).run().arrays

    box, a = run(rectangle=[{"center": [1.6, 0.4], "size": [0.6, 2]}])
    plain, b = run(wall=[{"start": list(u), "end": list(v)} for u, v in edges(box)])
    assert plain.obstacles.walls == box.obstacles.walls and box.obstacles.n_areas == 1
    assert set(a) == set(b)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert (box.obstacles.clearance(a["q"].reshape(-1, 2)) < box.params.r_prime).any()  # it was in reach


def test_schema_and_docs_table_list_every_shape():
    props = json_schema()["$defs"]["Obstacles"]["properties"]
    assert {"circle", "wall", "polygon", "polyline", "rectangle"} <= set(props)
    table = ranges_table()
    assert "`obstacles.rectangle[].angle`" in table and "`obstacles.polygon[].vertices`" in table


def test_a_name_taken_by_other_code_is_refused():
    from pinswarm.registry import RegistryError

    with pytest.raises(RegistryError, match="already registered"):
        OBSTACLE_SHAPES.register(ObstacleShape("polygon", dict, lambda e: None))


def test_the_kernels_see_an_empty_set_unchanged():
    empty = ObstacleSet()
    assert empty.n_areas == 0 and empty.clearance([[0.0, 0.0]])[0] == np.inf


def test_a_plugin_lowering_that_breaks_the_rules_is_named_not_a_traceback():
    from pinswarm.geometry import Wall
    from pinswarm.scenario.model import Point, Table
    from pinswarm.shapes import Lowered

    class Spot(Table):
        at: Point

    cases = {
        "bad_area": lambda e: Lowered(walls=(Wall((4, 0), (5, 0)),), areas=(((4, 0), (5, 0), (5, 1)),)),
        "zero_wall": lambda e: Lowered(walls=(Wall(tuple(e.at), tuple(e.at)),)),
        "raises": lambda e: 1 / 0,
        "not_lowered": lambda e: [],
    }
    for name, lower in cases.items():
        OBSTACLE_SHAPES.register(ObstacleShape(f"test_{name}", Spot, lower))
    try:
        errs = errors(**{f"test_{name}": [{"at": [4, 0]}] for name in cases})
        assert "is not one of its walls" in errs["obstacles.test_bad_area[0]"]
        assert "zero-length wall" in errs["obstacles.test_zero_wall[0]"]
        assert "ZeroDivisionError" in errs["obstacles.test_raises[0]"]
        assert "not Lowered" in errs["obstacles.test_not_lowered[0]"]
    finally:
        for name in cases:
            OBSTACLE_SHAPES._entries.pop(f"test_{name}")


def test_the_docs_example_is_valid_and_lowers_as_it_says():
    import re
    import tomllib
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "docs" / "obstacle-shapes.md").read_text()
    example = tomllib.loads(re.search(r"```toml\n(.*?)```", text, re.S).group(1))
    spec = copy.deepcopy(BASE)
    spec["world"]["bounds"] = {"xmin": -3.0, "xmax": 40.0, "ymin": -8.0, "ymax": 8.0}
    spec["goal"]["position"] = [38.0, 0.0]
    s = parse_scenario({**spec, "obstacles": example["obstacles"]})
    assert s.obstacles.n_walls == 4 + 6 + 3 and s.obstacles.n_areas == 2  # box, L, U trap (open)


def test_batched_runs_of_shaped_maps_equal_alone_runs():
    from pinswarm.engine.batched import BatchedEngine

    maps = [
        {"rectangle": [{"center": [3.0, 0.4], "size": [0.8, 3.0], "angle": 20}]},
        {"polygon": [{"vertices": [[2.4, -1.0], [3.4, -1.0], [3.4, 2.0], [2.9, 0.4]]}]},
        {
            "polyline": [{"vertices": [[2.5, -1.5], [2.5, 2.5], [4.0, 2.5]]}],
            "circle": [{"center": [4, -2], "radius": 1}],
        },
    ]
    scenarios = []
    for obstacles in maps:
        spec = {**copy.deepcopy(BASE), "obstacles": obstacles}
        spec["world"]["duration"] = 4.0
        scenarios.append(parse_scenario(spec))
    alone = [Engine(sc).run() for sc in scenarios]
    batched = BatchedEngine(scenarios).run()
    for a, b in zip(alone, batched, strict=True):
        assert sorted(a.arrays) == sorted(b.arrays) and a.events == b.events
        for key in a.arrays:
            np.testing.assert_array_equal(a.arrays[key], b.arrays[key], err_msg=key)
