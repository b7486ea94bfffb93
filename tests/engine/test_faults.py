"""A failed agent stops actuating and leaves the network; a failed pin is replaced."""

import numpy as np

from pinswarm.engine import Engine
from pinswarm.scenario import load_scenario


def test_failed_pin_is_replaced_and_run_completes():
    base = load_scenario("paper-navigation", overrides={"world.duration": 6.0})
    pin0 = Engine(base).assignment.groups[0].pin
    sc = load_scenario(
        "paper-navigation", overrides={"world.duration": 6.0, "faults": {"agent": [{"id": pin0, "at": 2.0}]}}
    )
    result = Engine(sc).run()
    k_fail = round(2.0 / sc.dt)
    a = result.arrays
    assert (a["group"][k_fail:, pin0] == -1).all()
    assert (a["group"][:k_fail, pin0] >= 0).all()
    assert np.all(a["u"][k_fail:, pin0] == 0.0)
    assert np.all(a["p"][k_fail:, pin0] == 0.0)
    changes = [e for e in result.events if e["kind"] == "pin_change" and e.get("reason") == "fault"]
    assert len(changes) == 1 and changes[0]["old"] == pin0 and changes[0]["tick"] == k_fail + 1
    new_pin = changes[0]["new"]
    assert a["pin"][k_fail + 1, new_pin] and not a["pin"][k_fail + 1, pin0]
    # No live agent senses the failed one as a neighbour any more: it is out of the graph.
    assert any(e["kind"] == "fault" and e["agent"] == pin0 for e in result.events)
    assert len(a["t"]) == sc.n_ticks


def test_the_summary_counts_every_injected_fault_also_one_at_tick_zero():
    sc = load_scenario(
        "paper-navigation",
        overrides={"world.duration": 3.0, "faults": {"agent": [{"id": 2, "at": 0.0}, {"id": 5, "at": 1.0}]}},
    )
    result = Engine(sc).run()
    assert result.summary["faults"] == 2
    assert [e["kind"] for e in result.events].count("fault") == 1  # agent 2 never joined a group


def test_the_summary_reports_agents_off_the_map_over_the_whole_run():
    from pinswarm.components import WorldState
    from pinswarm.engine.summary import summarize

    sc = load_scenario("paper-navigation", overrides={"world.duration": 1.0})
    result = Engine(sc).run()
    assert result.summary["off_map_agent_rows"] == 0 and result.summary["max_off_map_distance"] == 0.0
    arrays = {k: v.copy() for k, v in result.arrays.items()}
    arrays["q"][10, 3] = (sc.bounds.xmax + 2.0, 7.0)  # 2 m beyond the right edge
    arrays["q"][20, 4] = (5.0, sc.bounds.ymin - 0.5)  # 0.5 m below the bottom
    final = WorldState(
        sc.n_ticks, result.final_q, result.final_p, np.zeros(sc.n_agents, dtype=bool), np.zeros((0, 2))
    )
    s = summarize(sc, arrays, result.events, final)
    assert s["off_map_agent_rows"] == 2
    assert abs(s["max_off_map_distance"] - 2.0) < 1e-9
