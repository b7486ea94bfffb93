"""An obstacle shape added from a test module alone (tests/plugins/toy_ngon.py: a filled regular n-gon),
run through ``pinswarm simulate`` and ``pinswarm up``: the schema, the lowering and every process see it."""

import json
import sys
from pathlib import Path

import numpy as np
from test_plugins import SCENARIO as PIN_SCENARIO  # the same small swarm and map
from test_plugins import cli

from pinswarm.record import load_run

PLUGIN = Path(__file__).resolve().parents[1] / "plugins" / "toy_ngon.py"

SCENARIO = (
    PIN_SCENARIO.split("[control]")[0].replace('"toy-pin"', '"toy-ngon"')
    + """
[[obstacles.toy_ngon]]
center = [3.2, 1.0]
radius = 0.8
sides = 5
"""
)


def test_unknown_without_the_plugin(tmp_path):
    path = tmp_path / "toy.toml"
    path.write_text(SCENARIO.format(plugin=PLUGIN).split("\n", 2)[2])  # drop the plugins line
    proc = cli("scenarios", "check", str(path))
    assert proc.returncode == 2 and "obstacles.toy_ngon: unknown key" in proc.stdout, proc.stdout


def test_bad_entry_is_named_by_field(tmp_path):
    path = tmp_path / "toy.toml"
    path.write_text(SCENARIO.format(plugin=PLUGIN).replace("sides = 5", "sides = 2"))
    proc = cli("scenarios", "check", str(path))
    assert proc.returncode == 2 and "obstacles.toy_ngon[0].sides: must be >= 3" in proc.stdout, proc.stdout


def test_simulate_and_up_with_the_toy_shape_bit_for_bit(tmp_path):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from tests.distributed.helpers import assert_same_record, free_port, kill_leftovers

    shaped = tmp_path / "toy.toml"
    shaped.write_text(SCENARIO.format(plugin=PLUGIN))
    check = cli("scenarios", "check", str(shaped))
    assert check.returncode == 0 and "obstacles: 1 toy_ngon (lowered to 0 circles, 5 walls)" in check.stdout
    bare = tmp_path / "bare.toml"
    bare.write_text(SCENARIO.format(plugin=PLUGIN).split("[[obstacles.toy_ngon]]")[0])
    sim, sim_bare, up = tmp_path / "sim", tmp_path / "sim-bare", tmp_path / "up"
    for path, out in ((shaped, sim), (bare, sim_bare)):
        proc = cli("simulate", str(path), "--out", str(out), "--quiet")
        assert proc.returncode == 0, proc.stderr[-2000:]
    a, doc = load_run(sim)
    assert doc["scenario"]["obstacles"]["toy_ngon"] == [{"center": [3.2, 1.0], "radius": 0.8, "sides": 5}]
    b, _ = load_run(sim_bare)
    # the same random start (the pentagon is clear of the region), then its beta-agents push from tick 0
    np.testing.assert_array_equal(a["q"][0], b["q"][0])
    assert not np.array_equal(a["u_nominal"][0], b["u_nominal"][0])
    proc = cli("up", str(shaped), "--out", str(up), "--port", str(free_port()), timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert_same_record(up, sim)
    pids = json.loads((up / ".pinswarm" / "processes.json").read_text())["pids"].values()
    assert kill_leftovers(pids) == []
