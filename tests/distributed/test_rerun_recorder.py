"""`pinswarm up --rerun` (recorder service over zenoh) records the timeline `simulate --rerun` records."""

import json
import sys
from pathlib import Path

from pinswarm.timeline import entities as ent

from .helpers import cli, free_port, kill_leftovers

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "timeline"))
from timeline_rrd_reader import content, read_rrd  # noqa: E402


def test_up_rerun_matches_simulate_rerun_through_the_reader(tmp_path):
    args = ("paper-navigation", "--duration", "6")
    sim, up = tmp_path / "sim", tmp_path / "up"
    proc = cli("simulate", *args, "--out", str(sim), "--quiet", "--rerun")
    assert proc.returncode == 0, proc.stderr
    proc = cli(
        "up", *args, "--out", str(up), "--rerun", "--agents-per-process", "5", "--port", str(free_port())
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    live = content(read_rrd(up / "run.rrd"))
    batch = content(read_rrd(sim / "run.rrd"))
    # The distributed run adds the runtime's tick latency; everything else is the same timeline.
    assert ent.TICK_LATENCY in live
    latency = live.pop(ent.TICK_LATENCY)
    assert len(latency[1]["Scalars:scalars"]) == 300
    assert live.keys() == batch.keys()
    for path in batch:
        assert live[path] == batch[path], path
    pids = json.loads((up / ".pinswarm" / "processes.json").read_text())["pids"].values()
    assert kill_leftovers(pids) == []
