"""The live path (the recorder feeds RosStream one row at a time, a tick's events with the row before it)
gives the same messages as the batch export."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pinswarm.engine import Engine
from pinswarm.ros2.messages import ROW_KEYS, RosStream, run_messages
from pinswarm.scenario import load_scenario


def _key(m):
    return (m.topic, m.time_ns, json.dumps(m.data, sort_keys=True, allow_nan=True))


@pytest.fixture(scope="module")
def run48():
    """paper-navigation for 48 s (the split is at 45.3 s): scenario, arrays, doc, the batch messages."""
    sc = load_scenario("paper-navigation", overrides={"world.duration": 48.0})
    result = Engine(sc).run()
    arrays, doc = result.arrays, result.document()
    assert any(e["kind"] == "split" for e in doc["events"])
    return sc, arrays, doc, list(run_messages(arrays, doc, scenario=sc))


def test_row_by_row_equals_the_batch_through_a_split(run48):
    sc, arrays, doc, batch = run48

    live = RosStream(sc)
    got = list(live.static_messages())
    events = sorted(doc["events"], key=lambda e: e["tick"])
    i = 0
    keys = [k for k in (*ROW_KEYS, "safety") if k in arrays]
    for k, tick in enumerate(arrays["tick"].tolist()):
        j = i
        while j < len(events) and events[j]["tick"] <= tick + 1:  # as the world sends them (k+1 with row k)
            j += 1
        got += live.event_messages(events[i:j])
        i = j
        got += live.row_messages({name: np.asarray(arrays[name])[k : k + 1] for name in keys})
    got += live.event_messages(events[i:])
    assert sorted(map(_key, got)) == sorted(map(_key, batch))
    times = [m.time_ns for m in batch]
    assert times == sorted(times)
