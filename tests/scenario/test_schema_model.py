"""The format declared once: the docs' ranges table, the JSON Schema, every error at once, the
registries, and the estimate checked against a real run."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pinswarm.engine import Engine
from pinswarm.network.pins import DENSE_PIN_LIMIT, PIN_SELECTIONS, PinMethod, select_pin_in_graph
from pinswarm.registry import RegistryError
from pinswarm.scenario import ScenarioError, load_scenario, parse_scenario
from pinswarm.scenario.estimate import check_resources, estimate
from pinswarm.scenario.model import json_schema, ranges_table

DOC = Path(__file__).resolve().parents[2] / "docs" / "scenario-format.md"


def small() -> dict:
    return {
        "agents": {"count": 3, "positions": [[0, 0], [0.5, 0], [1, 0]]},
        "goal": {"position": [5, 0]},
        "world": {"bounds": {"xmin": -1, "xmax": 10, "ymin": -2, "ymax": 2}, "duration": 0.5},
    }


def test_docs_ranges_table_is_the_models():
    text = DOC.read_text()
    begin, end = "<!-- ranges:begin -->\n", "<!-- ranges:end -->"
    table = text[text.index(begin) + len(begin) : text.index(end)]
    assert table == ranges_table(), "regenerate with `pinswarm scenarios schema --markdown`"


def test_json_schema_lists_the_registry_and_ranges():
    schema = json.loads(json.dumps(json_schema()))
    control = schema["$defs"]["Control"]["properties"]
    assert control["pin_selection"]["enum"] == list(PIN_SELECTIONS.names())
    world = schema["$defs"]["World"]["properties"]
    assert world["duration"]["maximum"] == 86_400 and world["dt"]["minimum"] == 1e-4
    assert schema["$defs"]["Agents"]["additionalProperties"] is False


def test_every_error_at_once_both_passes():
    m = small()
    m["world"]["dt"] = 5e-324
    m["control"] = {"split": 1, "operators": 9}
    m["agents"]["count"] = True
    with pytest.raises(ScenarioError) as info:
        parse_scenario(m)
    fields = [f for f, _ in info.value.errors]
    assert {"world.dt", "control.split", "agents.count"} <= set(fields)
    m = small()
    m["control"] = {"operators": 9}
    m["faults"] = {"agent": [{"id": 7, "at": 0.1}]}
    m["goal"]["position"] = [50, 0]
    with pytest.raises(ScenarioError) as info:
        parse_scenario(m)
    assert {"control.operators", "faults.agent[0].id", "world.bounds"} <= {f for f, _ in info.value.errors}


def test_numbers_are_not_booleans_and_booleans_not_numbers():
    for key, value in (("world.duration", True), ("goal.position", [True, 1.0]), ("control.split", 1)):
        with pytest.raises(ScenarioError) as info:
            parse_scenario(small(), overrides={key: value})
        assert info.value.field.startswith(key)


def test_numpy_and_tuples_still_accepted():
    s = parse_scenario(
        small(), overrides={"goal.position": (np.float64(4.0), np.int64(1)), "seed": np.int64(3)}
    )
    assert s.goal == (4.0, 1.0) and s.seed == 3


def test_round_trip_of_every_bundled_scenario_through_json():
    for name in ("paper-navigation", "paper-pin-selection", "showcase-60"):
        s = load_scenario(name)
        assert parse_scenario(json.loads(json.dumps(s.to_dict()))) == s


def test_record_estimate_matches_a_real_run():
    s = parse_scenario(small(), overrides={"world.record_every": 3, "world.comm_delay": 0.04})
    arrays = Engine(s).run().arrays
    est = estimate(s)
    assert est.record_rows == len(arrays["tick"])
    assert est.record_bytes == sum(a.nbytes for a in arrays.values())


def test_estimate_refuses_a_large_minimal_group_naming_the_count():
    m = small()
    m["agents"] = {
        "count": 3000,
        "region": {"xmin": 0, "xmax": 70, "ymin": -1, "ymax": 1},
        "start": "lattice",
    }
    m["world"]["bounds"] = {"xmin": -1, "xmax": 80, "ymin": -40, "ymax": 40}
    m["goal"]["position"] = [75, 0]
    m["agents"]["region"] = {"xmin": 0, "xmax": 70, "ymin": -35, "ymax": 35}
    s = parse_scenario(m)
    with pytest.raises(ScenarioError) as info:
        check_resources(s, memory_limit=2**30)
    assert info.value.field == "agents.count" and "freshest-state tables" in str(info.value)
    assert check_resources(s.replace(delay_ticks=0), memory_limit=2**30).table_bytes == 0


def test_unknown_pin_method_and_conflicting_registration():
    with pytest.raises(RegistryError, match="unknown pin selection method 'best'"):
        PIN_SELECTIONS.get("best")
    with pytest.raises(RegistryError, match="already registered"):
        PIN_SELECTIONS.register(PinMethod("gramian", dense=lambda a, ids, rng, h: int(ids[0])))


def test_method_without_a_large_form_raises_above_the_limit():
    PIN_SELECTIONS.register(PinMethod("test_small_only", dense=lambda a, ids, rng, h: int(ids[0])))
    n = DENSE_PIN_LIMIT + 1
    ids = np.arange(n)
    edges = np.stack([ids[:-1], ids[1:]], axis=1)
    assert select_pin_in_graph("test_small_only", ids[:10], edges) == 0
    with pytest.raises(ValueError, match="no large-group form"):
        select_pin_in_graph("test_small_only", ids, edges)
    assert select_pin_in_graph("degree", ids, edges) == 1  # the built-ins keep theirs
    m = small()
    m["agents"] = {"count": n, "region": {"xmin": 0, "xmax": 60, "ymin": 0, "ymax": 60}, "start": "lattice"}
    m["world"]["bounds"] = {"xmin": -1, "xmax": 100, "ymin": -1, "ymax": 61}
    m["goal"]["position"] = [90, 30]
    m["control"] = {"pin_selection": "test_small_only"}
    with pytest.raises(ScenarioError) as info:
        parse_scenario(m)
    assert info.value.field == "control.pin_selection" and "large-group form" in info.value.message


def test_show_prints_a_template_that_checks(tmp_path, capsys):
    from pinswarm.cli.main import main

    assert main(["scenarios", "show", "paper-navigation"]) == 0
    template = capsys.readouterr().out
    assert "# planner_max_iterations = 20000  # [1, 200 000]" in template
    path = tmp_path / "mine.toml"
    path.write_text(template)
    assert load_scenario(str(path)) == load_scenario("paper-navigation")
    assert main(["scenarios", "check", str(path)]) == 0
    assert "estimate:" in capsys.readouterr().out
    assert main(["scenarios", "show", "../etc/passwd"]) == 2
