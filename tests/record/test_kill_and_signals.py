"""Records that survive: kill -9 keeps a readable prefix, SIGTERM / SIGINT stop a run honestly.

Real processes throughout: ``pinswarm simulate`` and ``pinswarm up`` (a real router and 15 services),
killed by PID mid-run.
"""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest

from pinswarm.record import load_run
from tests.distributed.helpers import COMPARED, free_port, kill_leftovers, manifest

from .helpers import assert_prefix, cli, start, wait_for_chunks

ALL = ("t", "tick", "q", "p", "u", "u_nominal", "safety", "group", "pin", "minimal", "metric", "q_ref")


@pytest.fixture(scope="module")
def full(tmp_path_factory):
    """The whole fault-free run of paper-navigation (the reference every prefix is checked against)."""
    out = tmp_path_factory.mktemp("full")
    proc = cli("simulate", "paper-navigation", "--out", str(out), "--quiet", "--force")
    assert proc.returncode == 0, proc.stderr
    return load_run(out)


def test_kill9_of_simulate_keeps_a_bit_exact_prefix(full, tmp_path):
    out = tmp_path / "run"
    proc = start("simulate", "paper-navigation", "--out", str(out), "--quiet")
    wait_for_chunks(out, 2, proc)
    os.kill(proc.pid, signal.SIGKILL)
    assert proc.wait(timeout=30) == -signal.SIGKILL
    arrays, doc = load_run(out)
    assert doc["partial"] is True and doc["last_tick"] == int(arrays["tick"][-1])
    assert doc["scenario"] == full[1]["scenario"]
    rows = assert_prefix(arrays, full[0], ALL + ("q_vn", "p_vn", "stranded"))
    assert doc["events"] == [e for e in full[1]["events"] if e["tick"] <= doc["last_tick"]]
    assert rows >= 2


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_stops_simulate_with_an_interrupted_record(full, tmp_path, sig):
    out = tmp_path / "run"
    proc = start("simulate", "paper-navigation", "--out", str(out), "--quiet")
    wait_for_chunks(out, 1, proc)
    os.kill(proc.pid, sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + sig, err
    name = signal.Signals(sig).name
    assert f"interrupted by {name}" in err and "run failed" not in err and "Traceback" not in err
    arrays, doc = load_run(out)  # a complete, digest-checked record of the ticks run
    assert "partial" not in doc and doc["interrupted"]["by"] == name
    done = doc["interrupted"]["completed_ticks"]
    assert assert_prefix(arrays, full[0], ALL) == done
    assert doc["summary"]["splits"] >= 0 and not (out / "chunks").exists()


def _up(out, *extra):
    return start("up", "paper-navigation", "--out", str(out), "--port", str(free_port()), *extra)


def test_kill9_of_the_world_keeps_a_bit_exact_prefix(full, tmp_path):
    """kill -9 of the world service in `pinswarm up`: the record up to its last flushed tick is kept,
    equals simulate's first rows bit for bit, and `up` says the world was killed."""
    out = tmp_path / "up"
    proc = _up(out)
    try:
        pids = manifest(out)["pids"]
        wait_for_chunks(out, 2, proc)
        os.kill(pids["world"], signal.SIGKILL)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert kill_leftovers(manifest(out)["pids"].values()) == []
    assert proc.returncode == 1, err
    assert "world (killed by SIGKILL)" in err and "died: none" not in err
    arrays, doc = load_run(out)
    assert doc["partial"] and doc["wiring"] == "zenoh"
    assert f"kept up to tick {doc['last_tick']}" in err
    assert_prefix(arrays, full[0], (*COMPARED, "tick"))


def test_sigterm_of_up_is_an_interruption_not_a_failure(full, tmp_path):
    out = tmp_path / "up"
    proc = _up(out)
    try:
        manifest(out)
        wait_for_chunks(out, 1, proc)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert kill_leftovers(manifest(out)["pids"].values()) == []
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "interrupted by SIGTERM" in err and "run failed" not in err
    arrays, doc = load_run(out)
    assert "partial" not in doc and doc["interrupted"]["by"] == "signal"
    ticks = doc["runtime"]["completed_ticks"]
    assert 0 < ticks < 4000 and len(arrays["tick"]) <= ticks
    assert_prefix(arrays, full[0], (*COMPARED, "tick"))
    assert np.isfinite(arrays["q"]).all()
