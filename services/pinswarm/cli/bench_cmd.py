"""``pinswarm bench [--quick] [--json OUT] [--only ENTRY] [--baseline REV]``: benchmarks that print
figures (never timed tests); ``pinswarm bench --readme BENCH.json`` regenerates the README's speed table."""

from __future__ import annotations

import json
import subprocess
import sys
import time

from pinswarm.bench.workloads import COMMAND_NAMES, ENGINE_NAMES
from pinswarm.cli.errors import UsageError
from pinswarm.progress import progress_bar

ENTRIES = (
    "scenarios",
    "engine_scaling",
    "pin_selection",
    "planning",
    "distributed_tick",
    "experiment_wall",
    "gateway",
    "multihost_tick",
)


# The scenarios entry's workloads, engine then whole commands.
WORKLOADS = ENGINE_NAMES + COMMAND_NAMES


def register(sub) -> None:
    p = sub.add_parser(
        "bench",
        help="run the benchmarks; print a table and write JSON",
        description="Benchmarks of real workloads (scenarios: paper-navigation, 60- and 100-agent "
        "generated obstacle maps, a minimal group with delay tables, a 10 000-agent open field under the "
        "safe model, a 2-tick `simulate` and the mission benchmark's quick set; ticks/s, agent-steps/s, "
        "real-time factor and the time per tick by phase, optionally beside a baseline commit), of the "
        "engine's scaling, pin selection, planning, the distributed tick (beside a bare zenoh barrier "
        "measured in the same run), the pin-selection study and the mission-control gateway (goal POST -> "
        "effect, SSE rate with 5 clients), and a run across three network-namespace hosts beside one host "
        "(root only).",
        epilog="Side by side with an older commit: `pinswarm bench --only scenarios --baseline 0a2b0aa "
        "--json bench.json` checks REV out in a temporary git worktree, builds its own venv (kept in "
        "~/.cache/pinswarm/bench-baseline/<sha> for the next run) and alternates the runs current, "
        "baseline, current, ...; each speed-up is the median of the per-pair ratios. Then `pinswarm bench "
        "--readme bench.json` rewrites the README's speed table from that JSON (commit and date included).",
    )
    p.add_argument("--quick", action="store_true", help="smaller sizes and fewer repeats (minutes, not tens)")
    p.add_argument("--json", dest="json_out", default=None, help="write the results to this JSON file")
    p.add_argument("--only", action="append", choices=ENTRIES, help="run only these entries (repeatable)")
    p.add_argument(
        "--baseline",
        metavar="REV",
        default=None,
        help="scenarios entry: also time the git commit REV, built in a temporary worktree and its own venv, "
        "run for run beside the current tree (A B A B ...), and report each speed-up as the median of the "
        "per-pair ratios",
    )
    p.add_argument(
        "--workload",
        action="append",
        choices=WORKLOADS,
        help="scenarios entry: time only these workloads (repeatable; default all)",
    )
    p.add_argument(
        "--readme",
        metavar="BENCH_JSON",
        default=None,
        help="run nothing: regenerate the speed table of README.md (--readme-file) from the JSON of a "
        "`pinswarm bench --only scenarios ... --json BENCH_JSON` run",
    )
    p.add_argument(
        "--readme-file", default="README.md", help="the README that --readme rewrites (default README.md)"
    )
    p.set_defaults(handler=run)


def _experiment_wall(quick: bool) -> dict:
    runs = 20 if quick else 100
    cmd = [
        sys.executable,
        "-m",
        "pinswarm.cli.main",
        "experiment",
        "pin-selection",
        "--runs",
        str(runs),
        "--jobs",
        "2",
        "--out",
        "runs/bench-pin-selection",
        "--sensitivity-runs",
        "0",
    ]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    return {"command": " ".join(cmd[3:]), "runs": runs, "seconds": wall, "exit": proc.returncode}


def _readme(args) -> int:
    from pathlib import Path

    from pinswarm.bench.scenarios import update_readme

    try:
        doc = json.loads(Path(args.readme).read_text())
        scen = doc["scenarios"] if "scenarios" in doc else doc
        scen["engine"], scen["commands"]  # noqa: B018 - a scenarios result has both
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise UsageError(f"--readme {args.readme}: not the JSON of a scenarios run ({exc})") from None
    path = Path(args.readme_file)
    try:
        text = path.read_text()
    except OSError as exc:
        raise UsageError(f"--readme-file {path}: {exc.strerror}") from None
    try:
        new = update_readme(text, scen)
    except ValueError as exc:
        raise UsageError(f"--readme-file {path}: {exc}") from None
    path.write_text(new)
    print(f"{path}: speed table regenerated from {args.readme} (commit {scen['current']['commit'][:7]})")
    return 0


def _check_rev(rev: str) -> None:
    """--baseline REV must name a commit of the current tree's repository (exit 2 otherwise)."""
    from pinswarm.bench.scenarios import BenchError, _commit_info, current_tree

    root = current_tree().root
    if root is None:
        raise UsageError("--baseline: the current tree is not a git checkout")
    try:
        _commit_info(root, rev)
    except BenchError:
        raise UsageError(f"--baseline {rev}: not a commit of {root}") from None


def run(args) -> int:
    from pinswarm.bench import measure

    if args.readme is not None:
        return _readme(args)
    only = set(args.only or ENTRIES)
    for flag, value in (("--baseline", args.baseline), ("--workload", args.workload)):
        if value is not None and "scenarios" not in only:
            raise UsageError(f"{flag} applies to the scenarios entry (add --only scenarios)")
    quick = args.quick
    results: dict = {"quick": quick}

    if args.baseline is not None:
        _check_rev(args.baseline)

    def scenarios():
        from pinswarm.bench.scenarios import scenarios_bench

        return scenarios_bench(quick, args.baseline, only=set(args.workload) if args.workload else None)

    def engine_scaling():
        sizes = (10, 100, 1000, 10_000) if quick else (10, 100, 1000, 10_000, 100_000)
        return measure.engine_scaling(sizes, repeats=2 if quick else 3)

    def distributed():
        from pinswarm.services.distributed_bench import distributed_tick

        sizes = (10,) if quick else (10, 20, 40)
        return distributed_tick(sizes, ticks=150 if quick else 300, repeats=2 if quick else 3)

    def gateway():
        from pinswarm.gateway.bench import gateway_latency

        return gateway_latency(goals=3 if quick else 5, seconds=2.0 if quick else 4.0)

    def multihost():  # across network namespaces (root), beside one host
        from pinswarm.services.netns_bench import multihost_tick

        return multihost_tick(duration=4.0 if quick else 10.0)

    entries = {
        "scenarios": scenarios,
        "engine_scaling": engine_scaling,
        "pin_selection": lambda: measure.pin_selection(repeats=3 if quick else 5),
        "planning": lambda: measure.planning(seeds=range(4) if quick else range(10)),
        "distributed_tick": distributed,
        "experiment_wall": lambda: _experiment_wall(quick),
        "gateway": gateway,
        "multihost_tick": multihost,
    }
    chosen = [name for name in entries if name in only]
    bar = progress_bar(len(chosen), unit="benchmark", desc="bench")
    from pinswarm.bench.scenarios import BenchError

    try:
        for name in chosen:
            bar.set_postfix_str(name)
            results[name] = entries[name]()
            bar.update(1)
    except BenchError as exc:
        print(f"pinswarm: error: {name}: {exc}", file=sys.stderr)
        return 1
    finally:
        bar.close()
    print(format_report(results))
    if args.json_out:
        with open(args.json_out, "w") as fh:
            json.dump(results, fh, indent=1)
    return 0


def format_report(r: dict) -> str:
    lines = []
    if "scenarios" in r:
        from pinswarm.bench.scenarios import format_scenarios

        lines.append(format_scenarios(r["scenarios"]))
    if "engine_scaling" in r:
        e = r["engine_scaling"]
        lines.append(
            "engine_scaling (in-process, full monitoring every tick, open field at constant density)"
        )
        lines.append(
            f"  {'N':>8} {'ticks':>6} {'agent-steps/s median':>22} {'min':>12} {'max':>12} {'peak MB':>8} "
            f"{'paper model':>12} {'safe/paper time':>16}"
        )
        for row in e["rows"]:
            s = row["agent_steps_per_s"]
            lines.append(
                f"  {row['n']:>8} {row['ticks']:>6} {s['median']:>22,.0f} {s['min']:>12,.0f} "
                f"{s['max']:>12,.0f} {row['peak_traced_mb']:>8.1f} "
                f"{row['paper_agent_steps_per_s']['median']:>12,.0f} "
                f"{row['safe_cost_ratio']['median']:>15.2f}x"
            )
        lines.append(f"  fitted exponent of cost per tick vs N (N >= 100): {e['cost_exponent']:.3f}")
    if "pin_selection" in r:
        lines.append("pin_selection (Gramian, T = |S|)")
        for row in r["pin_selection"]["rows"]:
            s = row["seconds"]
            lines.append(
                f"  |S| = {row['size']:>5}: median {s['median'] * 1e3:8.2f} ms "
                f"(min {s['min'] * 1e3:.2f}, max {s['max'] * 1e3:.2f})"
            )
    if "planning" in r:
        lines.append("planning (same maps and seeds)")
        for row in r["planning"]["rows"]:
            lines.append(
                f"  {row['backend']:>6} {row['planner']:<11} {row['setting']:<8} "
                f"solved {row['solved']:>3}/{row['runs']:<3} median {row['median_ms']:8.2f} ms  "
                f"length {row['median_length']:.2f} m (mean {row['mean_length']:.2f})"
            )
        for k, v in r["planning"]["ratios"].items():
            lines.append(
                f"  ratio {k}: time {v['time_ratio']:.2f}x, length {v['length_ratio']:.6f}x "
                f"(mean {v['mean_length_ratio']:.4f}x)"
            )
    if "distributed_tick" in r:
        lines.append("distributed_tick (pinswarm up vs bare zenoh barrier, same run)")
        for row in r["distributed_tick"]["rows"]:
            lines.append(
                f"  N={row['n']:>3} K={row['agents_per_process']} ({row['processes']} procs): "
                f"up {row['up_ticks_per_s']['median']:7.1f} ticks/s, barrier with as many processes "
                f"{row['barrier_same_processes_ticks_per_s']['median']:7.1f}: "
                f"ratio {row['ratio']['median']:.3f} "
                f"[{row['ratio']['min']:.3f}, {row['ratio']['max']:.3f}]; barrier with one replier per shard "
                f"{row['barrier_one_replier_per_shard_ticks_per_s']['median']:7.1f}: "
                f"ratio {row['ratio_vs_one_replier_per_shard']['median']:.3f}"
            )
    if "experiment_wall" in r:
        x = r["experiment_wall"]
        lines.append(
            f"experiment_wall: `pinswarm {x['command']}` took {x['seconds']:.1f} s (exit {x['exit']})"
        )
    if "gateway" in r:
        g = r["gateway"]
        post, eff, margin = (
            g["goal_post_response_s"],
            g["goal_post_to_effect_in_state_s"],
            g["promised_margin_s"],
        )
        lines.append(f"gateway ({g['mission']})")
        lines.append(
            f"  goal POST answered in {post['median'] * 1e3:.1f} ms median (max {post['max'] * 1e3:.1f}); "
            f"promised tick in state {eff['median']:.3f} s after the POST (max {eff['max']:.3f}), "
            f"margin {margin['median']:.3f} s; promises held {g['promises_held']}/{g['goals']}"
        )
        for rate, per_client in g["sse_states_per_s"].items():
            lines.append(
                f"  SSE rate={rate}: {g['sse_clients']} clients at once, "
                f"{min(per_client):.2f}-{max(per_client):.2f} states/s each"
            )
    if "multihost_tick" in r:
        m = r["multihost_tick"]
        lines.append(f"multihost_tick ({m['scenario']}, {m['ticks']} ticks, K={m['agents_per_process']})")
        across = (
            f"across 3 namespace hosts over TLS {m['namespaces_tls_ticks_per_s']:.1f} ticks/s "
            f"(ratio {m['ratio']:.3f} to one host)"
            if "namespaces_tls_ticks_per_s" in m
            else f"across namespaces: skipped ({m['namespaces_skipped']})"
        )
        lines.append(
            f"  one host {m['single_host_ticks_per_s']:.1f} ticks/s; 3 loopback hosts plaintext "
            f"{m['loopback_tcp_ticks_per_s']:.1f}, TLS {m['loopback_tls_ticks_per_s']:.1f} ticks/s "
            f"(TLS/plaintext {m['tls_over_tcp']:.3f}); {across}"
        )
    if not lines:
        raise UsageError("--only: nothing selected")
    return "\n".join(lines)
