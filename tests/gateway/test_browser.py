"""The web page in real Chromium (Debian's /usr/bin/chromium driven by Python playwright; no download)."""

from __future__ import annotations

import math
import os
import shutil
import time
from pathlib import Path

import pytest

from .conftest import ADMIN, CHROMIUM, WAIT_SCALE, wait_for

pytestmark = pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian's chromium is not installed")


def free_point(state, info, candidates):
    """A candidate goal at least 2 m from every agent and clear of the obstacles by r' + 0.3 m."""
    for x, y in candidates:
        if all(math.dist((x, y), a.q) > 2.0 for a in state.agents) and all(
            math.dist((x, y), c.center) > c.radius + info.map.r_prime + 0.3 for c in info.map.circles
        ):
            return x, y
    raise AssertionError("no free point for the click")


def test_page_draws_the_mission_and_a_click_sets_a_goal(gateway, mission, admin, browser, tmp_path):
    page = browser.new_page(viewport={"width": 1400, "height": 820})
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"{gateway.url}/?mission=main#token={ADMIN}")
    # Functions, not expressions: the page's CSP forbids eval, which playwright uses for a bare expression.
    page.wait_for_function(
        "() => document.getElementById('map').dataset.agents === '10'", timeout=20_000 * WAIT_SCALE
    )
    # The canvas really holds the agents: the pixel under agent 0 is its group's colour, not the map's.
    rgba = page.evaluate(
        """() => {
          const S = window.pinswarm, c = document.getElementById('map');
          const a = S.state.agents.find((x) => !x.pin);
          const [x, y] = S.toScreen(a.q[0], a.q[1]);
          const px = Math.round(x * S.view.dpr), py = Math.round(y * S.view.dpr);
          return Array.from(c.getContext('2d').getImageData(px, py, 1, 1).data);
        }"""
    )
    assert rgba[3] == 255 and max(rgba[:3]) - min(rgba[:3]) > 40, rgba  # a saturated colour
    assert page.locator("#groups tbody tr").count() >= 1
    assert page.locator("#status").inner_text() in ("running", "paused")

    page.select_option("#goal-target", "0")
    st = admin.state("main")
    x, y = free_point(
        st, admin.mission("main"), [(20.0, 13.0), (26.0, 2.0), (8.0, 1.5), (2.0, 12.5), (15.0, 1.0)]
    )
    sx, sy = page.evaluate(f"window.pinswarm.toScreen({x}, {y})")
    page.locator("#map").click(position={"x": sx, "y": sy})  # a group target: no confirmation
    page.wait_for_function("() => window.pinswarm.lastGoal !== null", timeout=10_000 * WAIT_SCALE)
    goal = page.evaluate("window.pinswarm.lastGoal")
    assert goal["group"] == 0 and math.dist(goal["goal"], (x, y)) < 0.05

    def shown():
        s = admin.state("main")
        g = next(g for g in s.groups if g.id == 0)
        return s.tick >= goal["effective_tick"] + 1 and g.goal == goal["goal"] and g.path[-1] == goal["goal"]

    wait_for(shown, 15, "the clicked goal in the mission's state")
    page.wait_for_function(
        f"() => window.pinswarm.state && window.pinswarm.state.tick > {goal['effective_tick']}",
        timeout=10_000 * WAIT_SCALE,
    )
    time.sleep(0.5)  # the metrics / events panels refresh every second
    shot = tmp_path / "mission-control.png"
    page.screenshot(path=str(shot))
    if os.environ.get("PINSWARM_SCREENSHOT_DIR"):
        shutil.copy(shot, Path(os.environ["PINSWARM_SCREENSHOT_DIR"]) / shot.name)
    assert shot.stat().st_size > 20_000
    assert errors == []
    page.close()
