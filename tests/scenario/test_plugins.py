"""A pin-selection method added from a test module alone (tests/plugins/toy_pin.py), run through
``pinswarm simulate`` and ``pinswarm up``: the registry, the schema and every process see it."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pinswarm.record import load_run

PLUGIN = Path(__file__).resolve().parents[1] / "plugins" / "toy_pin.py"

SCENARIO = """
plugins = ["{plugin}"]
seed = 3
[scenario]
name = "toy-pin"
[agents]
count = 6
region = {{ xmin = 0.0, xmax = 2.0, ymin = 0.0, ymax = 2.0 }}
[world]
bounds = {{ xmin = -2.0, xmax = 12.0, ymin = -4.0, ymax = 4.0 }}
duration = 2.0
[goal]
position = [10.0, 0.0]
[control]
pin_selection = "toy_highest"
"""


def cli(*args, timeout=300):
    return subprocess.run(
        [sys.executable, "-m", "pinswarm.cli.main", *args], capture_output=True, text=True, timeout=timeout
    )


@pytest.fixture
def scenario_file(tmp_path):
    path = tmp_path / "toy.toml"
    path.write_text(SCENARIO.format(plugin=PLUGIN))
    return path


def pins(out: Path) -> np.ndarray:
    arrays, _ = load_run(out)
    return arrays["pin"]


def test_unknown_without_the_plugin(tmp_path):
    path = tmp_path / "toy.toml"
    path.write_text(SCENARIO.format(plugin=PLUGIN).split("\n", 2)[2])  # drop the plugins line
    proc = cli("scenarios", "check", str(path))
    assert proc.returncode == 2 and "control.pin_selection" in proc.stdout and "toy_highest" in proc.stdout


def test_check_and_simulate_with_the_plugin(scenario_file, tmp_path):
    assert cli("scenarios", "check", str(scenario_file)).returncode == 0
    out = tmp_path / "sim"
    proc = cli("simulate", str(scenario_file), "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr[-2000:]
    p = pins(out)
    assert (np.flatnonzero(p[0]) == [5]).all()  # one group, pinned at its highest id
    doc = json.loads((out / "run.json").read_text())
    assert doc["scenario"]["plugins"] == [str(PLUGIN)]
    assert doc["scenario"]["control"]["pin_selection"] == "toy_highest"


def test_up_uses_the_plugin_in_every_process_bit_for_bit(scenario_file, tmp_path):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from distributed.helpers import assert_same_record, free_port, kill_leftovers

    sim, up = tmp_path / "sim", tmp_path / "up"
    assert cli("simulate", str(scenario_file), "--out", str(sim), "--quiet").returncode == 0
    proc = cli("up", str(scenario_file), "--out", str(up), "--port", str(free_port()), timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert_same_record(up, sim)
    assert (np.flatnonzero(pins(up)[0]) == [5]).all()
    pids = json.loads((up / ".pinswarm" / "processes.json").read_text())["pids"].values()
    assert kill_leftovers(pids) == []
