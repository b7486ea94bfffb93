"""Start-up: each command and service process imports only what it uses (issue 25).

Every check runs in a fresh interpreter and reads ``sys.modules`` afterwards: it asserts which modules are
*not* loaded, never how long anything took, so a loaded machine cannot break it.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

# Loaded by the commands that use them, never by a simulation or a service process.
HEAVY = (
    "rerun",
    "matplotlib",
    "scipy.stats",
    "fastapi",
    "uvicorn",
    "starlette",
    "distributed",
    "dask",
    "ompl",
)


def loaded_after(code: str, tmp_path) -> set[str]:
    """The modules in ``sys.modules`` after running ``code`` in a new interpreter (cwd ``tmp_path``)."""
    script = code + "\nimport json, sys\nprint('MODULES=' + json.dumps(sorted(sys.modules)))\n"
    out = subprocess.run(
        [sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr[-3000:]
    line = next(x for x in out.stdout.splitlines() if x.startswith("MODULES="))
    return set(json.loads(line.removeprefix("MODULES=")))


def present(modules: set[str], names) -> list[str]:
    """The names of ``names`` loaded, as packages (``scipy.stats`` also counts ``scipy.stats._x``)."""
    return sorted(n for n in names if any(m == n or m.startswith(n + ".") for m in modules))


def test_building_the_cli_parser_loads_no_scenario_models_engine_or_scipy(tmp_path):
    mods = loaded_after("from pinswarm.cli.main import build_parser\nbuild_parser()", tmp_path)
    assert present(mods, (*HEAVY, "scipy", "pydantic", "pinswarm.engine", "importlib.metadata")) == []


def test_a_short_simulate_loads_nothing_it_does_not_use(tmp_path):
    """The 2-tick run of the README's start-up figure: no plotting, statistics, web or rerun modules, and
    (10 agents: graphs below SMALL_GRAPH) no scipy.sparse / scipy.spatial either."""
    code = (
        "from pinswarm.cli.main import main\n"
        "assert main(['simulate', 'paper-navigation', '--duration', '0.04', '--out', 'x', '--quiet']) == 0\n"
    )
    mods = loaded_after(code, tmp_path)
    assert (tmp_path / "x" / "run.json").exists()
    assert present(mods, (*HEAVY, "scipy.sparse", "scipy.spatial", "scipy.linalg", "tqdm")) == []


def test_rerun_loads_when_asked_for(tmp_path):
    code = (
        "from pinswarm.cli.main import main\n"
        "assert main(['simulate', 'paper-navigation', '--duration', '0.04', '--out', 'x', '--quiet', "
        "'--rerun']) == 0\n"
    )
    assert present(loaded_after(code, tmp_path), ("rerun",)) == ["rerun"]
    assert (tmp_path / "x" / "run.rrd").exists()


@pytest.mark.parametrize("service", ["agent", "monitor", "operator", "recorder", "router", "world"])
def test_a_service_process_imports_only_what_it_uses(tmp_path, service):
    mods = loaded_after(f"import pinswarm.services.{service}", tmp_path)
    assert present(mods, (*HEAVY, "scipy", "tqdm", "httpx", "cryptography")) == []
    if service != "world":  # the world writes the run record (engine, summary); the others do not
        assert present(mods, ("pydantic", "pinswarm.engine.inprocess", "pinswarm.record.chunks")) == []
    if service == "agent":  # one shard: the controller, not the monitor's network layer nor the planners
        others = ("pinswarm.components.monitor", "pinswarm.components.operator", "pinswarm.planning")
        assert present(mods, others) == []
