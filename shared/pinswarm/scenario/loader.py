"""Load scenarios: bundled by name (``bundled/NAME.toml``), from a TOML file, or from a mapping.

A bundled scenario's ``source`` is ``"bundled:NAME"``; a file's is its path as given. A name containing a
path separator or ending in ``.toml`` is always a path; a bare name is looked up among the bundled
scenarios first, then as a file.
"""

from __future__ import annotations

import os
import tomllib
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

from pinswarm.scenario.schema import Scenario, ScenarioError, parse_scenario
from pinswarm.scenario.text_limits import check_toml_text

__all__ = ["BUNDLED_PREFIX", "bundled_names", "list_bundled", "load_scenario", "parse_scenario"]

BUNDLED_PREFIX = "bundled:"
MAX_FILE_BYTES = 64 * 1024 * 1024  # a scenario of 100 000 explicit agents is ~6 MB


def _bundled_dir():
    return resources.files("pinswarm.scenario").joinpath("bundled")


def bundled_names() -> list[str]:
    """Names of the bundled scenarios, sorted."""
    return sorted(p.name[: -len(".toml")] for p in _bundled_dir().iterdir() if p.name.endswith(".toml"))


def _parse_toml(text: str, label: str) -> dict[str, Any]:
    """The TOML text's mapping, once its nesting and keys are within the limits (checked on the text
    first: :mod:`pinswarm.scenario.text_limits`)."""
    check_toml_text(text, label)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:  # the message carries "(at line L, column C)"
        raise ScenarioError(label, f"TOML syntax error: {exc}") from None
    except RecursionError:
        raise ScenarioError(label, "TOML nested too deeply") from None


def _read(name_or_path: str | os.PathLike) -> tuple[str, str]:
    """(text, source) of a bundled name or a file path."""
    raw = os.fspath(name_or_path)
    is_path = isinstance(name_or_path, os.PathLike) or raw.endswith(".toml") or "/" in raw or os.sep in raw
    if not is_path and raw in bundled_names():
        return _bundled_dir().joinpath(f"{raw}.toml").read_text(encoding="utf-8"), BUNDLED_PREFIX + raw
    path = Path(raw)
    try:
        if not path.is_file():
            hint = "" if is_path else f" (bundled: {', '.join(bundled_names())})"
            raise ScenarioError(raw, f"no such bundled scenario or file{hint}")
        if path.stat().st_size > MAX_FILE_BYTES:
            raise ScenarioError(raw, f"larger than {MAX_FILE_BYTES // 2**20} MiB")
        return path.read_text(encoding="utf-8"), raw
    except UnicodeDecodeError as exc:
        raise ScenarioError(raw, f"not UTF-8 text ({exc})") from None
    except OSError as exc:
        raise ScenarioError(raw, f"cannot read ({exc.strerror})") from None
    except ValueError as exc:  # e.g. an embedded NUL in the path
        raise ScenarioError("scenario", f"bad path {raw!r} ({exc})") from None


def load_scenario(name_or_path: str | os.PathLike, *, overrides: Mapping[str, Any] | None = None) -> Scenario:
    """Load a bundled scenario by name or a TOML file, apply dotted-key ``overrides``, validate.

    Raises :class:`ScenarioError` (a TOML syntax error names the file and the line).
    """
    text, source = _read(name_or_path)
    return parse_scenario(_parse_toml(text, source), source, overrides=overrides)


def list_bundled() -> list[tuple[str, str]]:
    """``(name, description)`` of every bundled scenario, sorted by name."""
    out = []
    for name in bundled_names():
        mapping = _parse_toml(_bundled_dir().joinpath(f"{name}.toml").read_text(encoding="utf-8"), name)
        out.append((name, str(mapping.get("scenario", {}).get("description", ""))))
    return out
