"""Scenario errors: :class:`ScenarioError` (every problem, each naming its field) and pydantic's
validation errors put into words naming the TOML path (``obstacles.circle[2].radius: must be > 0``)."""

from __future__ import annotations

import difflib
from collections.abc import Mapping
from typing import Any

import numpy as np
from pydantic import ValidationError

from pinswarm.scenario import model as M


class ScenarioError(ValueError):
    """A scenario is invalid. ``field`` is the first culprit's dotted path (``"obstacles.circle[2].radius"``),
    ``message`` its message; ``errors`` is every ``(field, message)`` found, the first included."""

    def __init__(self, field: str, message: str, errors: list[tuple[str, str]] | None = None):
        self.errors = list(errors) if errors else [(field, message)]
        super().__init__("; ".join(f"{f}: {m}" for f, m in self.errors))
        self.field = field
        self.message = message

    @classmethod
    def of(cls, errors: list[tuple[str, str]]) -> ScenarioError:
        return cls(errors[0][0], errors[0][1], errors)

    def __reduce__(self):
        return (type(self), (self.field, self.message, self.errors))


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _tname(value: Any) -> str:
    if isinstance(value, bool | np.bool_):
        return "boolean"
    if isinstance(value, int | np.integer):
        return "integer"
    if isinstance(value, float | np.floating):
        return "float"
    if isinstance(value, str):
        return "string"
    if isinstance(value, list | tuple | np.ndarray):
        return "array"
    if isinstance(value, Mapping):
        return "table"
    return "null" if value is None else type(value).__name__


def _short(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


# ------------------------------------------------------------------------------- model errors, in words
def _loc(loc: tuple) -> str:
    out = ""
    for part in loc:
        out = f"{out}[{part}]" if isinstance(part, int) else _join(out, str(part))
    return out or "<root>"


def _allowed(loc: tuple) -> tuple[str, ...]:
    key = ".".join(str(p) for p in loc if not isinstance(p, int))
    # an array of tables is named with "[]" in M.tables(); find the table by its plain dotted name
    for name, table in M.tables().items():
        if name.replace("[]", "") == key:
            return tuple(table.model_fields)
    return ()


def _words(err: dict) -> str:
    kind, value, ctx = err["type"], err.get("input"), err.get("ctx") or {}
    got = f"got {_tname(value)} {_short(value)}" if value is not None else "got null"
    if kind == "missing":
        return "required"
    if kind == "extra_forbidden":
        allowed = _allowed(err["loc"][:-1])
        close = difflib.get_close_matches(str(err["loc"][-1]), allowed, n=1, cutoff=0.6)
        hint = f"did you mean {close[0]!r}? " if close else ""
        return f"unknown key ({hint}allowed: {', '.join(allowed)})"
    if kind.startswith("int_"):
        return f"must be an integer, {got}"
    if kind.startswith("float_"):
        big = isinstance(value, int) and not isinstance(value, bool)
        return f"must be a {'finite ' if big else ''}number, {got}"
    if kind == "finite_number":
        return f"must be finite, got {value!r}"
    if kind.startswith("bool_"):
        return f"must be true or false, {got}"
    if kind.startswith("string_type"):
        return f"must be a string, {got}"
    if kind == "string_pattern_mismatch":
        return f"{_short(value)} is not allowed (must match {ctx.get('pattern')})"
    if kind == "string_too_long":
        return f"longer than {ctx.get('max_length')} characters"
    if kind in ("list_type", "tuple_type"):
        return f"must be an array, {got}"
    if kind in ("model_type", "dict_type", "model_attributes_type"):
        return f"must be a table, got {_tname(value)}"
    if kind == "literal_error":
        return f"must be one of {ctx.get('expected')}; got {_short(value)}"
    bounds = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<", "less_than_equal": "<="}
    if kind in bounds:
        limit = next(iter(ctx.values()))
        return f"must be {bounds[kind]} {limit:g}, got {value!r}"
    if kind == "too_short":
        return f"must have at least {ctx.get('min_length')} item(s), got {ctx.get('actual_length')}"
    if kind == "too_long":
        return f"must have at most {ctx.get('max_length')} items, got {ctx.get('actual_length')}"
    if kind == "value_error":
        return str(err["msg"]).removeprefix("Value error, ")
    return str(err["msg"])


_HINTS = {
    "world.dt": f"explicit Euler is unstable above {M.DT_MAX} s ({M.DT_RECOMMENDED} s or less advised)",
    "format": f"unsupported version (this build reads {M.FORMAT_VERSION})",
    "scenario.name": f"names are folder names: {M.NAME_CHARS}",
}


def _model_errors(exc: ValidationError) -> list[tuple[str, str]]:
    out = []
    for err in exc.errors(include_url=False):
        where = _loc(err["loc"])
        message = _words(err)
        if where in _HINTS and err["type"] in (
            "less_than_equal",
            "greater_than_equal",
            "string_pattern_mismatch",
        ):
            message = f"{message}; {_HINTS[where]}"
        out.append((where, message))
    return out
