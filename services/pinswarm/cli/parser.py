"""The CLI's argparse parser class: usage errors that help (exit code 2).

* a mistyped flag gets a "did you mean" from the flags of the (sub)command it was given to;
* a mistyped sub-command or choice gets a "did you mean" from the choices;
* a command group given without its sub-command (``pinswarm mission``) prints its help, which lists
  the sub-commands, instead of "the following arguments are required: mission_command".
"""

from __future__ import annotations

import argparse
import difflib
import re
import sys

_UNRECOGNIZED = re.compile(r"^unrecognized arguments: (.*)$")
_INVALID_CHOICE = re.compile(r"invalid choice: '([^']*)' \(choose from (.*)\)")
_REQUIRED = re.compile(r"^the following arguments are required: (.*)$")


def did_you_mean(word: str, candidates) -> str:
    """`` (did you mean X?)`` for the closest of ``candidates``, or an empty string."""
    close = difflib.get_close_matches(word, list(candidates), n=1, cutoff=0.6)
    return f" (did you mean {close[0]}?)" if close else ""


def option_strings(parser: argparse.ArgumentParser) -> list[str]:
    return [s for a in parser._actions for s in a.option_strings if s.startswith("--")]


def sub_command_actions(parser: argparse.ArgumentParser) -> list[argparse._SubParsersAction]:
    return [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]


def chosen_parser(parser: argparse.ArgumentParser, argv: list[str]) -> argparse.ArgumentParser:
    """The deepest sub-command parser that ``argv`` names (the parser itself without one)."""
    current = parser
    for word in argv:
        subs = sub_command_actions(current)
        if not subs:
            break
        nxt = subs[0].choices.get(word)
        if nxt is not None:
            current = nxt
    return current


def unknown_flag_message(parser: argparse.ArgumentParser, argv: list[str], extras: list[str]) -> str:
    """``unrecognized arguments: --seeds 3 (did you mean --seed?)``, from the flags of the sub-command."""
    target = chosen_parser(parser, argv)
    hint = ""
    for word in extras:
        if word.startswith("-"):
            hint = did_you_mean(word.split("=", 1)[0], option_strings(target))
            if hint:
                break
    return f"unrecognized arguments: {' '.join(extras)}{hint}"


class CliParser(argparse.ArgumentParser):
    """argparse with the errors above; every usage error exits 2 with ``pinswarm: error: ...``."""

    def parse_args(self, args=None, namespace=None):
        argv = list(sys.argv[1:] if args is None else args)
        ns, extras = self.parse_known_args(argv, namespace)
        if extras:
            self.error(unknown_flag_message(self, argv, extras))
        return ns

    def error(self, message: str):
        required = _REQUIRED.match(message)
        if required:
            missing = {m.strip() for m in required.group(1).split(",")}
            if any(a.dest in missing or (a.metavar or "") in missing for a in sub_command_actions(self)):
                self.print_help(sys.stderr)
                print(f"\n{self.prog}: error: name a sub-command (see above)", file=sys.stderr)
                raise SystemExit(2)
        choice = _INVALID_CHOICE.search(message)
        if choice:
            options = [c.strip().strip("'") for c in choice.group(2).split(",")]
            message += did_you_mean(choice.group(1), options)
        self.print_usage(sys.stderr)
        print(f"pinswarm: error: {message}", file=sys.stderr)
        raise SystemExit(2)
