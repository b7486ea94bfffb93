"""``pinswarm``: entry point. Each sub-command lives in its own module and registers itself here.

Exit codes: 0 success, 1 a run that failed, 2 bad input (a message names the field); 141 (128 + SIGPIPE)
when the reader of the output closed the pipe.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys

from pinswarm.cli.errors import UsageError
from pinswarm.cli.parser import CliParser

# Sub-command modules of ``pinswarm.cli``, in help order; each has ``register(subparsers)``.
COMMANDS = (
    "scenarios_cmd",
    "simulate_cmd",
    "up_cmd",
    "experiment_cmd",
    "view_cmd",
    "export_cmd",
    "bench_cmd",
    "serve_cmd",
    "deploy_cmd",
    "mission_cmd",
)


def version() -> str:
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as dist_version

    try:
        return dist_version("pinswarm")
    except PackageNotFoundError:  # pragma: no cover - a source tree without an installed distribution
        return "unknown"


class _LazyVersion(argparse._VersionAction):
    """``--version``, reading the installed distribution's version only when asked (importlib.metadata
    is slow to import, and every other command would pay for it)."""

    def __call__(self, parser, namespace, values, option_string=None):
        self.version = f"pinswarm {version()}"
        super().__call__(parser, namespace, values, option_string)


def build_parser() -> argparse.ArgumentParser:
    parser = CliParser(
        prog="pinswarm",
        description="Swarm navigation among obstacles under pinning control (Cabral, Givigi, Jardine).",
        epilog="Exit codes: 0 success, 1 a run that failed, 2 bad input (the message names the flag or "
        "field).",
    )
    parser.add_argument("--version", action=_LazyVersion, version="pinswarm")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True, parser_class=CliParser)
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
    except BrokenPipeError:
        # The reader of our output went away (``pinswarm scenarios | head -1``): end quietly, as a
        # process killed by SIGPIPE would, without a traceback from the final flush either.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 128 + signal.SIGPIPE


if __name__ == "__main__":
    sys.exit(main())
