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


def test_gateway_rows_print_latency_promises_and_sse_rates():
    g = {
        "mission": "paper-navigation, realtime, 10 agents, 5 per process",
        "goals": 5,
        "goal_post_response_s": stats([0.004, 0.003, 0.024]),
        "goal_post_to_effect_in_state_s": stats([0.265, 0.209, 0.272]),
        "promised_margin_s": stats([0.26, 0.26]),
        "promises_held": 4,
        "sse_clients": 5,
        "sse_states_per_s": {"20": [17.0, 16.75, 17.25], "50": [40.5, 39.0]},
    }
    text = format_report({"gateway": g})
    assert "goal POST answered in 4.0 ms median (max 24.0)" in text
    assert "0.265 s after the POST (max 0.272), margin 0.260 s; promises held 4/5" in text
    assert "SSE rate=20: 5 clients at once, 16.75-17.25 states/s each" in text
    assert "SSE rate=50: 5 clients at once, 39.00-40.50 states/s each" in text
