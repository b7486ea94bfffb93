"""Hostile scenario inputs (issue 14, "Hostile input"): each case is a change to a small valid scenario,
and the field its error must name (``None``: a clean run is the right answer).

A change is ``{dotted.key: value}`` (``DELETE`` removes the key) or a raw TOML text in place of the file.
"""

from __future__ import annotations

import math

DELETE = object()

BASE = {
    "seed": 0,
    "scenario": {"name": "hostile"},
    "agents": {"count": 3, "positions": [[0.0, 0.0], [0.5, 0.0], [1.0, 0.0]]},
    "world": {"bounds": {"xmin": -2.0, "xmax": 10.0, "ymin": -3.0, "ymax": 3.0}, "duration": 0.4},
    "goal": {"position": [8.0, 0.0]},
    "obstacles": {"circle": [{"center": [5.0, 2.0], "radius": 0.5}]},
}
REGION = {"agents.positions": DELETE, "agents.region": {"xmin": 0.0, "xmax": 1.0, "ymin": 0.0, "ymax": 1.0}}


def deep(levels: int) -> str:
    return "[" * levels + "]" * levels


CASES: dict[str, tuple[dict | str, str | set | None]] = {
    # --- numbers out of range, NaN and inf (the issue's own list first)
    "dt 5e-324": ({"world.dt": 5e-324}, "world.dt"),
    "dt 0": ({"world.dt": 0.0}, "world.dt"),
    "dt nan": ({"world.dt": math.nan}, "world.dt"),
    "dt inf": ({"world.dt": math.inf}, "world.dt"),
    "dt negative": ({"world.dt": -0.02}, "world.dt"),
    "dt unstable": ({"world.dt": 0.1}, "world.dt"),
    "dt string": ({"world.dt": "0.02"}, "world.dt"),
    "dt boolean": ({"world.dt": True}, "world.dt"),
    "duration 1e12": ({"world.duration": 1e12}, "world.duration"),
    "duration 0": ({"world.duration": 0.0}, "world.duration"),
    "duration negative": ({"world.duration": -1.0}, "world.duration"),
    "duration nan": ({"world.duration": math.nan}, "world.duration"),
    "duration -inf": ({"world.duration": -math.inf}, "world.duration"),
    "duration below one step": ({"world.duration": 1e-9}, "world.duration"),
    "duration huge integer": ({"world.duration": 10**30}, "world.duration"),
    "ticks above the limit": ({"world.dt": 0.0001, "world.duration": 86_400.0}, "world.duration"),
    "comm_delay 1e308": ({"world.comm_delay": 1e308}, "world.comm_delay"),
    "comm_delay negative": ({"world.comm_delay": -0.02}, "world.comm_delay"),
    "comm_delay not a multiple": ({"world.comm_delay": 0.03}, "world.comm_delay"),
    "split_debounce 1e308": ({"control.split_debounce": 1e308}, "control.split_debounce"),
    "faults.at 1e308": ({"faults.agent": [{"id": 0, "at": 1e308}]}, "faults.agent[0].at"),
    "faults.at negative": ({"faults.agent": [{"id": 0, "at": -1.0}]}, "faults.agent[0].at"),
    "fault of no agent": ({"faults.agent": [{"id": 99, "at": 0.1}]}, "faults.agent[0].id"),
    "fault id negative": ({"faults.agent": [{"id": -1, "at": 0.1}]}, "faults.agent[0].id"),
    "fault twice": ({"faults.agent": [{"id": 1, "at": 0.1}, {"id": 1, "at": 0.2}]}, "faults.agent[1].id"),
    "fault id boolean": ({"faults.agent": [{"id": True, "at": 0.1}]}, "faults.agent[0].id"),
    "planner_max_iterations 1e12": (
        {"control.planner_max_iterations": 10**12},
        "control.planner_max_iterations",
    ),
    "planner_max_iterations 0": ({"control.planner_max_iterations": 0}, "control.planner_max_iterations"),
    "planner_max_iterations float": (
        {"control.planner_max_iterations": 2.5},
        "control.planner_max_iterations",
    ),
    "count 1e9": ({**REGION, "agents.count": 10**9}, "agents.count"),
    "count 0": ({"agents.count": 0}, "agents.count"),
    "count negative": ({"agents.count": -5}, "agents.count"),
    "count boolean": ({"agents.count": True}, "agents.count"),
    "count float": ({"agents.count": 3.0}, "agents.count"),
    "count string": ({"agents.count": "3"}, "agents.count"),
    "waypoint_spacing 1e-9": ({"control.waypoint_spacing": 1e-9}, "control.waypoint_spacing"),
    "waypoint_spacing 0": ({"control.waypoint_spacing": 0.0}, "control.waypoint_spacing"),
    "waypoint_spacing on a huge map": (
        {
            "world.bounds": {"xmin": -1e6, "xmax": 1e6, "ymin": -1e6, "ymax": 1e6},
            "control.waypoint_spacing": 0.01,
        },
        "control.waypoint_spacing",
    ),
    "acceptance_radius negative": ({"control.acceptance_radius": -1.0}, "control.acceptance_radius"),
    "record_every 0": ({"world.record_every": 0}, "world.record_every"),
    "record_every 1e9": ({"world.record_every": 10**9}, "world.record_every"),
    "operators 0": ({"control.operators": 0}, "control.operators"),
    "operators above count": ({"control.operators": 99}, "control.operators"),
    "gramian_horizon 0": ({"control.gramian_horizon": 0}, "control.gramian_horizon"),
    "gramian_horizon 1e12": ({"control.gramian_horizon": 10**12}, "control.gramian_horizon"),
    "seed negative": ({"seed": -1}, "seed"),
    "seed float": ({"seed": 1.5}, "seed"),
    "seed boolean": ({"seed": True}, "seed"),
    "seed 2^64": ({"seed": 2**64}, "seed"),
    "format 2": ({"format": 2}, "format"),
    # --- booleans are not numbers, numbers not booleans, strings neither
    "split 1": ({"control.split": 1}, "control.split"),
    "split yes": ({"control.split": "yes"}, "control.split"),
    "informed 0": ({"control.informed": 0}, "control.informed"),
    "planner_refine string": ({"control.planner_refine": "true"}, "control.planner_refine"),
    "goal of booleans": ({"goal.position": [True, 1.0]}, "goal.position[0]"),
    "position boolean": (
        {"agents.positions": [[0.0, 0.0], [0.5, False], [1.0, 0.0]]},
        "agents.positions[1][1]",
    ),
    "params.d boolean": ({"params.d": True}, "params.d"),
    # --- names, choices
    "pin_selection unknown": ({"control.pin_selection": "best"}, "control.pin_selection"),
    "pin_selection number": ({"control.pin_selection": 1}, "control.pin_selection"),
    "planner unknown": ({"control.planner": "astar"}, "control.planner"),
    "plan_clearance unknown": ({"control.plan_clearance": "none"}, "control.plan_clearance"),
    "start mode unknown": ({**REGION, "agents.start": "grid"}, "agents.start"),
    "gamma_form unknown": ({"params.gamma_form": "eq99"}, "params.gamma_form"),
    "model unknown": ({"params.model": "fast"}, "params.model"),
    # --- structure
    "unknown top-level key": ({"extra": 1}, "extra"),
    "unknown agents key": ({"agents.colour": "red"}, "agents.colour"),
    "typo with a suggestion": ({"world.durration": 3.0}, "world.durration"),
    "unknown param": ({"params.c1_alhpa": 1.0}, "params.c1_alhpa"),
    "unknown obstacle kind": ({"obstacles.square": [{"center": [1, 1]}]}, "obstacles.square"),
    "agents not a table": ({"agents": 3}, "agents"),
    "world missing": ({"world": DELETE}, "world"),
    "bounds missing": ({"world.bounds": DELETE}, "world.bounds"),
    "bounds reversed": (
        {"world.bounds": {"xmin": 10.0, "xmax": -2.0, "ymin": -3.0, "ymax": 3.0}},
        "world.bounds",
    ),
    "bounds nan": (
        {"world.bounds": {"xmin": math.nan, "xmax": 10.0, "ymin": -3.0, "ymax": 3.0}},
        "world.bounds.xmin",
    ),
    "bounds 1e300": (
        {"world.bounds": {"xmin": -2.0, "xmax": 1e300, "ymin": -3.0, "ymax": 3.0}},
        "world.bounds.xmax",
    ),
    "bounds an array": ({"world.bounds": [0, 1, 0, 1]}, "world.bounds"),
    "positions count mismatch": ({"agents.count": 4}, "agents.positions"),
    "position of three numbers": ({"agents.positions": [[0, 0, 0], [0.5, 0], [1, 0]]}, "agents.positions[0]"),
    "position nan": (
        {"agents.positions": [[0.0, 0.0], [math.nan, 0.0], [1.0, 0.0]]},
        "agents.positions[1][0]",
    ),
    "position off the map": (
        {"agents.positions": [[0.0, 0.0], [50.0, 0.0], [1.0, 0.0]]},
        "agents.positions[1]",
    ),
    "positions and region": (
        {"agents.region": {"xmin": 0.0, "xmax": 1.0, "ymin": 0.0, "ymax": 1.0}},
        "agents",
    ),
    "neither positions nor region": ({"agents.positions": DELETE}, "agents"),
    "goal inside an obstacle": ({"goal.position": [5.0, 2.0]}, "goal.position"),
    "goal outside the map": ({"goal.position": [50.0, 0.0]}, "world.bounds"),
    "goal missing": ({"goal": DELETE}, "goal.position"),
    "goal a string": ({"goal.position": "east"}, "goal.position"),
    "circle radius negative": (
        {"obstacles.circle": [{"center": [5.0, 2.0], "radius": -1.0}]},
        "obstacles.circle[0].radius",
    ),
    "circle radius 0": (
        {"obstacles.circle": [{"center": [5.0, 2.0], "radius": 0}]},
        "obstacles.circle[0].radius",
    ),
    "circle centre inf": (
        {"obstacles.circle": [{"center": [math.inf, 2.0], "radius": 1.0}]},
        "obstacles.circle[0].center[0]",
    ),
    "circle without radius": ({"obstacles.circle": [{"center": [5.0, 2.0]}]}, "obstacles.circle[0].radius"),
    "degenerate wall": (
        {"obstacles.wall": [{"start": [1.0, 1.0], "end": [1.0, 1.0]}]},
        "obstacles.wall[0].end",
    ),
    "obstacles an array": ({"obstacles": [1, 2]}, "obstacles"),
    "empty obstacle lists": ({"obstacles": {"circle": [], "wall": []}}, None),
    "obstacle off the map": ({"obstacles.circle": [{"center": [500.0, 500.0], "radius": 1.0}]}, None),
    "agent inside an obstacle": (
        {"obstacles.circle": [{"center": [0.5, 0.0], "radius": 0.2}]},
        "agents.positions[1]",
    ),
    "waypoints empty": ({"waypoints": {"path": []}}, "waypoints.path"),
    "waypoint inside an obstacle": ({"waypoints": {"path": [[5.0, 2.0]]}}, "waypoints.path[0]"),
    "too many waypoints": ({"waypoints": {"path": [[1.0, 0.0]] * 20_000}}, "waypoints.path"),
    "velocity 1e9": ({"agents.velocity": [1e9, 0.0]}, "agents.velocity"),
    "velocity count mismatch": ({"agents.velocity": [[0.0, 0.0]]}, "agents.velocity"),
    "velocity a string": ({"agents.velocity": "fast"}, "agents.velocity"),
    "params nan": ({"params.c1_alpha": math.nan}, "params.c1_alpha"),
    "params 1e308": ({"params.c1_alpha": 1e308}, "params.c1_alpha"),
    "params r below d": ({"params.r": 0.5}, "params.r"),
    "params epsilon above 1": ({"params.epsilon": 1.5}, "params.epsilon"),
    # --- names that are paths
    "name with ../": ({"scenario.name": "../../../x"}, "scenario.name"),
    "name absolute": ({"scenario.name": "/etc/passwd"}, "scenario.name"),
    "name starting with -": ({"scenario.name": "-rf"}, "scenario.name"),
    "name with NUL": ({"scenario.name": "a\u0000b"}, "scenario.name"),
    "name very long": ({"scenario.name": "x" * 300}, "scenario.name"),
    "name a number": ({"scenario.name": 7}, "scenario.name"),
    # --- starts that cannot be drawn, or would be too big
    "random start impossible": (
        {
            **REGION,
            "agents.region": {"xmin": -2.0, "xmax": 10.0, "ymin": -3.0, "ymax": 3.0},
            "agents.count": 30,
            "agents.max_attempts": 2,
            "obstacles": DELETE,
        },
        "agents.start",
    ),
    "max_attempts 1e9": ({**REGION, "agents.max_attempts": 10**9}, "agents.max_attempts"),
    "jitter negative": ({**REGION, "agents.start": "lattice", "agents.jitter": -1.0}, "agents.jitter"),
    "dense crowd": ({**REGION, "agents.count": 50_000, "obstacles": DELETE}, "agents.region"),
    "large minimal group with a delay": (
        {
            **REGION,
            "agents.count": 30_000,
            "agents.start": "lattice",
            "agents.jitter": 0.0,
            "agents.max_attempts": 100,
            "agents.region": {"xmin": -190.0, "xmax": 190.0, "ymin": -190.0, "ymax": 190.0},
            "world.bounds": {"xmin": -200.0, "xmax": 220.0, "ymin": -200.0, "ymax": 200.0},
            "goal.position": [210.0, 0.0],
            "obstacles": DELETE,
        },
        "agents.count",
    ),
    # --- plug-ins
    "plugin that does not exist": ({"plugins": ["no_such_module_xyz"]}, "plugins[0]"),
    "plugin path outside": ({"plugins": ["../../etc/passwd"]}, "plugins[0]"),
    "plugin not a string": ({"plugins": [3]}, "plugins[0]"),
    # --- files that are not scenarios
    "TOML syntax error": ("[agents\ncount = 3\n", "FILE"),
    "empty file": ("", {"agents", "world"}),
    "deep nesting 40": (f"x = {deep(40)}\n", {"FILE", "x"}),
    "deep nesting 100000": (f"x = {deep(100_000)}\n", "FILE"),
    "deep dotted key 40000": (".".join(["a"] * 40_000) + " = 1\n", "FILE"),
    "long key": ("k" * 100_000 + " = 1\n", "FILE"),
    "inline table nesting": ("a = " + "{b = " * 500 + "1" + "}" * 500 + "\n", {"FILE", "a"}),
}
