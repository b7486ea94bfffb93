"""The real workloads of ``pinswarm bench --only scenarios`` (issue 25), built once in the current tree.

Engine workloads are plain scenario mappings (JSON types), handed to the timing harness of every tree
(:mod:`pinswarm.bench.harness`), so that the current tree and the baseline time the same map from the
same start whatever their own bundled files or generators say:

* ``paper-navigation`` — the bundled file as this tree has it (10 agents, 3 operators, one split);
* ``mission-60`` — mission 23 of the mission benchmark's design (:func:`pinswarm.experiments.missions.design`
  at its defaults): the first 60-agent mission of the ``mixed`` family (2-3 elements of the other
  families in one arena), 4 operators, lattice start, as :func:`~pinswarm.experiments.mission_maps.generate`
  draws it;
* ``mission-100`` — the same design entry (family, operators, start kind, seed) drawn by the same
  ``generate`` with 100 agents: the benchmark's sizes stop at 60, and ``generate`` scales the start
  region, the map and the arrival radius with N itself;
* ``mission-60-minimal-delay`` — mission 71 of the design: the first 60-agent ``mixed`` mission with one
  operator, so ``N_min = 60`` and the whole swarm is one minimal group (virtual-node estimates, eq 14
  tables on every agent), with ``world.comm_delay = 2 dt`` (``delay_ticks = 2``; the design's is 1);
* ``open-field-10000-safe`` — the synthetic open field (:func:`pinswarm.bench.synthetic.open_field_mapping`)
  at N = 10 000 under the safe model (safety filter on every agent), 2 operators, no obstacles.

Every mission workload times its first ``ticks`` ticks (after ``warmup`` untimed ones); the map is not
cut or changed otherwise, and ``world.duration`` is only raised where it is shorter than that.

Command workloads are whole commands of each tree's ``pinswarm``, timed from outside: a 2-tick
``simulate paper-navigation --duration 0.04`` (start-up, scenario, planning, the record written), and the
mission benchmark's quick set, ``experiment missions --quick --models safe --jobs 2``.
"""

from __future__ import annotations

import copy
import tomllib
from importlib import resources

MISSION_60 = 23  # design index: mixed, N = 60, 4 operators, lattice start
MISSION_60_ONE_OPERATOR = 71  # design index: mixed, N = 60, 1 operator, lattice start
MINIMAL_DELAY_TICKS = 2
OPEN_FIELD_N = 10_000

# (ticks timed, warmup ticks) per workload, full / --quick.
TICKS = {
    "paper-navigation": ((4000, 1), (1000, 1)),
    "mission-60": ((1500, 1), (300, 1)),
    "mission-100": ((1500, 1), (300, 1)),
    "mission-60-minimal-delay": ((1500, 1), (300, 1)),
    "open-field-10000-safe": ((60, 1), (20, 1)),
}
# Pairs of runs (current, baseline), full / --quick: engine workloads and each command.
PAIRS = {"engine": (3, 2), "simulate-2-ticks": (5, 3), "missions-quick": (3, 1)}


def bundled_mapping(name: str) -> dict:
    """The bundled scenario ``name`` of this tree as a plain mapping."""
    text = resources.files("pinswarm.scenario").joinpath("bundled", f"{name}.toml").read_text("utf-8")
    return tomllib.loads(text)


def _with_ticks(mapping: dict, ticks: int, warmup: int) -> dict:
    """``mapping`` with ``world.duration`` raised (never lowered) to hold warmup + ticks."""
    out = copy.deepcopy(mapping)
    world = out.setdefault("world", {})
    dt = float(world.get("dt", 0.02))
    need = round((warmup + ticks) * dt, 9)
    if float(world.get("duration", 0.0)) < need:
        world["duration"] = need
    return out


def _mission_mapping(index: int, n_agents: int | None = None) -> tuple[dict, dict]:
    """(scenario mapping, what it is) of design entry ``index`` of the mission benchmark's defaults."""
    from pinswarm.experiments.mission_maps import generate
    from pinswarm.experiments.missions import Config, design

    d = design(Config())[index]
    n = d.n_agents if n_agents is None else int(n_agents)
    mission = generate(d.family, n, d.operators, d.start, d.seed)
    about = {
        "design_index": d.i,
        "family": d.family,
        "n_agents": n,
        "operators": d.operators,
        "start": d.start,
        "seed": d.seed,
        "mission_duration_s": mission.duration,
        "draws": mission.draws,
    }
    return mission.scenario, about


ENGINE_NAMES = (
    "paper-navigation",
    "mission-60",
    "mission-100",
    "mission-60-minimal-delay",
    "open-field-10000-safe",
)
COMMAND_NAMES = ("simulate-2-ticks", "missions-quick")


def engine_workloads(quick: bool, only: set[str] | None = None) -> list[dict]:
    """The harness specs (name, label, mapping, ticks, warmup, record, about) of the engine workloads
    (those named in ``only``; default all), in :data:`ENGINE_NAMES` order."""
    from pinswarm.bench.synthetic import open_field_mapping

    def spec(name: str, label: str, mapping: dict, about: dict) -> dict:
        ticks, warmup = TICKS[name][1 if quick else 0]
        return {
            "name": name,
            "label": label,
            "mapping": _with_ticks(mapping, ticks, warmup),
            "ticks": ticks,
            "warmup": warmup,
            "record": True,
            "about": about,
        }

    def paper_navigation():
        label = "paper-navigation (bundled: 10 agents, 3 operators, 4 circles)"
        return spec(
            "paper-navigation", label, bundled_mapping("paper-navigation"), {"bundled": "paper-navigation"}
        )

    def mission_60():
        m, about = _mission_mapping(MISSION_60)
        return spec("mission-60", f"mission {MISSION_60}: mixed map, 60 agents, 4 operators", m, about)

    def mission_100():
        m, about = _mission_mapping(MISSION_60, n_agents=100)
        return spec("mission-100", f"mission {MISSION_60}'s map drawn for 100 agents, 4 operators", m, about)

    def minimal_delay():
        m, about = _mission_mapping(MISSION_60_ONE_OPERATOR)
        m["world"]["comm_delay"] = MINIMAL_DELAY_TICKS * float(m["world"]["dt"])
        about["delay_ticks"] = MINIMAL_DELAY_TICKS
        label = (
            f"mission {MISSION_60_ONE_OPERATOR}: mixed map, 60 agents, 1 operator (one minimal group), "
            f"delay {MINIMAL_DELAY_TICKS} ticks"
        )
        return spec("mission-60-minimal-delay", label, m, about)

    def open_field():
        ticks, warmup = TICKS["open-field-10000-safe"][1 if quick else 0]
        m = open_field_mapping(OPEN_FIELD_N, ticks=ticks + warmup, model="safe")
        n = f"{OPEN_FIELD_N:,}".replace(",", " ")
        label = f"synthetic open field, N = {n}, safe model (safety filter on), 2 operators, no obstacles"
        about = {"synthetic": "open_field", "n_agents": OPEN_FIELD_N, "model": "safe"}
        return spec("open-field-10000-safe", label, m, about)

    builders = dict(
        zip(ENGINE_NAMES, (paper_navigation, mission_60, mission_100, minimal_delay, open_field), strict=True)
    )
    return [build() for name, build in builders.items() if only is None or name in only]


def command_workloads(quick: bool) -> list[dict]:
    """Whole ``pinswarm`` commands: name, label, argv (``{out}``: a fresh folder per run), pairs."""
    return [
        {
            "name": "simulate-2-ticks",
            "label": "pinswarm simulate paper-navigation --duration 0.04 (2 ticks, whole command)",
            "argv": ["simulate", "paper-navigation", "--duration", "0.04", "--out", "{out}", "--quiet"],
            "pairs": PAIRS["simulate-2-ticks"][1 if quick else 0],
        },
        {
            "name": "missions-quick",
            "label": "pinswarm experiment missions --quick --models safe --jobs 2 (whole command)",
            "argv": [
                "experiment",
                "missions",
                "--quick",
                "--models",
                "safe",
                "--jobs",
                "2",
                "--out",
                "{out}",
                "--quiet",
            ],
            "pairs": PAIRS["missions-quick"][1 if quick else 0],
        },
    ]


def engine_pairs(quick: bool) -> int:
    return PAIRS["engine"][1 if quick else 0]
