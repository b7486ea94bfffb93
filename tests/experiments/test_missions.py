"""The missions benchmark: the map generator's properties, the arrival and spurious-split logic, the
design, the CLI's usage errors and one end-to-end ``--quick`` run in a real process."""

import csv
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pinswarm.cli.main import main
from pinswarm.experiments import mission_maps as mm
from pinswarm.experiments import missions as ms
from pinswarm.geometry import Circle, ObstacleSet, Wall
from pinswarm.params import Params
from pinswarm.planning import CollisionChecker
from pinswarm.scenario import is_connected, parse_scenario

P = Params()
seeds = st.integers(min_value=0, max_value=2**32 - 1)


def _check_mission(m: mm.Mission) -> None:
    sc = parse_scenario(m.scenario)
    assert sc.n_agents == m.spec.n_agents and sc.operators == m.spec.operators
    q = np.asarray(sc.initial_q)
    # The start region, and so every agent, is at least r clear of every obstacle.
    region = m.start_region
    rect = (region["xmin"], region["xmax"], region["ymin"], region["ymax"])
    sd = m.scenario["obstacles"]
    assert mm.start_clearance(rect, sd["circle"], sd["wall"]) >= P.r
    assert float(sc.obstacles.clearance(q).min()) >= P.r
    assert np.all(q >= [rect[0] - 1e-9, rect[2] - 1e-9]) and np.all(q <= [rect[1] + 1e-9, rect[3] + 1e-9])
    assert is_connected(q, P.r)
    if m.spec.start == "random-connected":
        d = np.hypot(*(q[:, None, :] - q[None, :, :]).transpose(2, 0, 1))
        d[np.eye(len(q), dtype=bool)] = np.inf
        assert d.min() >= P.d_safe  # the hard core: no run starts in a collision
    # The arrival disc is free.
    assert m.arrival_radius == mm.arrival_radius(m.spec.n_agents, P.d)
    assert float(sc.obstacles.clearance(np.array([sc.goal]))[0]) >= m.arrival_radius
    # The route: from the start centroid to the goal, every leg clear of the r'-inflated obstacles.
    route = np.asarray(m.route)
    assert np.allclose(route[0], q.mean(axis=0)) and np.allclose(route[-1], sc.goal)
    chk = CollisionChecker(sc.obstacles, sc.bounds, P.r_prime)
    assert chk.segments_valid(route[:-1], route[1:]).all()
    assert math.isclose(m.route_length, float(np.linalg.norm(np.diff(route, axis=0), axis=1).sum()))
    # Duration: route time at SPEED plus slack, stepped, bounded.
    assert mm.DURATION_MIN <= m.duration <= mm.DURATION_CAP
    assert m.duration % mm.DURATION_STEP == 0
    assert m.duration >= min(mm.DURATION_CAP, m.route_length / mm.SPEED + mm.SLACK)
    assert sc.duration == m.duration


@settings(max_examples=12, deadline=None)
@given(
    family=st.sampled_from(mm.FAMILIES),
    n=st.sampled_from(mm.SIZES),
    operators=st.integers(1, mm.MAX_OPERATORS),
    start=st.sampled_from(mm.START_KINDS),
    seed=seeds,
)
def test_generated_maps_are_valid_clear_and_routable(family, n, operators, start, seed):
    _check_mission(mm.generate(family, n, operators, start, seed))


@settings(max_examples=5, deadline=None)
@given(family=st.sampled_from(mm.FAMILIES), seed=seeds)
def test_a_seed_gives_the_same_mission(family, seed):
    a = mm.generate(family, 10, 2, "random-connected", seed)
    b = mm.generate(family, 10, 2, "random-connected", seed)
    assert json.dumps(a.scenario, sort_keys=True) == json.dumps(b.scenario, sort_keys=True)
    assert a.route == b.route and a.duration == b.duration and a.draws == b.draws


def _signature(m: mm.Mission) -> dict:
    obs = m.scenario["obstacles"]
    return {
        "circles": len(obs["circle"]),
        "walls": len(obs["wall"]),
        "kinds": [e["kind"] for e in m.info["elements"]],
    }


@pytest.mark.parametrize("seed", [0, 7, 123456])
def test_families_are_distinct(seed):
    sig = {f: _signature(mm.generate(f, 20, 2, "lattice", seed)) for f in mm.FAMILIES}
    assert sig["circles"]["walls"] == 0 and sig["circles"]["circles"] >= 1
    for f in ("corridor", "gap", "trap", "slalom"):
        assert sig[f]["circles"] == 0 and sig[f]["kinds"] == [f]
    assert sig["trap"]["walls"] == 3  # a U: back wall and two arms
    assert sig["gap"]["walls"] in (2, 4)  # one or two walls across, each cut by its gap
    assert 2 <= sig["slalom"]["walls"] <= 5
    assert sig["corridor"]["walls"] in (4, 6, 8)  # 1-3 legs on each side plus the two closures
    assert len(sig["mixed"]["kinds"]) in (2, 3) and len(set(sig["mixed"]["kinds"])) == len(
        sig["mixed"]["kinds"]
    )
    # The same seed in two families gives two different maps.
    maps = {f: json.dumps(mm.generate(f, 20, 2, "lattice", seed).scenario["obstacles"]) for f in mm.FAMILIES}
    assert len(set(maps.values())) == len(mm.FAMILIES)


@pytest.mark.parametrize("seed", [5, 6, 7, 8])
def test_trap_faces_the_swarm(seed):
    """The U's open side points back at the start: its mouth is nearer the start than its back wall."""
    m = mm.generate("trap", 10, 1, "lattice", seed)
    arm_a, back, arm_b = (np.array([w["start"], w["end"]]) for w in m.scenario["obstacles"]["wall"])
    mouth = (arm_a[0] + arm_b[1]) / 2
    r = m.start_region
    start = np.array([(r["xmin"] + r["xmax"]) / 2, (r["ymin"] + r["ymax"]) / 2])
    assert np.linalg.norm(mouth - start) < np.linalg.norm(back.mean(axis=0) - start)


def test_arrival_radius_and_duration_rules():
    assert mm.arrival_radius(4) == 2.0  # 0.6 * 2 + 0.5 = 1.7 < 2
    assert math.isclose(mm.arrival_radius(10), 0.6 * math.sqrt(10) + 0.5)
    assert math.isclose(mm.arrival_radius(60, d=1.0), 0.6 * math.sqrt(60) + 0.5)
    assert mm.duration_for(0.0) == mm.DURATION_MIN
    assert mm.duration_for(1e6) == mm.DURATION_CAP
    assert mm.duration_for(30.0) == 120.0  # 30 / 0.3 + 20 = 120 exactly


def test_hard_core_start():
    rng = np.random.default_rng(3)
    region = {"xmin": 0.0, "xmax": 4.0, "ymin": 0.0, "ymax": 4.0}
    q = mm.hard_core_start(rng, 16, region, 0.3, 1.3)
    assert q is not None and is_connected(q, 1.3)
    d = np.hypot(*(q[:, None] - q[None]).transpose(2, 0, 1)) + np.eye(16) * 9
    assert d.min() >= 0.3
    assert mm.hard_core_start(rng, 50, {"xmin": 0, "xmax": 1, "ymin": 0, "ymax": 1}, 0.3, 1.3) is None


# ------------------------------------------------------------------------- arrival and spurious splits


def test_arrival_row_every_live_agent_within_the_radius():
    goal = (10.0, 0.0)
    q = np.array(
        [
            [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]],
            [[8.0, 0.0], [9.0, 0.0], [2.0, 0.0]],  # agent 2 far
            [[8.0, 0.0], [9.0, 0.0], [7.5, 0.0]],  # agent 2 at exactly 2.5 m
            [[10.0, 0.0], [10.0, 1.0], [10.0, 2.0]],
        ]
    )
    live = np.ones((4, 3), dtype=bool)
    assert ms.arrival_row(q, live, goal, 2.5) == 2  # the radius is inclusive
    assert ms.arrival_row(q, live, goal, 2.4) == 3
    assert ms.arrival_row(q, live, goal, 0.5) is None
    dead = live.copy()
    dead[1, 2] = False  # a failed agent does not hold the others back
    assert ms.arrival_row(q, dead, goal, 2.4) == 1
    assert ms.arrival_row(q, np.zeros_like(live), goal, 100.0) is None  # nobody alive: no arrival


def test_spurious_split_uses_the_group_and_the_decision_tick():
    obstacles = ObstacleSet(circles=(Circle((0.0, 0.0), 1.0),), walls=(Wall((20.0, -5.0), (20.0, 5.0)),))
    r = 1.3
    ticks = np.array([0, 5, 10, 15])
    q = np.zeros((4, 4, 2))
    q[:, :, 0] = [[2.0, 3.0, 10.0, 11.0]] * 4  # agents 0, 1 near the circle (clearance 1, 2)
    q[2, 2] = [17.5, 0.0]  # at row 2 agent 2 is 2.5 m from the wall
    near = {"tick": 8, "members": [0, 1], "new_members": [2, 3]}  # decided on tick 7: row 1 (tick 5)
    far = {"tick": 8, "members": [2], "new_members": [3]}
    wall = {"tick": 11, "members": [2], "new_members": [3]}  # decided on tick 10: row 2
    out = ms.spurious_splits([near, far, wall], ticks, q, obstacles, r)
    assert [x["spurious"] for x in out] == [False, True, False]
    assert [x["row_tick"] for x in out] == [5, 5, 10]
    assert math.isclose(out[0]["nearest_obstacle"], 1.0)
    assert math.isclose(out[2]["nearest_obstacle"], 2.5)
    assert out[0]["sizes"] == [2, 2] and np.allclose(out[0]["centroid"], [6.5, 0.0])
    # Exactly 2r away is not spurious; just beyond is.
    q2 = np.zeros((1, 2, 2))
    q2[0, :, 0] = [1.0 + 2 * r, 5.0]
    ev = {"tick": 1, "members": [0], "new_members": [1]}
    assert not ms.spurious_splits([ev], np.array([0]), q2, obstacles, r)[0]["spurious"]
    q2[0, 0, 0] += 1e-6
    assert ms.spurious_splits([ev], np.array([0]), q2, obstacles, r)[0]["spurious"]
    # Without obstacles every split is spurious.
    assert ms.spurious_splits([ev], np.array([0]), q2, ObstacleSet(), r)[0]["spurious"]


# ---------------------------------------------------------------------------------------------- design


def test_design_is_a_full_factorial_cycle():
    cfg = ms.Config(runs=192)
    cells = {(d.family, d.n_agents, d.start, d.operators) for d in ms.design(cfg)}
    assert len(cells) == 6 * 4 * 2 * 4
    seeds = [d.seed for d in ms.design(cfg)]
    assert len(set(seeds)) == len(seeds)
    # The first missions already cover every family, size and start kind.
    first = ms.design(ms.Config(runs=48))
    assert {(d.family, d.n_agents, d.start) for d in first} == {
        (f, n, s) for f in mm.FAMILIES for n in mm.SIZES for s in mm.START_KINDS
    }
    quick = ms.design(ms.Config(runs=6, quick=True))
    assert [d.family for d in quick] == list(mm.FAMILIES) and {d.n_agents for d in quick} == {10}
    only = ms.design(ms.Config(runs=4, families=("gap", "trap")))
    assert [d.family for d in only] == ["gap", "trap", "gap", "trap"]


def test_models_reach_the_scenario():
    m = mm.generate("circles", 10, 2, "lattice", 1)
    for model, (params_model, split, informed) in {
        "safe": ("safe", True, False),
        "paper": ("paper", True, False),
        "informed": ("paper", False, True),
    }.items():
        sc = parse_scenario(ms.scenario_spec(m.scenario, model, 40.0, "x"))
        assert (sc.params.model, sc.split, sc.informed, sc.duration) == (params_model, split, informed, 40.0)
        assert np.array_equal(sc.initial_q, parse_scenario(m.scenario).initial_q)  # same start


# ------------------------------------------------------------------------------------------------- CLI


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["--runs", "0"], "--runs"),
        (["--models", "safe,fast"], "--models"),
        (["--models", "safe,safe"], "--models"),
        (["--families", "mazes"], "--families"),
        (["--jobs", "0"], "--jobs"),
        (["--seed", "-2"], "--seed"),
        (["--models", "safe,paper", "--informed-runs", "3"], "--informed-runs"),
    ],
)
def test_bad_input_exits_2_naming_the_flag(argv, flag, tmp_path, capsys):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(["experiment", "missions", *argv, "--out", str(out)]))
    assert exc.value.code == 2
    assert flag in capsys.readouterr().err
    assert not out.exists()


def test_quick_run_in_a_real_process_writes_every_file(tmp_path):
    out = tmp_path / "quick"
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    cmd = [sys.executable, "-m", "pinswarm.cli.main", "experiment", "missions", "--quick", "--jobs", "2"]
    proc = subprocess.run(
        [*cmd, "--quiet", "--out", str(out)], capture_output=True, text=True, env=env, timeout=1800
    )
    assert proc.returncode == 0, proc.stderr
    assert "wall time" in proc.stdout
    names = {p.name for p in out.iterdir()}
    assert {"results.json", "report.md", "runs.csv", "timing.json"} <= names
    assert {f"fig_{f}.png" for f in mm.FAMILIES} <= names
    res = json.loads((out / "results.json").read_text())
    assert len(res["missions"]) == ms.QUICK_MISSIONS
    report = (out / "report.md").read_text()
    assert res["command"] in report
    for model in ms.MODELS:
        assert ms.LABELS[model] in report and model in res["summary"]["overall"]
    try:
        import pandas as pd
    except ImportError:
        pd = None
    if pd is not None:
        df = pd.read_csv(out / "runs.csv")
        assert len(df) == ms.QUICK_MISSIONS * len(ms.MODELS)
        assert set(df["model"]) == set(ms.MODELS)
        rows = df.to_dict("records")
    else:
        with open(out / "runs.csv", newline="") as fh:
            rows = list(csv.DictReader(fh))
        assert len(rows) == ms.QUICK_MISSIONS * len(ms.MODELS)
        assert {r["model"] for r in rows} == set(ms.MODELS)
    header = (out / "runs.csv").read_text().splitlines()[0].split(",")
    assert header == list(__import__("pinswarm.experiments.missions_report", fromlist=["x"]).CSV_COLUMNS)
    # Every run's flags agree with its numbers.
    for r in res["runs"]:
        for model in ms.MODELS:
            row = r[model]
            assert row["arrived"] == (row["time_to_goal"] is not None)
            assert row["penetrated"] == (row["obstacle_penetrations"] > 0 or row["wall_crossings"] > 0)
            assert row["spurious_splits"] <= row["splits"]
    assert Path(out / "timing.json").exists()
