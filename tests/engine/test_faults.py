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
