"""The studies on a user's own scenario (``--scenario FILE``) and the map figures' geometry and labels."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pinswarm.cli.main import main
from pinswarm.experiments import plots

MINE = """
seed = 2
[scenario]
name = "mine"
[agents]
count = {count}
region = {{ xmin = 1.0, xmax = 4.0, ymin = 3.0, ymax = 7.0 }}
[[obstacles.wall]]
start = [9.0, 1.0]
end = [9.0, 4.0]
[world]
bounds = {{ xmin = 0.0, xmax = 20.0, ymin = 0.0, ymax = 10.0 }}
duration = 3.0
[goal]
position = [17.0, 5.0]
[control]
operators = 2
"""


@pytest.fixture
def mine(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(MINE.format(count=6))
    return path


def _run(argv, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["experiment", *argv, "--jobs", "1", "--quiet", "--out", str(out)]) == 0
    return out, capsys.readouterr().out


def test_fragmentation_runs_on_the_users_scenario(mine, tmp_path, capsys):
    out, printed = _run(["fragmentation", "--scenario", str(mine), "--runs", "1"], tmp_path, capsys)
    res = json.loads((out / "results.json").read_text())
    field = res["protocol"]["field"]
    assert res["protocol"]["base_scenario"] == str(mine) and res["protocol"]["n_agents"] == 6
    assert field["centre_x"] == [1.5, 18.5] and field["centre_y"] == [1.5, 8.5]  # the map less 1.5 m
    for c in res["runs"][0]["obstacles"]:
        assert 1.5 <= c["center"][0] <= 18.5 and 1.5 <= c["center"][1] <= 8.5
    assert f"--scenario {mine}" in res["command"]
    report = (out / "report.md").read_text()
    assert "paper-navigation's start region" not in report and f"6 agents in {mine}'s start region" in report
    assert "fragmentation: 1 run," in printed


def test_navigation_report_speaks_of_the_users_scenario(mine, tmp_path, capsys):
    out, printed = _run(["navigation", "--scenario", str(mine)], tmp_path, capsys)
    report = (out / "report.md").read_text()
    assert report.startswith("# navigation — mine")
    assert "not the paper's §4.1 layout" in report
    assert "layout of `paper-navigation` is the scenario's" not in report
    assert "did NOT arrive" in printed and "arrival None" not in printed  # 3 s is too short to arrive


def test_wall_halo_is_the_r_prime_outline_of_the_segment():
    ring = plots.wall_halo((0.0, 0.0), (4.0, 3.0), 0.5)
    a, b = np.array([0.0, 0.0]), np.array([4.0, 3.0])
    t = np.clip(((ring - a) @ (b - a)) / ((b - a) @ (b - a)), 0, 1)
    dist = np.linalg.norm(ring - (a + t[:, None] * (b - a)), axis=1)
    np.testing.assert_allclose(dist, 0.5, atol=1e-9)
    assert np.allclose(ring[0], ring[-1])  # closed


def test_group_and_agent_colours_stay_distinct_beyond_ten():
    assert len({plots._gcol(g) for g in range(30)}) == 30
    colours = plots.agent_colours(25)
    assert len(colours) == 25 and len({tuple(np.round(c, 6)) for c in colours}) == 25


def test_map_figures_have_metre_axes_and_wall_halos(monkeypatch, tmp_path):
    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, path: figures.append(fig))
    snap = {
        "q": np.array([[2.0, 5.0], [3.0, 5.0]]),
        "group": np.array([0, 0]),
        "pin": np.array([True, False]),
        "edges": np.array([[0, 1]]),
        "title": "t = 0",
    }
    obstacles = {"wall": [{"start": [9.0, 1.0], "end": [9.0, 4.0]}], "circle": []}
    bounds = {"xmin": 0.0, "xmax": 20.0, "ymin": 0.0, "ymax": 10.0}
    plots.snapshots_figure(tmp_path / "f.png", [snap], obstacles, bounds, (17.0, 5.0), 0.6, "title")
    ax = figures[0].axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x [m]", "y [m]")
    halos = [ln for ln in ax.get_lines() if ln.get_linestyle() == ":"]
    assert halos, "the wall's r' outline is drawn"
    xy = halos[0].get_xydata()
    assert xy[:, 0].min() == pytest.approx(9.0 - 0.6) and xy[:, 1].max() == pytest.approx(4.0 + 0.6)
