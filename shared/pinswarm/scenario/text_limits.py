"""Nesting depth and key length, checked on a scenario's raw text before any parser sees it.

Python's TOML parser (``tomllib``) takes time and memory quadratic in the depth of a dotted key: a key of
20 000 levels (39 KiB) took 2.4 GB, one of 40 000 levels (80 KiB) ended in a MemoryError, and the 16-level
limit of :func:`pinswarm.scenario.mapping.plain` runs only after the parse. So every scenario text is
scanned first, in one linear pass (:func:`check_toml_text`, :func:`check_json_text`), and refused at the
first key or value nested deeper than :data:`MAX_DEPTH` levels or key longer than :data:`MAX_KEY_CHARS`
characters, before a byte of it is parsed.

Depth is counted as :func:`~pinswarm.scenario.mapping.plain` counts it, so the scan refuses nothing the
validation would accept: the root table is level 1; ``[a.b]`` puts its keys in level 3 (root, a, b),
``[[a.b]]`` in level 4 (the array of tables is a level); ``a.b.c = v`` puts ``v`` in level 3 plus the
table's; an array or inline table is one level more than the table that holds it.

The TOML scan knows the lexical rules that matter to depth (basic, literal and multi-line strings, whose
brackets, dots and ``#`` are text; comments; bare and quoted keys), and no more: it does not validate.
Where it cannot read the text (a syntax error), the text up to the end of that line goes to ``tomllib``
for its message (line and column); should ``tomllib`` accept that much, the text is refused anyway, as
unreadable, rather than parsed unchecked.
"""

from __future__ import annotations

import re
import tomllib

from pinswarm.scenario.errors import ScenarioError
from pinswarm.scenario.mapping import MAX_DEPTH

MAX_KEY_CHARS = 256  # a whole key as written, dots and quotes included (the longest scenario key is ~30)

_BLANK = re.compile(r"[ \t]*")
_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")
_BASIC = re.compile(r'"[^"\\\n]*(?:\\.[^"\\\n]*)*"')  # (unrolled: linear and fast)
_LITERAL = re.compile(r"'[^'\n]*'")
_ML_BASIC = re.compile(r'"""[^"\\]*(?:(?:\\.|"(?!""))[^"\\]*)*""""{0,2}', re.S)
_ML_LITERAL = re.compile(r"'''[^']*(?:'(?!'')[^']*)*''''{0,2}", re.S)
_DATETIME = re.compile(r"\d{4}-\d{2}-\d{2} \d{2}:\d{2}[^\s,\]}#]*")  # a date-time with a space
_SCALAR = re.compile(r"[^\s,\[\]{}#=\"']+")  # numbers, booleans, dates and times: no structure inside
_ITEM = r"[^\s,\[\]{}#=\"']+"
_GAP = r"[ \t\r\n]*"
# An array of scalars only (no string, comment or nesting inside): one level, read in one match.
_FLAT_ARRAY = re.compile(rf"\[{_GAP}(?:{_ITEM}{_GAP},{_GAP})*(?:{_ITEM}{_GAP})?\]")
_JSON_TOKEN = re.compile(r'"[^"\\]*(?:\\.[^"\\]*)*"(\s*:)?|[\[\]{}]')


class _Unreadable(Exception):
    """The scan cannot read the text at ``pos`` (a syntax error, most likely)."""

    def __init__(self, pos: int):
        self.pos = pos


def _deep(label: str, line: int, what: str, limit: int = MAX_DEPTH) -> ScenarioError:
    return ScenarioError(
        label, f"line {line}: {what} nested deeper than {limit} levels, the limit (checked before parsing)"
    )


def _long_key(label: str, line: int, key: str) -> ScenarioError:
    shown = key if len(key) <= 40 else key[:37] + "..."
    return ScenarioError(
        label,
        f"line {line}: key {shown!r} is longer than {MAX_KEY_CHARS} characters, the limit (checked before "
        "parsing)",
    )


class _TomlScan:
    """One pass over a TOML text (see the module docstring); ``run`` raises ScenarioError or _Unreadable."""

    def __init__(self, text: str, label: str):
        self.text = text
        self.label = label
        self.pos = 0

    def line(self, pos: int | None = None) -> int:
        return self.text.count("\n", 0, self.pos if pos is None else pos) + 1

    def blank(self, newlines: bool = False) -> None:
        """Skip spaces and tabs (and, where ``newlines``, line ends and comments)."""
        text, n = self.text, len(self.text)
        while True:
            self.pos = _BLANK.match(text, self.pos).end()
            if not newlines or self.pos >= n:
                return
            c = text[self.pos]
            if c in "\r\n":
                self.pos += 1
            elif c == "#":
                end = text.find("\n", self.pos)
                self.pos = n if end < 0 else end
            else:
                return

    def key(self, holder: int) -> int:
        """Read a (dotted) key; the number of its parts. ``holder``: the level of the table that holds its
        first part; every part but the last opens a level below it (each checked as read)."""
        start, text = self.pos, self.text
        parts = 0
        while True:
            self.blank()
            pos = self.pos
            m = _BARE_KEY.match(text, pos) or _BASIC.match(text, pos) or _LITERAL.match(text, pos)
            if m is None:
                raise _Unreadable(self.pos)
            self.pos = m.end()
            parts += 1
            if self.pos - start > MAX_KEY_CHARS:
                raise _long_key(self.label, self.line(start), text[start : self.pos].strip())
            if holder + parts - 1 > MAX_DEPTH:
                raise _deep(self.label, self.line(start), "a dotted key")
            self.blank()
            if self.pos < len(text) and text[self.pos] == ".":
                self.pos += 1
                continue
            return parts

    def expect(self, token: str) -> None:
        self.blank()
        if not self.text.startswith(token, self.pos):
            raise _Unreadable(self.pos)
        self.pos += len(token)

    def run(self) -> None:
        text, n = self.text, len(self.text)
        table = 1  # the level of the current table's keys' container (the root table: 1)
        frames: list[list] = []  # open arrays / inline tables of a value: [kind, level, wants]
        while True:
            if not frames:  # between expressions, at the table level
                self.blank(newlines=True)
                if self.pos >= n:
                    return
                if text.startswith("[[", self.pos):
                    self.pos += 2
                    table = 1 + self.key(2) + 1  # the array of tables is a level, its table one more
                    if table > MAX_DEPTH:
                        raise _deep(self.label, self.line(), "an array of tables")
                    self.expect("]]")
                elif text[self.pos] == "[":
                    self.pos += 1
                    table = 1 + self.key(2)
                    self.expect("]")
                else:
                    level = table + self.key(table) - 1
                    self.expect("=")
                    self.value(level, frames)
                continue
            frame = frames[-1]
            kind, level, wants = frame
            self.blank(newlines=True)  # (inline tables are one line in TOML 1.0; tomllib says so, not us)
            if self.pos >= n:
                raise _Unreadable(self.pos)
            c = text[self.pos]
            if c == ("]" if kind == "[" else "}"):
                self.pos += 1
                frames.pop()
            elif wants == "sep":
                if c != ",":
                    raise _Unreadable(self.pos)
                self.pos += 1
                frame[2] = "value" if kind == "[" else "key"
            elif kind == "[":
                frame[2] = "sep"
                self.value(level, frames)
            else:
                inner = level + self.key(level) - 1
                self.expect("=")
                frame[2] = "sep"
                self.value(inner, frames)

    def value(self, level: int, frames: list) -> None:
        """Read one value held by a container of ``level``; an array or inline table opens a frame."""
        self.blank()
        text, pos = self.text, self.pos
        c = text[pos] if pos < len(text) else ""
        if c in ("[", "{"):
            if level + 1 > MAX_DEPTH:
                raise _deep(self.label, self.line(), "an array or inline table")
            flat = _FLAT_ARRAY.match(text, pos) if c == "[" else None
            if flat is not None:  # e.g. a position [x, y]: the common case, in one step
                self.pos = flat.end()
                return
            frames.append([c, level + 1, "value" if c == "[" else "key"])
            self.pos += 1
            return
        if c == '"':
            patterns = (_ML_BASIC, _BASIC)
        elif c == "'":
            patterns = (_ML_LITERAL, _LITERAL)
        else:
            patterns = (_DATETIME, _SCALAR)
        for pattern in patterns:
            m = pattern.match(text, pos)
            if m is not None:
                self.pos = m.end()
                return
        raise _Unreadable(pos)


def check_toml_text(text: str, label: str) -> None:
    """Refuse (ScenarioError naming ``label``, the line and the limit) a TOML text nested deeper than
    :data:`MAX_DEPTH` or with a key longer than :data:`MAX_KEY_CHARS`, before it is parsed."""
    scan = _TomlScan(text, label)
    try:
        scan.run()
    except _Unreadable as stop:
        end = text.find("\n", stop.pos)
        try:
            tomllib.loads(text if end < 0 else text[: end + 1])  # the line whole: its own line number
        except tomllib.TOMLDecodeError as exc:  # the parser's own words, with line and column
            raise ScenarioError(label, f"TOML syntax error: {exc}") from None
        except RecursionError:
            raise ScenarioError(label, "TOML nested too deeply") from None
        raise ScenarioError(
            label, f"line {scan.line(stop.pos)}: cannot be read here (refused before parsing)"
        ) from None


def check_json_text(text: str, label: str, extra_levels: int = 0) -> None:
    """The same limits for a JSON text (``extra_levels``: the levels of a body around the scenario)."""
    depth = 0
    limit = MAX_DEPTH + extra_levels
    for m in _JSON_TOKEN.finditer(text):
        token = m.group()
        if token[0] == '"':
            if m.group(1) is not None and len(token) - len(m.group(1)) - 2 > MAX_KEY_CHARS:
                raise _long_key(label, text.count("\n", 0, m.start()) + 1, token)
        elif token in "[{":
            depth += 1
            if depth > limit:
                raise _deep(label, text.count("\n", 0, m.start()) + 1, "a value", limit)
        else:
            depth -= 1
