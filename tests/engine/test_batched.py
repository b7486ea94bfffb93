"""The batched engine: every run of a batch is bit-identical to the same scenario run alone."""

import hashlib
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pinswarm.engine import Engine
from pinswarm.engine.batched import BatchedEngine, check_batchable
from pinswarm.experiments import pin_selection
from pinswarm.experiments.common import run_batches
from pinswarm.network import block_proximity_edges, proximity_edges
from pinswarm.scenario import load_scenario


def _digest(result) -> str:
    h = hashlib.sha1()
    for name in sorted(result.arrays):
        h.update(name.encode())
        h.update(np.ascontiguousarray(result.arrays[name]).tobytes())
    h.update(json.dumps(result.events, sort_keys=True).encode())
    h.update(json.dumps(result.summary, sort_keys=True).encode())
    h.update(result.final_q.tobytes())
    h.update(result.final_p.tobytes())
    return h.hexdigest()


def _assert_identical(scenarios):
    alone = [Engine(sc).run() for sc in scenarios]
    batched = BatchedEngine(scenarios).run()
    assert len(batched) == len(alone)
    for a, b in zip(alone, batched, strict=True):
        assert sorted(a.arrays) == sorted(b.arrays)
        for name in a.arrays:
            np.testing.assert_array_equal(a.arrays[name], b.arrays[name], err_msg=name)
        assert a.events == b.events
        assert _digest(a) == _digest(b)


def test_pin_selection_runs_equal_alone_runs():
    scenarios = [
        load_scenario(
            "paper-pin-selection",
            overrides={"seed": s, "control.pin_selection": m, "world.duration": 6.0},
        )
        for s in range(3)
        for m in ("gramian", "random", "degree")
    ]
    _assert_identical(scenarios)


@pytest.mark.parametrize("delay", [0.0, 0.06])
def test_other_link_delays_equal_alone_runs(delay):
    scenarios = [
        load_scenario(
            "paper-pin-selection",
            overrides={"seed": s, "world.duration": 4.0, "world.comm_delay": delay},
        )
        for s in (1, 2)
    ]
    _assert_identical(scenarios)


def test_navigation_with_splits_obstacles_and_a_fault_equals_alone_runs():
    # Obstacles, RRT operators, splits into minimal groups, and a failed agent in one run only.
    plain = load_scenario("paper-navigation", overrides={"world.duration": 48.0})
    faulty = load_scenario(
        "paper-navigation",
        overrides={"world.duration": 48.0, "faults": {"agent": [{"id": 4, "at": 3.0}]}},
    )
    other_seed = load_scenario("paper-navigation", overrides={"world.duration": 48.0, "seed": 5})
    alone = Engine(plain).run()
    assert alone.summary["splits"] >= 1  # the batch covers the split and minimal-group path
    _assert_identical([plain, faulty, other_seed])


def test_incompatible_scenarios_are_refused_naming_the_field():
    a = load_scenario("paper-pin-selection", overrides={"world.duration": 2.0})
    b = load_scenario("paper-pin-selection", overrides={"world.duration": 3.0})
    with pytest.raises(ValueError, match="n_ticks"):
        check_batchable([a, b])
    with pytest.raises(ValueError, match="at least one"):
        BatchedEngine([])


def test_study_rows_do_not_depend_on_batch_size_or_jobs():
    config = pin_selection.Config(runs=3, sensitivity_runs=0, duration=3.0)
    tasks = pin_selection.build_tasks(config)
    alone = [pin_selection.simulate(t) for t in tasks]
    for batch_size, jobs in ((2, 1), (50, 1), (4, 2)):
        rows = run_batches(
            pin_selection.simulate_batch,
            tasks,
            key=pin_selection.batch_key,
            jobs=jobs,
            progress=False,
            batch_size=batch_size,
        )
        assert json.dumps(rows, sort_keys=True, default=lambda a: a.tolist()) == json.dumps(
            alone, sort_keys=True, default=lambda a: a.tolist()
        )


@settings(max_examples=60, deadline=None)
@given(
    block=st.integers(1, 70),
    swarms=st.integers(1, 4),
    seed=st.integers(0, 2**31 - 1),
    fail=st.floats(0.0, 0.5),
)
def test_block_edges_are_each_swarms_own_edges(block, swarms, seed, fail):
    rng = np.random.default_rng(seed)
    q = rng.uniform(0.0, 3.0, size=(block * swarms, 2))
    active = rng.random(block * swarms) >= fail
    got = block_proximity_edges(q, 1.3, block, active)
    parts = [
        proximity_edges(q[s : s + block], 1.3, active[s : s + block]) + s
        for s in range(0, block * swarms, block)
    ]
    want = np.concatenate(parts)
    np.testing.assert_array_equal(got, want.reshape(-1, 2))


def test_runs_with_their_own_obstacle_fields_equal_alone_runs():
    from pinswarm.experiments import fragmentation

    tasks = fragmentation.build_tasks(fragmentation.Config(runs=3, duration=8.0))
    scenarios = [fragmentation.scenario_for(t) for t in tasks if t.method == "proposed"]
    assert len({sc.obstacles for sc in scenarios}) == 3  # three different fields in one batch
    _assert_identical(scenarios)
    rows = run_batches(
        fragmentation.simulate_batch, tasks, key=fragmentation.batch_key, jobs=1, progress=False
    )
    alone = [fragmentation.simulate(t) for t in tasks]
    assert json.dumps(rows, sort_keys=True, default=lambda a: a.tolist()) == json.dumps(
        alone, sort_keys=True, default=lambda a: a.tolist()
    )


def test_runs_with_stragglers_led_back_equal_alone_runs():
    # Reference.rejoin names agents by their run's ids; the batch renumbers them into its own.
    scenarios = [
        load_scenario(
            "tests/scenarios/straggler-behind-wall.toml", overrides={"seed": s, "world.duration": 8.0}
        )
        for s in (3, 4)
    ]
    assert any(e["kind"] == "rejoin" for e in Engine(scenarios[1]).run().events)
    _assert_identical(scenarios)
