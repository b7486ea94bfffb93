"""The central test: the distributed wiring reproduces the in-process engine exactly (docs/model.md §1)."""

import json

import numpy as np
import pytest

from pinswarm.record import load_run

from .helpers import assert_same_record, cli, free_port, kill_leftovers


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    runs = {}

    def get(delay: int):
        if delay not in runs:
            out = tmp_path_factory.mktemp(f"sim-d{delay}")
            proc = cli(
                "simulate", "paper-navigation", "--out", str(out), "--delay-ticks", str(delay), "--quiet"
            )
            assert proc.returncode == 0, proc.stderr
            runs[delay] = out
        return runs[delay]

    return get


@pytest.mark.parametrize(("delay", "per_process"), [(1, 1), (3, 5)])
def test_up_equals_simulate_bit_for_bit(reference, tmp_path, delay, per_process):
    out = tmp_path / "up"
    proc = cli(
        "up",
        "paper-navigation",
        "--out",
        str(out),
        "--delay-ticks",
        str(delay),
        "--agents-per-process",
        str(per_process),
        "--port",
        str(free_port()),
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    ref = reference(delay)
    assert_same_record(out, ref)
    a, doc_up = load_run(out)
    _, doc_sim = load_run(ref)
    assert doc_up["events"] == doc_sim["events"]
    assert doc_up["summary"] == doc_sim["summary"]
    # The run exercised what makes the comparison meaningful: splits, merges, minimal groups and the
    # safety filter binding.
    assert doc_up["summary"]["splits"] >= 1 and doc_up["summary"]["merges"] >= 1
    assert (a["safety"] >= 2).any() and doc_up["summary"]["model"] == "safe"
    assert a["minimal"].any()
    assert np.isfinite(a["q_vn"]).any()
    assert doc_up["runtime"]["dropped_messages"] and sum(doc_up["runtime"]["dropped_messages"].values()) == 0
    pids = json.loads((out / ".pinswarm" / "processes.json").read_text())["pids"].values()
    assert kill_leftovers(pids) == []


def test_up_equals_simulate_while_a_straggler_is_led_back(tmp_path):
    """The safe model's rejoin routes (Reference.rejoin) cross the wire: up equals simulate bit for bit."""
    scenario = "tests/scenarios/straggler-behind-wall.toml"
    sim, up = tmp_path / "sim", tmp_path / "up"
    proc = cli("simulate", scenario, "--out", str(sim), "--delay-ticks", "2", "--quiet")
    assert proc.returncode == 0, proc.stderr
    proc = cli(
        "up",
        scenario,
        "--out",
        str(up),
        "--delay-ticks",
        "2",
        "--agents-per-process",
        "2",
        "--port",
        str(free_port()),
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert_same_record(up, sim)
    _, doc_up = load_run(up)
    _, doc_sim = load_run(sim)
    assert doc_up["events"] == doc_sim["events"]
    assert any(e["kind"] == "rejoin" for e in doc_up["events"])
    pids = json.loads((up / ".pinswarm" / "processes.json").read_text())["pids"].values()
    assert kill_leftovers(pids) == []
