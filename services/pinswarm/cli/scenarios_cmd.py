"""``pinswarm scenarios``: list the bundled scenarios."""

from __future__ import annotations

from pinswarm.scenario import list_bundled


def register(sub) -> None:
    p = sub.add_parser("scenarios", help="list the bundled scenarios")
    p.set_defaults(handler=run)


def run(args) -> int:
    rows = list_bundled()
    width = max(len(name) for name, _ in rows)
    for name, description in rows:
        print(f"{name:<{width}}  {description}")
    return 0
