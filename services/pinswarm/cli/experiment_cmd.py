"""``pinswarm experiment STUDY``: the Monte Carlo studies of the paper's claims (docs/experiments.md).

Studies: ``pin-selection`` (§4.2), ``navigation`` (§4.1), ``fragmentation``, ``delay``, ``missions``
(the mission benchmark on generated maps). Each writes
OUT/results.json, PNG figures, OUT/report.md (and OUT/timing.json with the wall time). Shared flags:
``--runs``, ``--seed``, ``--jobs`` (default: every core), ``--cluster ADDRESS`` (a Dask scheduler instead
of local processes), ``--out``, ``--quiet``. Same seed, same numbers, whatever ``--jobs`` or ``--cluster``.

Exit codes: 0 success, 1 a run failed, 2 bad input (the message names the flag; nothing is written).
"""

from __future__ import annotations

import argparse
import sys
import time

from pinswarm.cli.errors import UsageError
from pinswarm.cli.fmt import count
from pinswarm.cli.run_folder import out_or_default
from pinswarm.cli.scenario_args import scenario_error

STUDY_HELP = {
    "pin-selection": "§4.2 / Table 2 / Figs 6-8 under both readings (pinned, minimal): Gramian vs random "
    "(vs degree) pins from the same random starts, FDR-corrected verdicts, a sensitivity sweep",
    "navigation": "§4.1 / Figs 3-5: the paper-navigation run (snapshots, connectivity metric, minimal group) "
    "and its splits, arrival and clearance over seeds, lattice and random starts, both split rules",
    "fragmentation": "active splitting vs plain pinning vs informed flocking over random obstacle fields",
    "delay": "minimal-group cohesion and tracking under link delays (virtual node, cohesion term)",
    "missions": "mission benchmark on generated maps (circles, corridors, gaps, U traps, slaloms, mixed): "
    "arrival and safety of the safe default, the literal paper model and informed flocking",
}


def _int_at_least(low: int):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer >= {low}, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be an integer >= {low}, got {text!r}")
        return value

    parse.__name__ = f"int>={low}"
    return parse


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number > 0, got {text!r}") from None
    if not value > 0 or value != value or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return value


def _delay_list(text: str) -> tuple[int, ...]:
    parts = [p.strip() for p in text.split(",") if p.strip()]
    if not parts:
        raise argparse.ArgumentTypeError(f"must be a comma-separated list of integers >= 0, got {text!r}")
    out = []
    for p in parts:
        try:
            v = int(p)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be integers >= 0 (ticks), got {p!r}") from None
        if v < 0:
            raise argparse.ArgumentTypeError(f"must be integers >= 0 (ticks), got {p!r}")
        out.append(v)
    if len(set(out)) != len(out):
        raise argparse.ArgumentTypeError(f"repeats a delay: {text!r}")
    return tuple(sorted(out))


def _name_list(choices: tuple[str, ...]):
    """A comma-separated, non-empty subset of ``choices`` without repeats (kept in the given order)."""

    def parse(text: str) -> tuple[str, ...]:
        parts = [p.strip() for p in text.split(",") if p.strip()]
        if not parts:
            raise argparse.ArgumentTypeError(f"must name at least one of {','.join(choices)}, got {text!r}")
        for p in parts:
            if p not in choices:
                raise argparse.ArgumentTypeError(f"unknown name {p!r} (choose from {','.join(choices)})")
        if len(set(parts)) != len(parts):
            raise argparse.ArgumentTypeError(f"repeats a name: {text!r}")
        return tuple(parts)

    parse.__name__ = "list"
    return parse


def _runner_flags(p) -> None:
    """--jobs, --out, --quiet: how a study runs and where it writes (never what it computes)."""
    from pinswarm.experiments.defaults import default_jobs

    p.add_argument(
        "--jobs",
        type=_int_at_least(1),
        default=default_jobs(),
        help=f"worker processes (default: every core, {default_jobs()} here); never changes a number",
    )
    p.add_argument(
        "--cluster",
        default=None,
        metavar="ADDRESS",
        help="run the study's tasks on the Dask scheduler at ADDRESS (tcp://HOST:8786; workers started with "
        "`dask worker tcp://HOST:8786`, deploy/README.md) instead of --jobs local processes; never changes a "
        "number",
    )
    p.add_argument("--out", default=None, help="output folder (default runs/experiments/<study>)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _common(p, *, runs: int, seed_default, seed_help: str) -> None:
    p.add_argument("--runs", type=_int_at_least(1), default=runs, help=f"iterations (default {runs})")
    p.add_argument("--seed", type=_int_at_least(0), default=seed_default, help=seed_help)
    _runner_flags(p)
    p.add_argument("--duration", type=_positive_float, default=None, help="override the run duration (s)")


def register(sub) -> None:
    p = sub.add_parser(
        "experiment",
        help="run a study (pin selection, navigation, fragmentation, delay, the missions benchmark)",
        description="Monte Carlo studies: each writes OUT/results.json, PNG figures and OUT/report.md. "
        "Same seed, same numbers, whatever --jobs.",
    )
    studies = p.add_subparsers(dest="study", required=True, metavar="STUDY", parser_class=type(p))

    s = studies.add_parser(
        "pin-selection", help=STUDY_HELP["pin-selection"], description=STUDY_HELP["pin-selection"]
    )
    _common(s, runs=100, seed_default=0, seed_help="study seed (default 0)")
    from pinswarm.experiments.defaults import DEFAULT_SENSITIVITY_RUNS

    s.add_argument(
        "--sensitivity-runs",
        type=_int_at_least(0),
        default=DEFAULT_SENSITIVITY_RUNS,
        help="the sensitivity sweep, ON by default: the first this many iterations rerun under each "
        "variant (waypoint advance, reference velocity, acceptance radius, Gramian horizon, start region, "
        f"duration, delay); 0 skips it (default {DEFAULT_SENSITIVITY_RUNS})",
    )
    s.add_argument("--scenario", default="paper-pin-selection", help="scenario (default paper-pin-selection)")
    s.set_defaults(handler=run, study_name="pin-selection")

    s = studies.add_parser("navigation", help=STUDY_HELP["navigation"], description=STUDY_HELP["navigation"])
    from pinswarm.experiments.defaults import NAVIGATION_RUNS as DEFAULT_RUNS

    _common(
        s,
        runs=DEFAULT_RUNS,
        seed_default=None,
        seed_help="seed of run 0; run i uses seed + i (default: the scenario's); each seed runs from the "
        "lattice and a random start under both split rules",
    )
    s.add_argument("--scenario", default="paper-navigation", help="scenario (default paper-navigation)")
    s.set_defaults(handler=run, study_name="navigation")

    s = studies.add_parser(
        "fragmentation", help=STUDY_HELP["fragmentation"], description=STUDY_HELP["fragmentation"]
    )
    _common(s, runs=50, seed_default=0, seed_help="study seed (default 0)")
    s.add_argument(
        "--scenario",
        default="paper-navigation",
        help="base scenario: map, start region (agents.region), goal, agents (default paper-navigation); "
        "the obstacle fields are drawn on it",
    )
    s.set_defaults(handler=run, study_name="fragmentation")

    s = studies.add_parser("delay", help=STUDY_HELP["delay"], description=STUDY_HELP["delay"])
    _common(s, runs=30, seed_default=0, seed_help="study seed (default 0)")
    s.add_argument(
        "--delays",
        type=_delay_list,
        default=(0, 1, 2, 5, 10, 20),
        help="link delays in ticks, comma-separated (default 0,1,2,5,10,20)",
    )
    s.add_argument("--scenario", default="paper-pin-selection", help="scenario (default paper-pin-selection)")
    s.add_argument("--no-ablation", action="store_true", help="skip the cohesion-off repetition")
    s.set_defaults(handler=run, study_name="delay")
    _missions_parser(studies)


def _missions_parser(studies) -> None:
    from pinswarm.experiments.defaults import DEFAULT_INFORMED, DEFAULT_MISSIONS, FAMILIES, QUICK_MISSIONS
    from pinswarm.experiments.defaults import MISSION_MODELS as MODELS

    s = studies.add_parser("missions", help=STUDY_HELP["missions"], description=STUDY_HELP["missions"])
    s.add_argument(
        "--quick",
        action="store_true",
        help=f"smoke set: {QUICK_MISSIONS} small missions (N = 10, cut to 60 s) unless --runs is given",
    )
    s.add_argument(
        "--runs",
        type=_int_at_least(1),
        default=None,
        help=f"missions (map + start), each run under every model (default {DEFAULT_MISSIONS}; "
        f"--quick: {QUICK_MISSIONS})",
    )
    s.add_argument("--seed", type=_int_at_least(0), default=0, help="study seed (default 0)")
    _runner_flags(s)
    s.add_argument(
        "--models",
        type=_name_list(MODELS),
        default=MODELS,
        help=f"models to compare, comma-separated (default {','.join(MODELS)})",
    )
    s.add_argument(
        "--families",
        type=_name_list(FAMILIES),
        default=FAMILIES,
        help=f"map families, comma-separated (default {','.join(FAMILIES)})",
    )
    s.add_argument(
        "--informed-runs",
        type=_int_at_least(0),
        default=None,
        help=f"run informed flocking on the first this many missions only (default {DEFAULT_INFORMED}, "
        "to keep the default set within 15 minutes on 2 cores; give the mission count for all)",
    )
    s.set_defaults(handler=run, study_name="missions", duration=None)


def _config(args):
    study = args.study_name
    if study == "pin-selection":
        from pinswarm.experiments import pin_selection as mod

        cfg = mod.Config(
            runs=args.runs,
            seed=args.seed,
            duration=args.duration,
            sensitivity_runs=args.sensitivity_runs,
            scenario=args.scenario,
        )
    elif study == "navigation":
        from pinswarm.experiments import navigation as mod

        cfg = mod.Config(runs=args.runs, seed=args.seed, duration=args.duration, scenario=args.scenario)
    elif study == "fragmentation":
        from pinswarm.experiments import fragmentation as mod

        cfg = mod.Config(runs=args.runs, seed=args.seed, duration=args.duration, scenario=args.scenario)
    elif study == "missions":
        from pinswarm.experiments import missions as mod

        default = mod.QUICK_MISSIONS if args.quick else mod.DEFAULT_MISSIONS
        cfg = mod.Config(
            runs=args.runs if args.runs is not None else default,
            seed=args.seed,
            models=tuple(args.models),
            families=tuple(args.families),
            quick=args.quick,
            informed_runs=args.informed_runs if args.informed_runs is not None else mod.DEFAULT_INFORMED,
        )
    else:
        from pinswarm.experiments import delay as mod

        cfg = mod.Config(
            runs=args.runs,
            seed=args.seed,
            delays=args.delays,
            duration=args.duration,
            scenario=args.scenario,
            ablation=not args.no_ablation,
        )
    return mod, cfg


def _check_scenario(args) -> None:
    """Bad scenario input is a usage error (exit 2) found before anything runs or is written."""
    from pinswarm.scenario import ScenarioError, load_scenario

    if args.study_name == "missions":
        if args.informed_runs is not None and "informed" not in args.models:
            raise UsageError("--informed-runs: informed flocking is not among --models")
        return

    name = getattr(args, "scenario", None)
    overrides = {} if args.duration is None else {"world.duration": args.duration}
    try:
        sc = load_scenario(name or "paper-navigation", overrides=overrides)
    except ScenarioError as exc:
        given = {} if args.duration is None else {"--duration": args.duration}
        err = scenario_error(exc, name or "paper-navigation", given)
        raise (err if str(err).startswith("--duration") else UsageError(f"--scenario: {err}")) from exc
    if args.study_name == "fragmentation" and "region" not in sc.spec.get("agents", {}):
        raise UsageError(
            f"--scenario: {name} has explicit agents.positions; the fragmentation study draws random "
            "starts in agents.region"
        )
    if args.study_name in ("pin-selection", "delay") and sc.explicit_waypoints is None:
        raise UsageError(
            f"--scenario: {name} has no [waypoints] path; the {args.study_name} study tracks one"
        )
    if args.study_name == "delay":
        if any(d * sc.dt > sc.duration for d in args.delays):
            raise UsageError("--delays: a delay is longer than the run")


def _check_cluster(args) -> str | None:
    """The scheduler address, reached and with workers running this code, or a usage error (exit 2)."""
    if args.cluster is None:
        return None
    from pinswarm.experiments.cluster import ClusterError, check_address, connect

    try:
        address = check_address(args.cluster)
        connect(address)
    except (ValueError, ClusterError) as exc:
        raise UsageError(f"--cluster: {exc}") from exc
    return address


def run(args) -> int:
    from pinswarm.experiments.cluster import ClusterError
    from pinswarm.experiments.common import TaskError, write_output

    mod, cfg = _config(args)
    _check_scenario(args)
    cluster = _check_cluster(args)
    out = out_or_default(args.out, f"runs/experiments/{args.study_name}")
    print(cfg.announce(), flush=True)
    started = time.perf_counter()
    try:
        output = mod.run(cfg, jobs=args.jobs, progress=not args.quiet, out=out, cluster=cluster)
    except TaskError as exc:
        print(f"pinswarm: {exc}", file=sys.stderr)
        return 1
    except ClusterError as exc:  # the cluster lost a task past its resubmissions
        print(f"pinswarm: --cluster {cluster}: {exc}", file=sys.stderr)
        return 1
    wall = time.perf_counter() - started
    written = write_output(out, output, wall)
    where = f"--cluster {cluster}" if cluster else f"--jobs {args.jobs}"
    print(f"{args.study_name}: {count(cfg.runs, 'run')}, {where}, wall time {wall:.1f} s")
    for line in mod.headline(output.results):
        print(f"  {line}")
    print(f"  wrote {', '.join(p.name for p in written)} in {out}")
    return 0
