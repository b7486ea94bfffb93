"""The safe model's random start is a hard core: no two agents closer than d_safe (no run starts in a
collision); the paper model keeps the plain uniform draw (scenario/start.py)."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.distance import pdist

from pinswarm.geometry import Bounds, ObstacleSet
from pinswarm.scenario import load_scenario
from pinswarm.scenario.start import StartError, is_connected, random_connected_start, start_rng

REGION = Bounds(0.0, 5.0, 0.0, 5.0)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 24))
def test_hard_core_draws_are_d_min_apart_and_connected(seed, n):
    q = random_connected_start(start_rng(seed), n, REGION, 1.3, ObstacleSet(), 1000, 0.3)
    assert pdist(q).min() >= 0.3 and is_connected(q, 1.3)
    assert ((q >= 0.0) & (q <= 5.0)).all()


def test_a_region_too_small_for_the_hard_core_is_refused_naming_the_region():
    with pytest.raises(StartError, match="d_safe") as err:
        random_connected_start(start_rng(0), 40, Bounds(0.0, 1.0, 0.0, 1.0), 1.3, ObstacleSet(), 5, 0.3)
    assert err.value.key == "region"


def _scenario(model: str) -> str:
    return f"""
seed = 1
[scenario]
name = "hard-core"
[agents]
count = 20
region = {{ xmin = 0.0, xmax = 5.0, ymin = 0.0, ymax = 5.0 }}
start = "random-connected"
[world]
bounds = {{ xmin = -5.0, xmax = 30.0, ymin = -5.0, ymax = 10.0 }}
duration = 1.0
[goal]
position = [25.0, 2.5]
[params]
model = "{model}"
"""


def test_the_scenario_start_is_collision_free_under_the_safe_model_only(tmp_path):
    (tmp_path / "safe.toml").write_text(_scenario("safe"))
    (tmp_path / "paper.toml").write_text(_scenario("paper"))
    safe = load_scenario(tmp_path / "safe.toml")
    paper = load_scenario(tmp_path / "paper.toml")
    assert pdist(safe.initial_q).min() >= safe.params.d_safe
    # seed 1 draws a pair 0.084 m apart: the paper model keeps it (its start is the paper's uniform draw)
    assert pdist(paper.initial_q).min() < 0.3
