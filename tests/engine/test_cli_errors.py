"""Bad input: exit code 2, a message naming the field, and nothing written."""

import subprocess
import sys

import pytest

BASE = """
seed = 0
[scenario]
name = "bad"
[agents]
count = 4
positions = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]
[world]
bounds = {{ xmin = -5.0, xmax = 10.0, ymin = -5.0, ymax = 5.0 }}
duration = 1.0
[goal]
position = [8.0, 0.0]
[control]
operators = {operators}
{extra}
"""

CASES = {
    "negative radius": (
        dict(operators=1, extra="[[obstacles.circle]]\ncenter = [5.0, 3.0]\nradius = -1.0"),
        "obstacles.circle[0].radius",
    ),
    "operators > agents": (dict(operators=9, extra=""), "control.operators"),
    "goal inside an obstacle": (
        dict(operators=1, extra="[[obstacles.circle]]\ncenter = [8.0, 0.0]\nradius = 1.0"),
        "goal.position",
    ),
    "unknown key": (dict(operators=1, extra="colour = 'red'"), "control.colour"),
}


def run_cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "pinswarm.cli.main", *args], capture_output=True, text=True, timeout=120
    )


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_scenario_exits_2_naming_the_field_and_writes_nothing(case, tmp_path):
    fmt, field = CASES[case]
    path = tmp_path / "bad.toml"
    path.write_text(BASE.format(**fmt))
    out = tmp_path / "out"
    proc = run_cli("simulate", str(path), "--out", str(out))
    assert proc.returncode == 2, proc.stderr
    assert field in proc.stderr
    assert not out.exists()


def test_unknown_bundled_name_exits_2(tmp_path):
    proc = run_cli("simulate", "no-such-scenario", "--out", str(tmp_path / "o"))
    assert proc.returncode == 2
    assert "no-such-scenario" in proc.stderr


def test_bad_flag_value_exits_2():
    proc = run_cli("simulate", "paper-navigation", "--pin-selection", "best")
    assert proc.returncode == 2
    assert "--pin-selection" in proc.stderr


def test_scenarios_lists_the_bundled_ones():
    proc = run_cli("scenarios")
    assert proc.returncode == 0
    for name in ("paper-navigation", "paper-pin-selection", "showcase-60"):
        assert name in proc.stdout
