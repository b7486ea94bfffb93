"""The hostile-input suite (issue 14): every case of ``hostile_cases.CASES`` through the real CLI.

Each case is written as a TOML file. All of them go through one ``pinswarm scenarios check`` process
(its verdict per file), and a selection -- every case expected to run, and one of each kind of refusal --
through ``pinswarm simulate`` each, under an address-space limit (``prlimit --as``) and a timeout: the
answer must be exit 2 with a message naming the field, or a clean run with exit 0; never a traceback, a
hang or a memory blow-up. A few go through ``pinswarm up`` too (the gateway's share is in
``tests/gateway/test_hostile_missions.py``).
"""

from __future__ import annotations

import copy
import json
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from hostile_cases import BASE, CASES, DELETE  # noqa: E402

MEMORY_LIMIT = 3 * 2**30  # bytes of address space per CLI process
TIMEOUT = 120


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)  # JSON string escapes are TOML basic-string escapes
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{json.dumps(k)} = {toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(type(v))


def to_toml(mapping: dict) -> str:
    top = [f"{json.dumps(k)} = {toml_value(v)}" for k, v in mapping.items() if not isinstance(v, dict)]
    tables = []
    for k, v in mapping.items():
        if isinstance(v, dict):
            tables.append(f"[{json.dumps(k)}]")
            tables.extend(f"{json.dumps(kk)} = {toml_value(vv)}" for kk, vv in v.items())
    return "\n".join(top + tables) + "\n"


def scenario_text(change) -> str:
    if isinstance(change, str):
        return change
    m = copy.deepcopy(BASE)
    for key, value in change.items():
        node, parts = m, key.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        if value is DELETE:
            node.pop(parts[-1], None)
        else:
            node[parts[-1]] = value
    return to_toml(m)


def run_cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    prefix = ["prlimit", f"--as={MEMORY_LIMIT}"] if shutil.which("prlimit") else []
    return subprocess.run(
        [*prefix, sys.executable, "-m", "pinswarm.cli.main", *args],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
        cwd=cwd,
    )


def assert_answer(proc: subprocess.CompletedProcess, expected, path: Path, text: str) -> None:
    output = proc.stdout + proc.stderr
    assert "Traceback" not in output, output[-3000:]
    if expected is None:
        assert proc.returncode == 0, output[-3000:]
        return
    assert proc.returncode == 2, output[-3000:]
    fields = expected if isinstance(expected, set) else {expected}
    names = {str(path) if f == "FILE" else f for f in fields}
    assert any(names_field(output, n) for n in names), f"expected one of {names} named:\n{output[-2000:]}"


def names_field(output: str, field: str) -> bool:
    """True when ``output`` blames ``field`` or a part of it (``agents.velocity[0]: ...``)."""
    return re.search(re.escape(field) + r"(\[\d+\]|\.\w+)*: ", output) is not None


def test_every_case_through_scenarios_check(tmp_path):
    names = sorted(CASES)
    paths = []
    for i, case in enumerate(names):
        path = tmp_path / f"case-{i:03d}.toml"
        path.write_text(scenario_text(CASES[case][0]))
        paths.append(path)
    proc = run_cli("scenarios", "check", *map(str, paths), cwd=tmp_path)
    assert "Traceback" not in proc.stdout + proc.stderr, proc.stderr[-3000:]
    assert proc.returncode == 2, proc.stderr[-3000:]
    lines = proc.stdout.splitlines()
    for case, path in zip(names, paths, strict=True):
        own = "\n".join(line for line in lines if line.startswith(f"{path}: "))
        expected = CASES[case][1]
        if expected is None:
            assert own.startswith(f"{path}: ok"), (case, own)
            continue
        assert own and f"{path}: ok" not in own, (case, own)
        fields = expected if isinstance(expected, set) else {expected}
        targets = {str(path) if f == "FILE" else f for f in fields}
        body = own.replace(f"{path}: ", "", own.count(f"{path}: ") - (1 if "FILE" in fields else 0))
        assert any(names_field(body, t) for t in targets), (case, own)
    assert len(names) >= 70


# One case of each kind through ``simulate``, and every case expected to run.
SIMULATED = sorted(
    {c for c, (_, e) in CASES.items() if e is None}
    | {
        "dt 5e-324",
        "dt nan",
        "dt boolean",
        "duration 1e12",
        "ticks above the limit",
        "comm_delay 1e308",
        "split_debounce 1e308",
        "faults.at 1e308",
        "planner_max_iterations 1e12",
        "count 1e9",
        "count boolean",
        "waypoint_spacing 1e-9",
        "waypoint_spacing on a huge map",
        "split 1",
        "goal of booleans",
        "pin_selection unknown",
        "typo with a suggestion",
        "bounds 1e300",
        "goal inside an obstacle",
        "velocity 1e9",
        "params 1e308",
        "name with ../",
        "name with NUL",
        "dense crowd",
        "large minimal group with a delay",
        "plugin that does not exist",
        "TOML syntax error",
        "deep nesting 100000",
        "inline table nesting",
        "random start impossible",
    }
)


@pytest.mark.parametrize("case", SIMULATED)
def test_simulate_refuses_or_runs_cleanly(case, tmp_path):
    change, expected = CASES[case]
    path = tmp_path / "case.toml"
    text = scenario_text(change)
    path.write_text(text)
    proc = run_cli("simulate", str(path), "--out", str(tmp_path / "out"), "--quiet", cwd=tmp_path)
    assert_answer(proc, expected, path, text)
    if expected is not None:
        assert not (tmp_path / "out").exists()
    # nothing was written outside the run's folder
    assert sorted(p.name for p in tmp_path.iterdir()) in (["case.toml"], ["case.toml", "out"])


CHECKED = [
    "dt 5e-324",
    "count 1e9",
    "deep nesting 100000",
    "name with ../",
    "empty obstacle lists",
    "typo with a suggestion",
]


@pytest.mark.parametrize("case", CHECKED)
def test_scenarios_check(case, tmp_path):
    change, expected = CASES[case]
    path = tmp_path / "case.toml"
    path.write_text(scenario_text(change))
    proc = run_cli("scenarios", "check", str(path), cwd=tmp_path)
    assert_answer(proc, expected, path, "")
    if case == "typo with a suggestion":
        assert "did you mean 'duration'" in proc.stdout


def test_check_reports_every_error_at_once(tmp_path):
    path = tmp_path / "case.toml"
    path.write_text(scenario_text({"world.dt": 5e-324, "agents.count": True, "control.split": 1, "extra": 2}))
    proc = run_cli("scenarios", "check", str(path), cwd=tmp_path)
    assert proc.returncode == 2
    for field in ("world.dt", "agents.count", "control.split", "extra"):
        assert f"{field}: " in proc.stdout, proc.stdout


@pytest.mark.parametrize(
    "case", ["dt 5e-324", "name with ../", "count 1e9", "large minimal group with a delay"]
)
def test_up_refuses_before_starting_anything(case, tmp_path):
    change, expected = CASES[case]
    path = tmp_path / "case.toml"
    path.write_text(scenario_text(change))
    proc = run_cli("up", str(path), "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert_answer(proc, expected, path, "")
    assert not (tmp_path / "out").exists()
