"""The mission page in real Chromium against a real gateway and mission: what a controller sees and does.

Checked by what the page shows (DOM state, canvas pixels and the counters the drawing code leaves on the
canvas), never by pixel comparison. Screenshots go to PINSWARM_SCREENSHOT_DIR when it is set.
"""

from __future__ import annotations

import json
import math
import os
import shutil
from pathlib import Path

import httpx
import pytest

from .conftest import ADMIN, CHROMIUM, WAIT_SCALE, wait_for
from .test_browser import free_point

pytestmark = pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian's chromium is not installed")
W, H = 1280, 800


def shot(page, tmp_path: Path, name: str) -> Path:
    path = tmp_path / name
    page.screenshot(path=str(path))
    if os.environ.get("PINSWARM_SCREENSHOT_DIR"):
        shutil.copy(path, Path(os.environ["PINSWARM_SCREENSHOT_DIR"]) / name)
    return path


@pytest.fixture
def page(gateway, mission, browser):
    pg = browser.new_page(viewport={"width": W, "height": H})
    pg.errors = []
    pg.on("pageerror", lambda e: pg.errors.append(str(e)))
    pg.goto(f"{gateway.url}/?mission=main#token={ADMIN}")
    pg.wait_for_function(
        "() => document.getElementById('map').dataset.agents === '10'", timeout=20_000 * WAIT_SCALE
    )
    yield pg
    assert pg.errors == []
    pg.close()


def canvas_pixel(page, x: float, y: float) -> list[int]:
    return page.evaluate(
        """([x, y]) => {
          const c = document.getElementById('map'), d = window.pinswarm.view.dpr;
          return Array.from(c.getContext('2d').getImageData(Math.round(x * d), Math.round(y * d), 1, 1).data);
        }""",
        [x, y],
    )


def test_layout_holds_at_1280_and_the_plots_fill(page, tmp_path):
    # One header row, nothing wider than the window, a map of useful size beside the side panels.
    box = page.evaluate(
        """() => {
          const r = (id) => document.querySelector(id).getBoundingClientRect();
          return {header: r('header').height, page: document.documentElement.scrollWidth,
                  map: [r('#map').width, r('#map').height], aside: r('aside').left, plots: r('.plots').bottom,
                  token: r('#token').right};
        }"""
    )
    assert box["header"] < 60 and box["page"] <= W and box["token"] <= W, box
    assert box["map"][0] > 600 and box["map"][1] > 300 and box["aside"] >= box["map"][0], box
    assert box["plots"] <= H, box
    # The four plots get the sampled history (a point per sample) and the threshold line's caption.
    page.wait_for_function(
        "() => ['plot-conn', 'plot-track', 'plot-safe', 'plot-rate'].every("
        "(id) => Number(document.getElementById(id).dataset.points) >= 5)",
        timeout=15_000 * WAIT_SCALE,
    )
    assert "/ 0.4" in page.locator("#p-conn").inner_text()
    h = page.evaluate("window.pinswarm.hist")
    assert h["d_safe"] == 0.3 and len(h["tick"]) == len(h["min_separation"]) >= 5
    assert all(b > a for a, b in zip(h["tick"], h["tick"][1:], strict=False))
    assert min(v for v in h["min_separation"] if v is not None) >= 0.3 - 1e-6  # the safe default holds
    # Metrics and tick agree: no "—" tick while the metrics are filled in.
    page.wait_for_function(
        "() => document.getElementById('k-rate').textContent !== '—'", timeout=5_000 * WAIT_SCALE
    )
    assert page.locator("#m-tick").inner_text() != "—"
    # Trails are drawn behind the agents once a few states are in.
    page.wait_for_function(
        "() => Number(document.getElementById('map').dataset.trail) >= 10", timeout=10_000 * WAIT_SCALE
    )
    assert shot(page, tmp_path, "mission-page-1280.png").stat().st_size > 20_000


def test_zoom_and_pan_move_the_view(page):
    a0 = page.evaluate("(() => { const a = window.pinswarm.state.agents[0]; return a.q; })()")
    before = page.evaluate(f"window.pinswarm.toScreen({a0[0]}, {a0[1]})")
    s0 = page.evaluate("window.pinswarm.view.s")
    page.click("#zoom-in")
    assert page.evaluate("window.pinswarm.view.s") == pytest.approx(s0 * 1.4)
    # Wheel zoom about the pointer keeps the world point under it in place.
    left, top = page.evaluate(
        "(() => { const r = document.getElementById('map').getBoundingClientRect();"
        " return [r.left, r.top]; })()"
    )
    world_under = f"window.pinswarm.toWorld({400 - left}, {300 - top})"
    page.mouse.move(400, 300)
    under = page.evaluate(world_under)
    page.mouse.wheel(0, -300)
    page.wait_for_function(f"() => window.pinswarm.view.s > {s0 * 1.45}", timeout=5_000 * WAIT_SCALE)
    assert math.dist(under, page.evaluate(world_under)) < 1e-6
    # Drag pans by the mouse's offset; it does not send a goal.
    ox = page.evaluate("window.pinswarm.view.ox")
    page.mouse.move(500, 400)
    page.mouse.down()
    page.mouse.move(560, 420, steps=6)
    page.mouse.up()
    assert page.evaluate("window.pinswarm.view.ox") == pytest.approx(ox + 60, abs=1.5)
    assert page.evaluate("window.pinswarm.lastGoal") is None and page.locator("#confirm").is_hidden()
    page.click("#zoom-fit")
    assert page.evaluate("window.pinswarm.view.s") == pytest.approx(s0)
    assert page.evaluate(f"window.pinswarm.toScreen({a0[0]}, {a0[1]})") == pytest.approx(before, abs=1e-6)


def test_a_click_outside_the_map_is_refused_with_a_message(page):
    # The top-left corner of the canvas lies in the padding around the map: outside the bounds.
    x, y = page.evaluate("window.pinswarm.toWorld(6, 6)")
    assert x < 0 or y > 14
    page.locator("#map").click(position={"x": 6, "y": 6})
    toast = page.locator("#toast")
    page.wait_for_function(
        "() => document.getElementById('toast').dataset.kind === 'error'", timeout=3_000 * WAIT_SCALE
    )
    assert "outside the map" in toast.inner_text() and "x 0…30 m" in toast.inner_text()
    assert page.evaluate("window.pinswarm.lastGoal") is None and page.locator("#confirm").is_hidden()


def test_a_whole_swarm_goal_asks_first(page, admin):
    st, info = admin.state("main"), admin.mission("main")
    x, y = free_point(st, info, [(20.0, 13.0), (26.0, 2.0), (8.0, 1.5), (2.0, 12.5), (15.0, 1.0)])
    assert page.locator("#goal-target").input_value() == "all"
    sx, sy = page.evaluate(f"window.pinswarm.toScreen({x}, {y})")
    page.locator("#map").click(position={"x": sx, "y": sy})
    confirm = page.locator("#confirm")
    assert confirm.is_visible() and "whole swarm (10 agents)" in confirm.inner_text()
    page.click("#confirm-no")
    assert confirm.is_hidden() and page.evaluate("window.pinswarm.lastGoal") is None
    goals_before = [g.goal for g in admin.state("main").groups]
    page.locator("#map").click(position={"x": sx, "y": sy})
    page.click("#confirm-yes")
    page.wait_for_function("() => window.pinswarm.lastGoal !== null", timeout=10_000 * WAIT_SCALE)
    goal = page.evaluate("window.pinswarm.lastGoal")
    assert goal["group"] is None and math.dist(goal["goal"], (x, y)) < 0.05

    def every_group_has_it():
        s = admin.state("main")
        return s.tick > goal["effective_tick"] and all(
            math.dist(g.goal, goal["goal"]) < 1e-9 for g in s.groups
        )

    wait_for(every_group_has_it, 15, "the whole-swarm goal in every group")
    assert goals_before  # there were groups to re-target


def test_scrubbing_replays_the_recorded_past(page, gateway, tmp_path):
    page.wait_for_function(
        "() => window.pinswarm.hist && window.pinswarm.hist.tick.length >= 20", timeout=20_000
    )
    live_tick = page.evaluate("window.pinswarm.state.tick")
    # Drag the timeline to the first quarter of the history.
    page.evaluate(
        """() => { const s = document.getElementById('scrub');
                   s.value = String(Math.floor(Number(s.max) / 4)); s.dispatchEvent(new Event('input')); }"""
    )
    page.wait_for_function(
        "() => window.pinswarm.frame !== null && document.getElementById('map').dataset.mode === 'replay'",
        timeout=5_000 * WAIT_SCALE,
    )
    page.wait_for_function(
        "() => document.getElementById('map').dataset.agents === '10'", timeout=5_000 * WAIT_SCALE
    )
    frame = page.evaluate("window.pinswarm.frame")
    assert frame["tick"] < live_tick and len(frame["q"]) == 10
    assert (
        page.locator("#replay").is_visible()
        and f"tick {frame['tick']}" in page.locator("#replay").inner_text()
    )
    # The canvas shows the recorded positions: the pixel under a recorded agent is its group's colour.
    a = next(i for i, p in enumerate(frame["pin"]) if not p)
    rgba = canvas_pixel(
        page, *page.evaluate(f"window.pinswarm.toScreen({frame['q'][a][0]}, {frame['q'][a][1]})")
    )
    assert rgba[3] == 255 and max(rgba[:3]) - min(rgba[:3]) > 40, rgba
    # The page shows what the history endpoint recorded for that tick.
    r = httpx.get(f"{gateway.url}/api/v1/missions/main/history/frame", params={"tick": frame["tick"]})
    assert r.status_code == 200 and r.json()["q"] == frame["q"]
    shot(page, tmp_path, "mission-page-replay.png")
    # No goals while replaying; "live" returns to the live state.
    page.locator("#map").click(position={"x": 300, "y": 300})
    page.wait_for_function(
        "() => document.getElementById('toast').dataset.kind === 'error'", timeout=3_000 * WAIT_SCALE
    )
    assert "Replaying" in page.locator("#toast").inner_text()
    page.click("#live")
    page.wait_for_function(
        "() => document.getElementById('map').dataset.mode === 'live'", timeout=3_000 * WAIT_SCALE
    )
    assert page.evaluate("window.pinswarm.frame") is None


BOXED = """
seed = 3

[scenario]
name = "boxed-goal"
description = "The goal sits inside a closed square of walls: there is no route to it."

[agents]
count = 6
region = { xmin = 1.0, xmax = 4.0, ymin = 3.0, ymax = 6.0 }

[world]
bounds = { xmin = 0.0, xmax = 24.0, ymin = 0.0, ymax = 10.0 }
duration = 30.0

[goal]
position = [18.0, 5.0]

[control]
operators = 1
# A fifth of the default samples: the first plan (no route: every sample drawn) must answer within the
# world's 10 s wait for tick 0's references even on a starved machine.
planner_max_iterations = 4000
""" + "".join(
    f"\n[[obstacles.wall]]\nstart = [{a[0]}, {a[1]}]\nend = [{b[0]}, {b[1]}]\n"
    for a, b in [((15, 2), (21, 2)), ((21, 2), (21, 8)), ((21, 8), (15, 8)), ((15, 8), (15, 2))]
)


def test_start_form_uploads_a_scenario_shows_progress_and_a_group_with_no_route(
    logged_gateway, browser, tmp_path
):
    gw = logged_gateway
    page = browser.new_page(viewport={"width": W, "height": H})
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"{gw.url}/#token={ADMIN}")
    page.click("#new-mission-open")
    assert page.locator("#new-mission").is_visible()
    # A broken file: the schema's message, with its line, in the form; nothing is started.
    bad = tmp_path / "broken.toml"
    bad.write_text(BOXED.replace("count = 6", "count = six"))
    page.set_input_files("#scenario-file", str(bad))
    page.wait_for_function(
        "() => document.getElementById('form-error').textContent !== ''", timeout=10_000 * WAIT_SCALE
    )
    assert "TOML syntax error" in page.locator("#form-error").inner_text()
    assert "line" in page.locator("#form-error").inner_text()
    good = tmp_path / "boxed.toml"
    good.write_text(BOXED)
    page.set_input_files("#scenario-file", str(good))
    page.wait_for_function(
        "() => document.getElementById('file-info').textContent !== ''", timeout=10_000 * WAIT_SCALE
    )
    assert page.locator("#file-info").inner_text() == "boxed-goal: 6 agents, 1 operator, 30 s"
    assert page.locator("#form-error").inner_text() == ""
    page.fill("#f-seed", "7")
    page.fill("#f-duration", "40")
    page.fill("#f-apc", "3")
    page.fill("#f-id", "boxed")
    # Watch the progress indicator from the click on.
    page.evaluate(
        """() => { window.__progress = [];
          new MutationObserver(() => { const p = document.getElementById('progress');
            if (!p.hidden) window.__progress.push(document.getElementById('progress-text').textContent); })
          .observe(document.getElementById('progress'), {subtree: true, childList: true, attributes: true,
                                                          characterData: true}); }"""
    )
    page.click("#new-mission-submit")
    assert page.locator("#progress").is_visible()
    page.wait_for_function(
        "() => document.getElementById('map').dataset.agents === '6'", timeout=90_000 * WAIT_SCALE
    )
    page.wait_for_function("() => document.getElementById('progress').hidden", timeout=5_000 * WAIT_SCALE)
    seen = page.evaluate("window.__progress")
    assert seen and seen[0].startswith("Starting"), seen
    assert any("services up" in s for s in seen), seen
    # The request carried the form's fields.
    record = json.loads((gw.data / "boxed" / "mission.json").read_text())
    req = record["request"]
    assert (req["seed"], req["duration"], req["agents_per_process"]) == (7, 40.0, 3)
    assert req["scenario"]["scenario"]["name"] == "boxed-goal" and record["mission"]["processes"] == 5
    assert page.locator("#m-scenario").inner_text() == "boxed-goal"
    # The operator finds no route into the box: the group says so.
    page.wait_for_function(
        "() => Array.from(document.querySelectorAll('#groups .gstatus'))"
        ".some((e) => e.textContent === 'no route')",
        timeout=30_000 * WAIT_SCALE,
    )
    page.wait_for_function(
        "() => document.getElementById('events').innerText.includes('no_route')", timeout=30_000 * WAIT_SCALE
    )
    shot(page, tmp_path, "mission-page-no-route.png")
    assert errors == []
    page.close()
    with gw.client() as c:
        c.stop_mission("boxed")
