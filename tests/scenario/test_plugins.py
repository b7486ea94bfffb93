"""A pin-selection method and a controller term, each added from a test module alone
(tests/plugins/toy_pin.py, tests/plugins/toy_term.py), run through ``pinswarm simulate`` and
``pinswarm up``: the registry, the schema and every process see them."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pinswarm.record import load_run

PLUGIN = Path(__file__).resolve().parents[1] / "plugins" / "toy_pin.py"
TERM = Path(__file__).resolve().parents[1] / "plugins" / "toy_term.py"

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
    from tests.distributed.helpers import assert_same_record, free_port, kill_leftovers

    sim, up = tmp_path / "sim", tmp_path / "up"
    assert cli("simulate", str(scenario_file), "--out", str(sim), "--quiet").returncode == 0
    proc = cli("up", str(scenario_file), "--out", str(up), "--port", str(free_port()), timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert_same_record(up, sim)
    assert (np.flatnonzero(pins(up)[0]) == [5]).all()
    pids = json.loads((up / ".pinswarm" / "processes.json").read_text())["pids"].values()
    assert kill_leftovers(pids) == []


def test_controller_term_through_simulate_and_up(tmp_path):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from tests.distributed.helpers import assert_same_record, free_port, kill_leftovers

    plain = SCENARIO.format(plugin=PLUGIN)
    with_term = plain.replace(f'plugins = ["{PLUGIN}"]', f'plugins = ["{PLUGIN}", "{TERM}"]').replace(
        'pin_selection = "toy_highest"', 'pin_selection = "toy_highest"\nterms = ["toy_drag"]'
    )
    (tmp_path / "plain.toml").write_text(plain)
    (tmp_path / "term.toml").write_text(with_term)
    outs = {}
    for name in ("plain", "term"):
        outs[name] = tmp_path / f"sim-{name}"
        proc = cli("simulate", str(tmp_path / f"{name}.toml"), "--out", str(outs[name]), "--quiet")
        assert proc.returncode == 0, proc.stderr[-2000:]
    a, _ = load_run(outs["plain"])
    b, doc = load_run(outs["term"])
    assert doc["scenario"]["control"]["terms"] == ["toy_drag"]
    # the drag is in the nominal input: none at tick 0 (the agents start at rest), then the runs differ
    np.testing.assert_array_equal(a["u_nominal"][0], b["u_nominal"][0])
    assert not np.array_equal(a["u_nominal"][1:], b["u_nominal"][1:]) and not np.array_equal(a["q"], b["q"])
    up = tmp_path / "up"
    proc = cli("up", str(tmp_path / "term.toml"), "--out", str(up), "--port", str(free_port()), timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert_same_record(up, outs["term"])
    pids = json.loads((up / ".pinswarm" / "processes.json").read_text())["pids"].values()
    assert kill_leftovers(pids) == []


def test_unknown_controller_term_is_refused(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(
        SCENARIO.format(plugin=PLUGIN).replace('pin_selection = "toy_highest"', 'terms = ["nope"]')
    )
    proc = cli("scenarios", "check", str(path))
    assert proc.returncode == 2 and "control.terms[0]: " in proc.stdout
