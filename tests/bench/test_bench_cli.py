"""`pinswarm bench`: real (small) measurements land in the JSON and the printed table."""

import json
import subprocess
import sys

from pinswarm.bench.measure import stats
from pinswarm.cli.bench_cmd import format_report


def test_pin_selection_entry_writes_json_with_spread_per_size(tmp_path):
    out = tmp_path / "bench.json"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "pinswarm.cli.main",
            "bench",
            "--quick",
            "--only",
            "pin_selection",
            "--json",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(out.read_text())
    rows = doc["pin_selection"]["rows"]
    assert [r["size"] for r in rows] == [10, 100, 1000]
    for r in rows:
        s = r["seconds"]
        assert 0 < s["min"] <= s["median"] <= s["max"] and s["repeats"] == 3
    assert "pin_selection" in proc.stdout


def test_unknown_entry_is_a_usage_error():
    proc = subprocess.run(
        [sys.executable, "-m", "pinswarm.cli.main", "bench", "--only", "warp_drive"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2 and "warp_drive" in proc.stderr


def test_distributed_rows_print_both_barrier_ratios():
    row = {
        "n": 10,
        "agents_per_process": 1,
        "processes": 15,
        "up_ticks_per_s": stats([100.0, 120.0]),
        "barrier_same_processes_ticks_per_s": stats([400.0, 500.0]),
        "barrier_one_replier_per_shard_ticks_per_s": stats([800.0]),
        "ratio": stats([0.25, 0.24]),
        "ratio_vs_one_replier_per_shard": stats([0.14]),
    }
    assert stats([3.0, 1.0, 2.0]) == {"median": 2.0, "min": 1.0, "max": 3.0, "repeats": 3}
    text = format_report({"distributed_tick": {"rows": [row]}})
    assert "N= 10 K=1 (15 procs)" in text
    assert "ratio 0.245 [0.240, 0.250]" in text
    assert "ratio 0.140" in text
