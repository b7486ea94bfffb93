"""``pinswarm scenarios``: the bundled scenarios, their figures read from the files themselves.

``--markdown`` prints the table of docs/scenario-format.md ("Bundled scenarios"), so that the numbers the
docs quote are the files' own (a test compares the two).
"""

from __future__ import annotations

import textwrap

from pinswarm.cli.fmt import count, table
from pinswarm.scenario import list_bundled, load_scenario

HEADERS = ["name", "agents", "operators (N_min)", "map [m]", "obstacles", "start", "duration [s]", "seed"]


def register(sub) -> None:
    p = sub.add_parser(
        "scenarios",
        help="list the bundled scenarios",
        description="List the bundled scenarios with their size, map, obstacles, duration and seed.",
    )
    p.add_argument(
        "--markdown", action="store_true", help="print the table of docs/scenario-format.md instead"
    )
    p.set_defaults(handler=run)


def _num(v: float) -> str:
    return f"{v:g}"


def scenario_row(name: str) -> list[str]:
    """The table cells of bundled scenario ``name``, each read from its resolved file."""
    s = load_scenario(name)
    b = s.bounds
    obstacles = ", ".join(
        count(k, noun) for k, noun in ((s.obstacles.n_circles, "circle"), (s.obstacles.n_walls, "wall")) if k
    )
    start = str(s.spec["agents"].get("start", "random-connected"))
    if s.explicit_waypoints is not None:
        start += f", {count(len(s.explicit_waypoints), 'waypoint')}"
    return [
        name,
        str(s.n_agents),
        f"{s.operators} ({s.n_min})",
        f"{_num(b.xmax - b.xmin)} × {_num(b.ymax - b.ymin)}",
        obstacles or "none",
        start,
        _num(s.duration),
        str(s.seed),
    ]


def markdown_table() -> str:
    rows = [scenario_row(name) for name, _ in list_bundled()]
    lines = ["| " + " | ".join(HEADERS) + " |", "|" + "---|" * len(HEADERS)]
    lines += ["| " + " | ".join([f"`{r[0]}`", *r[1:]]) + " |" for r in rows]
    return "\n".join(lines)


def run(args) -> int:
    if args.markdown:
        print(markdown_table())
        return 0
    bundled = list_bundled()
    print(table(HEADERS, [scenario_row(name) for name, _ in bundled]))
    for name, description in bundled:
        print(f"\n{name}:")
        print(textwrap.fill(" ".join(description.split()), 100, initial_indent="  ", subsequent_indent="  "))
    return 0
