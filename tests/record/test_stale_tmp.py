"""A writer killed between the two renames of a record leaves ``.tmp-run.json.PID``: the next write of a
record to that folder removes it (issue 31, leftovers)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap

import numpy as np

from pinswarm.record import load_run
from pinswarm.record.files import atomic_write_text
from pinswarm.record.store import write_run

KILLED_BETWEEN_RENAMES = textwrap.dedent(
    """
    import os, signal, sys
    import numpy as np
    from pinswarm.record import store

    real = os.replace
    calls = []

    def replace(src, dst):
        calls.append(dst)
        if len(calls) == 2:  # run.npz is in place; run.json is still under its temporary name
            os.kill(os.getpid(), signal.SIGKILL)
        real(src, dst)

    store.os.replace = replace
    store.write_run(sys.argv[1], {"t": np.arange(3.0)}, {"scenario": {"name": "x"}}, run_id="killed")
    """
)


def _arrays():
    return {"t": np.arange(5.0)}


def test_a_kill_between_the_renames_leaves_a_temporary_file_the_next_write_removes(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    proc = subprocess.Popen([sys.executable, "-c", KILLED_BETWEEN_RENAMES, str(out)], stderr=subprocess.PIPE)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL, err
    left = sorted(p.name for p in out.iterdir())
    assert left == [f".tmp-run.json.{proc.pid}", "run.npz"], left  # the leftover the issue describes

    write_run(out, _arrays(), {"scenario": {"name": "again"}}, run_id="again")
    assert sorted(p.name for p in out.iterdir()) == ["run.json", "run.npz"]
    arrays, doc = load_run(out)
    assert doc["run_id"] == "again" and arrays["t"].tolist() == list(range(5))


def test_a_write_under_way_in_a_running_process_is_left_alone(tmp_path):
    """Only the temporary files of writers that have ended go: a running writer's file stays."""
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        busy = tmp_path / f".tmp-mission.json.{sleeper.pid}"
        busy.write_text("{}")
        stale = tmp_path / ".tmp-mission.json.999999999"  # above any pid_max: no such process
        stale.write_text("{}")
        atomic_write_text(tmp_path / "mission.json", "{}")
        assert busy.exists() and not stale.exists()
        assert (tmp_path / "mission.json").read_text() == "{}"
    finally:
        sleeper.kill()
        sleeper.wait(timeout=10)
    assert os.path.exists(tmp_path / "mission.json")
