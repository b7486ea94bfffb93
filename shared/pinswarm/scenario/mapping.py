"""Scenario input as plain data: :func:`plain` (bounded copy into Python types) and dotted-key
:func:`apply_overrides`. Both refuse what could exhaust the stack or memory before validation starts."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from pinswarm.scenario.errors import ScenarioError, _join, _tname

MAX_DEPTH = 16  # nesting of tables and arrays (a scenario needs 4)
MAX_NODES = (
    2_000_000  # values in one scenario mapping (100 000 agents with positions and velocities ~ 600 000)
)
MAX_OVERRIDE_PARTS = 8


def plain(value: Any, path: str = "") -> Any:
    """A copy of ``value`` in plain Python types (tuples and arrays become lists, numpy scalars Python
    ones). Refuses nesting deeper than ``MAX_DEPTH``, more than ``MAX_NODES`` values, non-string keys
    and types no scenario holds; iterative, so no input can exhaust the stack."""
    budget = [MAX_NODES]

    def scalar(v: Any, where: str) -> Any:
        if isinstance(v, bool | np.bool_):
            return bool(v)
        if isinstance(v, int | np.integer):
            return int(v)
        if isinstance(v, float | np.floating):
            return float(v)
        if v is None or isinstance(v, str):
            return v
        raise ScenarioError(where or "<root>", f"unsupported value of type {type(v).__name__}")

    def container(v: Any) -> bool:
        return isinstance(v, Mapping | list | tuple | np.ndarray)

    def fresh(v: Any) -> Any:
        return {} if isinstance(v, Mapping) else []

    if not container(value):
        return scalar(value, path)
    root = fresh(value)
    stack = [(value, root, path, 1)]
    while stack:
        src, dst, where, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise ScenarioError(where or "<root>", f"nested deeper than {MAX_DEPTH} levels")
        items = (
            src.items()
            if isinstance(src, Mapping)
            else enumerate(np.asarray(src, dtype=object).tolist() if isinstance(src, np.ndarray) else src)
        )
        for key, v in items:
            budget[0] -= 1
            if budget[0] < 0:
                raise ScenarioError(where or "<root>", f"more than {MAX_NODES} values")
            if isinstance(src, Mapping) and not isinstance(key, str):
                raise ScenarioError(where or "<root>", f"keys must be strings, got {_tname(key)}")
            sub = _join(where, key) if isinstance(src, Mapping) else f"{where}[{key}]"
            if container(v):
                out = fresh(v)
                stack.append((v, out, sub, depth + 1))
            else:
                out = scalar(v, sub)
            if isinstance(dst, dict):
                dst[key] = out
            else:
                dst.append(out)
    return root


def apply_overrides(mapping: Mapping, overrides: Mapping[str, Any] | None) -> dict:
    """A copy of ``mapping`` (in plain types, see :func:`plain`) with ``overrides`` applied.

    Keys are dotted table paths (``"world.duration"``, ``"params.c1_alpha"``, ``"seed"``); a table value is
    merged into the existing table, any other value replaces it, and ``None`` deletes the key (e.g.
    ``{"agents.positions": None, "agents.region": {...}}``). The result is validated like any scenario, so
    an override obeys the same ranges as the field it sets.
    """
    if not isinstance(mapping, Mapping):
        raise ScenarioError("<root>", f"must be a table, got {_tname(mapping)}")
    out = plain(mapping)
    if overrides is None:
        return out
    if not isinstance(overrides, Mapping):
        raise ScenarioError("overrides", f"must be a table of dotted keys, got {_tname(overrides)}")

    def merge(node: dict, key: str, value: Any) -> None:
        if value is None:
            node.pop(key, None)
        elif isinstance(value, dict) and isinstance(node.get(key), dict):
            for k, v in value.items():
                merge(node[key], k, v)
        else:
            node[key] = value

    for key, value in overrides.items():
        parts = str(key).split(".")
        if len(parts) > MAX_OVERRIDE_PARTS or not all(parts):
            raise ScenarioError(f"overrides.{str(key)[:60]}", "not a dotted key of the scenario")
        value = plain(value, str(key))
        node = out
        for depth, part in enumerate(parts[:-1]):
            nxt = node.get(part)
            if nxt is None:
                nxt = node[part] = {}
            elif not isinstance(nxt, dict):
                raise ScenarioError(".".join(parts[: depth + 1]), f"is not a table; cannot override {key}")
            node = nxt
        merge(node, parts[-1], value)
    plain(out)  # the merged result obeys the same depth and size limits
    return out
