"""Shared fixtures: one full paper-navigation run (one split), written and converted once per session."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from pinswarm.engine import Engine  # noqa: E402
from pinswarm.record import load_run, write_run  # noqa: E402
from pinswarm.scenario import load_scenario  # noqa: E402


@pytest.fixture(scope="session")
def nav_run(tmp_path_factory):
    """(run_dir, arrays, doc) of the bundled paper-navigation scenario (80 s, one split at tick 2265)."""
    sc = load_scenario("paper-navigation")
    result = Engine(sc).run()
    out = tmp_path_factory.mktemp("nav")
    write_run(out, result.arrays, result.document())
    arrays, doc = load_run(out)
    assert any(e["kind"] == "split" for e in doc["events"]), "the fixture needs a split"
    return out, arrays, doc


@pytest.fixture(scope="session")
def nav_rrd(nav_run):
    from timeline_rrd_reader import read_rrd

    from pinswarm.timeline.sinks import convert_run

    run_dir, _, _ = nav_run
    path = convert_run(run_dir)
    return path, read_rrd(path)
