"""``pinswarm scenarios``: list the bundled scenarios (their figures read from the files themselves);
``show`` one as a template, ``check`` a file, print the format's JSON Schema or its ranges table.

* ``pinswarm scenarios`` (or ``scenarios list``): a table of every bundled scenario (size, map, obstacles,
  start, duration, seed) and its description; ``--markdown`` prints the table of docs/scenario-format.md
  ("Bundled scenarios"), so that the numbers the docs quote are the files' own (a test compares the two).
* ``pinswarm scenarios show NAME``: the bundled file, then every key it leaves at its default, commented
  out with its default and range: a template to copy and edit.
* ``pinswarm scenarios check FILE``: validate only (every error at once) and print the run's estimate
  (:mod:`pinswarm.scenario.estimate`); exit 0 when it would run, 2 when not.
* ``pinswarm scenarios schema``: the JSON Schema of the format, for editors (``--markdown``: the ranges
  table of ``docs/scenario-format.md``).
"""

from __future__ import annotations

import json
import textwrap
import tomllib
from importlib import resources

from pinswarm.cli.errors import UsageError
from pinswarm.cli.fmt import count, table

# pinswarm.scenario (pydantic and the scenario models) is imported by the handlers: building the parser of
# every ``pinswarm`` command reads this module, and only ``pinswarm scenarios`` needs it.

HEADERS = ["name", "agents", "operators (N_min)", "map [m]", "obstacles", "start", "duration [s]", "seed"]


def register(sub) -> None:
    p = sub.add_parser(
        "scenarios",
        help="list, show, check the scenarios; the format's JSON Schema",
        description="Without an action: list the bundled scenarios with their size, map, obstacles, "
        "duration and seed.",
    )
    p.add_argument(
        "--markdown", action="store_true", help="print the table of docs/scenario-format.md instead"
    )
    p.set_defaults(handler=run_list)
    actions = p.add_subparsers(dest="action")
    listing = actions.add_parser("list", help="list the bundled scenarios")
    listing.add_argument(
        "--markdown", action="store_true", help="print the table of docs/scenario-format.md instead"
    )
    listing.set_defaults(handler=run_list)
    show = actions.add_parser("show", help="print a bundled scenario as a TOML template")
    show.add_argument("name", help="bundled scenario name")
    show.set_defaults(handler=run_show)
    check = actions.add_parser(
        "check", help="validate a scenario file and print its estimate (exit 0 ok, 2 bad input)"
    )
    check.add_argument("scenario", nargs="+", help="TOML files or bundled names")
    check.set_defaults(handler=run_check)
    schema = actions.add_parser("schema", help="print the JSON Schema of the scenario format")
    schema.add_argument("--markdown", action="store_true", help="print the ranges table (Markdown) instead")
    schema.set_defaults(handler=run_schema)


def _num(v: float) -> str:
    return f"{v:g}"


def obstacle_counts(s) -> str:
    """``"1 circle, 2 walls, 1 polygon"``: the scenario's obstacles by shape, as written."""
    table = s.to_dict()["obstacles"]
    return ", ".join(count(len(entries), kind) for kind, entries in table.items() if entries)


def scenario_row(name: str) -> list[str]:
    """The table cells of bundled scenario ``name``, each read from its resolved file."""
    from pinswarm.scenario import load_scenario

    s = load_scenario(name)
    b = s.bounds
    obstacles = obstacle_counts(s)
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
    from pinswarm.scenario import list_bundled

    rows = [scenario_row(name) for name, _ in list_bundled()]
    lines = ["| " + " | ".join(HEADERS) + " |", "|" + "---|" * len(HEADERS)]
    lines += ["| " + " | ".join([f"`{r[0]}`", *r[1:]]) + " |" for r in rows]
    return "\n".join(lines)


def run_list(args) -> int:
    if args.markdown:
        print(markdown_table())
        return 0
    from pinswarm.scenario import list_bundled

    bundled = list_bundled()
    print(table(HEADERS, [scenario_row(name) for name, _ in bundled]))
    for name, description in bundled:
        print(f"\n{name}:")
        print(textwrap.fill(" ".join(description.split()), 100, initial_indent="  ", subsequent_indent="  "))
    return 0


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return repr(value)


def template_defaults(given: dict) -> list[str]:
    """Commented-out lines for every key of a plain table that ``given`` leaves at its default."""
    from pydantic_core import PydanticUndefined

    from pinswarm.scenario import model as M

    lines = []
    for prefix, model_table in M.tables().items():
        if "[]" in prefix or prefix == "resolved":
            continue  # arrays of tables have no defaults to show; [resolved] is written by the runs
        node = given
        for part in prefix.split(".") if prefix else []:
            node = node.get(part, {}) if isinstance(node, dict) else {}
        rows = []
        for key, info in model_table.model_fields.items():
            if M._table_type(info.annotation)[0] is not None or key in node:
                continue
            default = "required" if info.default is PydanticUndefined else info.default
            value = "..." if default in (None, "required") else _toml(default)
            note = M.field_range(info)
            rows.append(f"# {key} = {value}" + (f"  # {note}" if note else ""))
        if rows:
            lines.append(f"# [{prefix}]" if prefix else "# (top level)")
            lines.extend(rows)
    return lines


def run_show(args) -> int:
    from pinswarm.scenario import bundled_names

    if args.name not in bundled_names():
        raise UsageError(
            f"scenario: no bundled scenario {args.name!r} (bundled: {', '.join(bundled_names())})"
        )
    text = resources.files("pinswarm.scenario").joinpath("bundled", f"{args.name}.toml").read_text("utf-8")
    print(text.rstrip())
    print("\n# ---- every other key, at its default (uncomment to change; range after the value) ----")
    print("\n".join(template_defaults(tomllib.loads(text))))
    return 0


def run_check(args) -> int:
    """Each file's verdict: ``FILE: ok: ...`` and its estimate, or one ``FILE: field: message`` line per
    error. Exit 2 when any file is bad."""
    from pinswarm.scenario import ScenarioError, load_scenario
    from pinswarm.scenario.estimate import check_resources

    code = 0
    for name in args.scenario:
        try:
            scenario = load_scenario(name)
            est = check_resources(scenario)
        except ScenarioError as exc:
            for field, message in exc.errors:
                print(f"{name}: {field}: {message}")
            code = 2
            continue
        obs = scenario.obstacles
        kinds = {k for k, entries in scenario.to_dict()["obstacles"].items() if entries}
        lowered = (
            ""
            if kinds <= {"circle", "wall"}
            else f" (lowered to {obs.n_circles} circles, {obs.n_walls} walls)"
        )
        print(
            f"{name}: ok: {scenario.name!r}, {scenario.n_agents} agents, {scenario.operators} "
            f"operator(s), obstacles: {obstacle_counts(scenario) or 'none'}{lowered}"
        )
        print(f"  estimate: {est.summary()}")
    return code


def run_schema(args) -> int:
    from pinswarm.scenario import model as M

    if args.markdown:
        print(M.ranges_table(), end="")
    else:
        print(json.dumps(M.json_schema(), indent=2))
    return 0
