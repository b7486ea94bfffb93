"""The study protocol of pinswarm.experiments: no import cycles (a report imports nothing of its study),
one `run` per study (common.Study.run_study), commands rendered from the Config fields."""

import ast
import dataclasses
from pathlib import Path

import pytest

import pinswarm.experiments
from pinswarm.experiments import delay, fragmentation, missions, navigation, pin_selection
from pinswarm.experiments.common import REPLAYABLE, Study, StudyConfig
from pinswarm.network.pins import PIN_SELECTIONS

PACKAGE = Path(pinswarm.experiments.__file__).parent
STUDIES = {"pin_selection": pin_selection, "navigation": navigation, "fragmentation": fragmentation,
           "delay": delay, "missions": missions}  # fmt: skip


def _imports(path: Path) -> set[str]:
    """The pinswarm.experiments modules a file imports, at module level or inside functions."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            if node.module == "pinswarm.experiments":
                out |= {a.name for a in node.names}
            elif node.module.startswith("pinswarm.experiments."):
                out.add(node.module.split(".")[2])
        elif isinstance(node, ast.Import):
            out |= {a.name.split(".")[2] for a in node.names if a.name.startswith("pinswarm.experiments.")}
    return out


def test_the_experiments_package_has_no_import_cycle():
    graph = {p.stem: _imports(p) & {q.stem for q in PACKAGE.glob("*.py")} for p in PACKAGE.glob("*.py")}
    state: dict[str, int] = {}  # 1: on the path, 2: done

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                pytest.fail("import cycle: " + " -> ".join([*path[path.index(nxt) :], nxt]))
            if nxt not in state:
                visit(nxt, [*path, nxt])
        state[node] = 2

    for start in sorted(graph):
        if start not in state:
            visit(start, [start])
    for name in STUDIES:
        assert name not in graph[f"{name}_report"], f"{name}_report imports its study"


@pytest.mark.parametrize("name", ["pin_selection", "navigation", "fragmentation", "delay"])
def test_each_study_runs_through_the_one_protocol(name):
    mod = STUDIES[name]
    assert isinstance(mod.study, Study)
    assert mod.run == mod.study.run_study  # no copy of the run skeleton in the module
    assert mod.study.build_tasks is mod.build_tasks and mod.study.analyse is mod.analyse
    assert isinstance(mod.Config(), StudyConfig)


def test_commands_are_rendered_from_the_config_fields():
    assert pin_selection.Config().command("o") == (
        "pinswarm experiment pin-selection --runs 100 --seed 0 --sensitivity-runs 15 --out o"
    )
    assert pin_selection.Config(sensitivity_runs=0, scenario="x", duration=5.0).command() == (
        "pinswarm experiment pin-selection --runs 100 --seed 0 --duration 5.0 --sensitivity-runs 0 "
        "--scenario x"
    )
    assert delay.Config(runs=3, delays=(0, 2), ablation=False).command() == (
        "pinswarm experiment delay --runs 3 --seed 0 --delays 0,2 --no-ablation"
    )
    assert delay.Config().command().endswith("--delays 0,1,2,5,10,20")  # ablation on: no flag
    assert navigation.Config().command() == "pinswarm experiment navigation --runs 20"  # seed None: left out
    assert fragmentation.Config(scenario="paper-navigation").command() == (
        "pinswarm experiment fragmentation --runs 100 --seed 0"  # the default base scenario is left out
    )
    assert missions.Config(quick=True, runs=2).announce().startswith("missions: 2 missions")


def test_pin_selection_methods_are_registered_rules():
    assert set(pin_selection.METHODS) <= set(PIN_SELECTIONS)
    assert pin_selection.METHODS[:2] == ("gramian", "random")  # the paper's pair leads


# ------------------------------------------------------------------------------------------ replays

SHORT = pin_selection.Config(runs=6, sensitivity_runs=0, duration=2.0)


def test_a_replayed_run_is_the_run_it_replaces():
    from pinswarm.record import dumps_json

    tasks = pin_selection.build_tasks(SHORT)
    plan = pin_selection.replays(tasks)
    assert plan, "no random or degree pin equals the Gramian pin in 6 iterations"
    for i, j in list(plan.items())[:3]:
        assert tasks[i].method != tasks[j].method == "gramian"
        ref, real = pin_selection.study.simulate(tasks[j]), pin_selection.study.simulate(tasks[i])
        assert ref.pop(REPLAYABLE) and real.pop(REPLAYABLE)
        assert dumps_json(pin_selection.replay_row(tasks[i], ref)) == dumps_json(real)


def test_a_replay_is_simulated_when_its_reference_made_a_later_decision():
    tasks = pin_selection.build_tasks(SHORT)
    plan = pin_selection.replays(tasks)
    i, j = next(iter(plan.items()))
    simulated = []

    def measure(task, scenario, result):
        simulated.append(task)
        return {**pin_selection.measure(task, scenario, result), REPLAYABLE: False}

    study = dataclasses.replace(pin_selection.study, measure=measure)
    rows = study.run([tasks[j], tasks[i]], progress=False)
    assert simulated == [tasks[j], tasks[i]]  # the second run is simulated after all
    assert [r["method"] for r in rows] == [tasks[j].method, tasks[i].method]
    assert all(REPLAYABLE not in r for r in rows)
    study = dataclasses.replace(pin_selection.study, replays=lambda ts: {1: 0})
    rows = study.run([tasks[j], tasks[i]], progress=False)  # the reference is replayable: copied
    assert rows[1] == {**rows[0], "method": tasks[i].method}
