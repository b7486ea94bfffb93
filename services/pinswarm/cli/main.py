"""``pinswarm``: entry point. Each sub-command lives in its own module and registers itself here.

Exit codes: 0 success, 1 a run that failed, 2 bad input (a message names the field).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from pinswarm.cli.errors import UsageError

# Sub-command modules of ``pinswarm.cli``, in help order; each has ``register(subparsers)``.
COMMANDS = (
    "scenarios_cmd",
    "simulate_cmd",
    "up_cmd",
    "experiment_cmd",
    "view_cmd",
    "bench_cmd",
    "serve_cmd",
    "mission_cmd",
)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse's own errors also exit 2, with our format
        self.print_usage(sys.stderr)
        print(f"pinswarm: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="pinswarm",
        description="Swarm navigation among obstacles under pinning control (Cabral, Givigi, Jardine).",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMANDS:
        importlib.import_module(f"pinswarm.cli.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except UsageError as exc:
        print(f"pinswarm: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("pinswarm: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
