"""The gateway's map of a scenario with filled shapes: the lowered walls, the areas to fill, and goals
inside a filled shape refused like goals inside a circle."""

from pathlib import Path

import pytest

from pinswarm.gateway.missions import ApiError, build_scenario, check_point, map_info
from pinswarm.gateway.models import MissionCreate

from .conftest import ADMIN, CHROMIUM, WAIT_SCALE, start_mission

SCENARIO = {
    "agents": {"count": 4, "positions": [[1, 1], [1.9, 1], [1, 1.9], [1.9, 1.9]]},
    "world": {"bounds": {"xmin": 0, "xmax": 20, "ymin": 0, "ymax": 10}, "duration": 1},
    "goal": {"position": [18, 8]},
    "obstacles": {
        "rectangle": [{"center": [8, 5], "size": [4, 2], "angle": 90}],
        "polygon": [{"vertices": [[12, 2], [16, 2], [14, 6]]}],
    },
}


def test_map_has_the_lowered_walls_and_the_areas():
    sc = build_scenario(MissionCreate(scenario=SCENARIO))
    info = map_info(sc)
    assert len(info.walls) == 7 and info.circles == []
    assert info.areas == [[[12, 2], [16, 2], [14, 6]], [[9, 3], [9, 7], [7, 7], [7, 3]]]


@pytest.mark.parametrize("point", [(8, 5), (14, 3)])
def test_a_goal_inside_a_filled_shape_is_refused(point):
    sc = build_scenario(MissionCreate(scenario=SCENARIO))
    with pytest.raises(ApiError) as exc:
        check_point(sc, *point)
    assert exc.value.status == 422 and "inside an obstacle" in str(exc.value.detail)


def test_an_inline_scenario_with_a_bad_shape_is_a_422_naming_the_field():
    bad = {**SCENARIO, "obstacles": {"polygon": [{"vertices": [[12, 2], [16, 2], [14, 2]]}]}}
    with pytest.raises(ApiError) as exc:
        build_scenario(MissionCreate(scenario=bad))
    assert exc.value.status == 422 and "obstacles.polygon[0].vertices" in str(exc.value.detail)


@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian's chromium is not installed")
def test_the_page_fills_a_filled_shape(gateway, browser):
    m = start_mission(
        gateway, scenario={**SCENARIO, "world": {**SCENARIO["world"], "duration": 30}}, id="shapes"
    )
    page = browser.new_page(viewport={"width": 1400, "height": 820})
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"{gateway.url}/?mission={m.id}#token={ADMIN}")
    page.wait_for_function(
        "() => document.getElementById('map').dataset.agents === '4'", timeout=20_000 * WAIT_SCALE
    )

    def pixel(x, y):
        return page.evaluate(
            f"""() => {{
              const S = window.pinswarm, c = document.getElementById('map');
              const [x, y] = S.toScreen({x}, {y});
              return Array.from(c.getContext('2d').getImageData(Math.round(x * S.view.dpr),
                                Math.round(y * S.view.dpr), 1, 1).data);
            }}"""
        )

    fill = [0xCF, 0xD5, 0xDE, 255]
    assert pixel(8, 5) == fill and pixel(14, 3.5) == fill  # inside the rectangle, inside the triangle
    assert pixel(11, 8) != fill  # open map
    assert errors == []
    page.close()
