"""`pinswarm bench --only scenarios`: the pure parts (ratios, phase accounting, README table, run order,
the baseline worktree's life) and a smoke run of the harness on a tiny workload (structure, not speed)."""

import json
import subprocess
import sys
import types

import pytest

from pinswarm.bench import harness, scenarios, workloads
from pinswarm.bench.synthetic import open_field_mapping
from pinswarm.cli.bench_cmd import WORKLOADS
from pinswarm.cli.main import main


def test_speedup_is_the_median_of_per_pair_ratios():
    s = scenarios.speedup([1.0, 2.0, 4.0], [2.0, 2.0, 2.0])
    assert s["per_pair"] == [2.0, 1.0, 0.5]
    assert (s["median"], s["min"], s["max"], s["repeats"]) == (1.0, 0.5, 2.0, 3)
    with pytest.raises(ValueError):
        scenarios.speedup([1.0], [1.0, 2.0])


def test_phase_clock_counts_nested_time_once_and_never_more_than_the_total():
    now = [0.0]
    clock = harness.PhaseClock(clock=lambda: now[0])

    def inner():
        now[0] += 2.0

    timed_inner = clock.wrap("safety", inner)

    def outer():
        now[0] += 1.0
        timed_inner()
        now[0] += 3.0

    timed_outer = clock.wrap("controller", outer)
    start = now[0]
    timed_outer()
    now[0] += 0.5  # the kernel's own time: no phase
    total = now[0] - start
    assert clock.seconds == {"safety": 2.0, "controller": 4.0}
    assert clock.calls == {"safety": 1, "controller": 1}
    split = harness.phase_split(clock.seconds, total, ticks=2)
    assert split["ms_per_tick"] == {"safety": 1000.0, "controller": 2000.0, "other": 250.0}
    assert split["accounted_s"] <= total
    # Timers that (by rounding) account for more than the total leave 'other' at 0, never negative.
    assert harness.phase_split({"a": 1.0}, 0.9, ticks=1)["ms_per_tick"]["other"] == 0.0


def test_install_wraps_existing_targets_names_missing_ones_and_undoes(monkeypatch):
    mod = types.ModuleType("fake_phases")

    def sense(x):
        return x + 1

    class World:
        def step(self, u):
            return u * 2

        @staticmethod
        def helper():
            return "h"

    mod.sense, mod.World = sense, World
    step = World.__dict__["step"]
    monkeypatch.setitem(sys.modules, "fake_phases", mod)
    clock = harness.PhaseClock()
    phases = (
        ("sense", "fake_phases", "sense"),
        ("world", "fake_phases", "World.step"),
        ("helper", "fake_phases", "World.helper"),
        ("gone", "fake_phases", "NoSuch.step"),
        ("nomod", "fake_phases_absent", "x"),
    )
    restore, missing = harness.install(clock, phases)
    assert set(missing) == {"gone", "nomod"}
    assert mod.sense(1) == 2 and World().step(3) == 6 and World.helper() == "h"
    assert clock.calls == {"sense": 1, "world": 1, "helper": 1}
    restore()
    assert mod.sense is sense and World.__dict__["step"] is step
    assert isinstance(World.__dict__["helper"], staticmethod)
    World().step(1)
    assert clock.calls["world"] == 1  # unwrapped again


def test_every_phase_target_exists_in_this_tree():
    # When a phase function moves (a compiled kernel, a rename), update harness.PHASES with it: a
    # missing target only shows as 'not measured' in the bench output, its time lumped into 'other'.
    clock = harness.PhaseClock()
    restore, missing = harness.install(clock)
    restore()
    assert missing == {}


def tiny_spec(tmp_path, name="tiny", phases=True):
    spec = {
        "name": name,
        "label": "tiny open field",
        "mapping": open_field_mapping(6, ticks=4),
        "ticks": 2,
        "warmup": 1,
        "record": True,
        "phases": phases,
    }
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(spec))
    return spec, path


def test_harness_script_times_a_tiny_workload_with_its_phase_split(tmp_path):
    _, path = tiny_spec(tmp_path)
    out = tmp_path / "out.json"
    proc = subprocess.run(
        [sys.executable, "-P", harness.__file__, str(path), str(out)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    r = json.loads(out.read_text())
    assert (r["n_agents"], r["ticks"], r["warmup"], r["delay_ticks"]) == (6, 2, 1, 1)
    assert r["seconds"] > 0 and r["build_s"] > 0
    ph = r["phases"]
    assert ph["missing"] == {}
    assert set(ph["ms_per_tick"]) == {*harness.PHASE_NAMES, "other"}
    assert ph["accounted_s"] * 1e3 / 2 <= ph["total_ms_per_tick"] + 1e-9
    assert ph["calls_per_tick"]["controller"] == 1.0 and ph["calls_per_tick"]["operator"] == 2.0


def test_engine_workload_side_by_side_and_the_report(tmp_path):
    # Both "trees" are this one: the structure of a run with a baseline, not a speed.
    cur = scenarios.current_tree()
    base = scenarios.Tree(
        "baseline", sys.executable, cur.pinswarm, "b" * 40, "2025-01-01T00:00:00+00:00", "", None
    )
    spec, _ = tiny_spec(tmp_path, phases=False)
    entry = scenarios.time_engine(spec, [cur, base], 1, tmp_path, log=lambda _: None)
    for label in ("current", "baseline"):
        fig = entry[label]
        assert fig["n_agents"] == 6 and fig["ticks"] == 2
        assert fig["agent_steps_per_s"]["median"] == pytest.approx(6 * fig["ticks_per_s"]["median"])
        assert fig["real_time_factor"]["median"] == pytest.approx(0.02 * fig["ticks_per_s"]["median"])
        assert "phases" in fig
    assert entry["speedup"]["repeats"] == 1
    doc = {
        "quick": True,
        "date": "2025-01-02 03:04 UTC",
        "loadavg_start": [1.0, 1.0, 1.0],
        "loadavg_end": [2.0, 1.0, 1.0],
        "current": cur.doc(),
        "baseline": base.doc(),
        "baseline_rev": "bbbbbbb",
        "engine": [entry, {"name": "broken", "label": "a broken one", "error": "baseline: harness exit 1"}],
        "commands": [
            {
                "name": "simulate-2-ticks",
                "label": "simulate",
                "argv": ["simulate", "paper-navigation", "--duration", "0.04", "--out", "{out}", "--quiet"],
                "pairs": 2,
                "current": {"seconds": scenarios.stats([1.0, 1.2])},
                "baseline": {"seconds": scenarios.stats([2.0, 2.4])},
                "speedup": scenarios.speedup([1.0, 1.2], [2.0, 2.4]),
            }
        ],
    }
    text = scenarios.format_scenarios(doc)
    assert "tiny" in text and "vs baseline bbbbbbb" in text and "broken" in text
    assert "command `pinswarm simulate paper-navigation --duration 0.04`: 1.10 s median of 2" in text
    assert "speed-up 2.00x [2.00, 2.00]" in text
    readme = "intro\n" + scenarios.README_BEGIN + "\nstale row\n" + scenarios.README_END + "\nafter\n"
    new = scenarios.update_readme(readme, doc)
    assert (
        "stale row" not in new
        and new.startswith("intro\n")
        and new.endswith(scenarios.README_END + "\nafter\n")
    )
    assert f"at commit `{cur.commit[:7]}" in new and "run 2025-01-02 03:04 UTC" in new
    assert "--quick --baseline bbbbbbb" in new and "load average 1.0-2.0" in new
    assert (
        "| `pinswarm simulate paper-navigation --duration 0.04` (whole command) | 1.10 s (median of 2)" in new
    )
    assert "2.00x [2.00, 2.00] (2.20 s)" in new
    assert "| a broken one | error: baseline: harness exit 1 |" in new
    with pytest.raises(ValueError):
        scenarios.update_readme("no markers", doc)

    # The CLI's --readme: the same rows into a file, from the JSON of a run.
    bench_json, readme_file = tmp_path / "bench.json", tmp_path / "README.md"
    bench_json.write_text(json.dumps({"quick": True, "scenarios": doc}))
    readme_file.write_text(readme)
    assert main(["bench", "--readme", str(bench_json), "--readme-file", str(readme_file)]) == 0
    assert readme_file.read_text() == new


def test_runs_alternate_current_and_baseline_and_only_the_first_pair_is_instrumented(tmp_path, monkeypatch):
    calls = []

    def fake(tree, spec_path, out_path, workdir, timeout=0):
        spec = json.loads(spec_path.read_text())
        calls.append((tree.label, spec["phases"]))
        r = {"n_agents": 2, "ticks": 10, "dt": 0.02, "seconds": 1.0 if tree.label == "current" else 3.0}
        r["build_s"] = 0.1
        if spec["phases"]:
            r["phases"] = harness.phase_split({"sense": 0.5}, 1.0, 10)
        return r

    monkeypatch.setattr(scenarios, "run_harness", fake)
    trees = [
        scenarios.Tree(label, sys.executable, [], "x", "", "", None) for label in ("current", "baseline")
    ]
    spec, _ = tiny_spec(tmp_path)
    entry = scenarios.time_engine(spec, trees, 3, tmp_path, log=lambda _: None)
    assert calls == [("current", True), ("baseline", True)] + [("current", False), ("baseline", False)] * 2
    assert entry["speedup"]["median"] == 3.0 and entry["speedup"]["repeats"] == 3
    assert entry["current"]["phases"]["ms_per_tick"]["sense"] == 50.0


def git(repo, *args):
    return subprocess.run(["git", "-C", str(repo), *args], check=True, capture_output=True, text=True).stdout


def test_baseline_worktree_is_removed_after_each_use_and_its_venv_built_once(tmp_path, monkeypatch):
    repo = tmp_path / "repo"
    repo.mkdir()
    git(repo, "init", "-q")
    (repo / "f.txt").write_text("x")
    git(repo, "add", ".")
    git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "first")
    sha = git(repo, "rev-parse", "HEAD").strip()
    builds = []

    def fake_run(cmd, timeout, what):
        builds.append(what)
        if "venv" in what:
            (tmp_path / "cache" / sha / "venv").mkdir(parents=True)

    monkeypatch.setattr(scenarios, "_run_checked", fake_run)
    cache = tmp_path / "cache"
    for _ in range(2):
        with scenarios.baseline_tree("HEAD", repo, cache=cache, log=lambda _: None) as tree:
            assert tree.commit == sha and tree.label == "baseline"
            assert (cache / sha / "tree" / "f.txt").exists()
            assert str(cache / sha / "tree") in git(repo, "worktree", "list")
        assert not (cache / sha / "tree").exists()
        assert str(cache / sha / "tree") not in git(repo, "worktree", "list")
    assert builds == ["python -m venv", f"pip install -e {cache / sha / 'tree'}"]  # once, then cached


def test_cli_rejects_baseline_flags_outside_scenarios_and_unknown_revisions(capsys):
    assert main(["bench", "--only", "pin_selection", "--baseline", "HEAD"]) == 2
    assert "--baseline applies to the scenarios entry" in capsys.readouterr().err
    assert main(["bench", "--only", "scenarios", "--baseline", "no-such-rev-xyz"]) == 2
    assert "not a commit" in capsys.readouterr().err


def test_the_cli_lists_every_workload_and_the_readme_has_its_generated_block():
    assert WORKLOADS == workloads.ENGINE_NAMES + workloads.COMMAND_NAMES
    assert set(workloads.TICKS) == set(workloads.ENGINE_NAMES)
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    assert readme.index(scenarios.README_BEGIN) < readme.index(scenarios.README_END)


def test_workloads_are_the_designed_missions_and_hold_their_ticks():
    from pinswarm.experiments.missions import Config, design
    from pinswarm.scenario import parse_scenario

    d = design(Config())
    assert (d[23].family, d[23].n_agents, d[23].operators) == ("mixed", 60, 4)
    assert (d[71].family, d[71].n_agents, d[71].operators) == ("mixed", 60, 1)
    specs = workloads.engine_workloads(True, {"paper-navigation", "open-field-10000-safe"})
    assert [s["name"] for s in specs] == ["paper-navigation", "open-field-10000-safe"]
    for s in specs:
        sc = parse_scenario(s["mapping"], source="<test>")
        assert sc.n_ticks >= s["warmup"] + s["ticks"]
    assert parse_scenario(specs[1]["mapping"], source="<t>").params.model == "safe"
    # duration is raised to hold the ticks, never lowered
    assert workloads._with_ticks({"world": {"dt": 0.02, "duration": 1.0}}, 99, 1)["world"]["duration"] == 2.0
    assert workloads._with_ticks({"world": {"dt": 0.02, "duration": 9.0}}, 99, 1)["world"]["duration"] == 9.0
    (minimal,) = workloads.engine_workloads(True, {"mission-60-minimal-delay"})
    sc = parse_scenario(minimal["mapping"], source="<test>")
    assert (sc.n_agents, sc.delay_ticks, sc.n_min) == (60, 2, 60)  # one group, minimal (< 2 N_min)
    assert minimal["about"]["design_index"] == 71
