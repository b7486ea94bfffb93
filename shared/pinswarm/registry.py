"""Registries: the one list of each kind of pluggable method (pin selection, planner, controller term,
obstacle shape).

A method is one module that registers itself::

    from pinswarm.network.pins import PinMethod, PIN_SELECTIONS

    PIN_SELECTIONS.register(PinMethod("toy", dense=my_rule))

and every reader asks the registry: the scenario schema accepts ``control.pin_selection = "toy"``, the
CLI's help and the docs table list it, and the monitor calls it. A scenario loads such modules itself
with ``plugins = ["my_package.toy_pin", "toy_pin.py"]`` (see :mod:`pinswarm.plugins`), so every process
of a run, in-process or distributed, has the same registry before it validates the scenario.

The built-in entries live beside their code (:mod:`pinswarm.network.pins`, :mod:`pinswarm.planning.planner`,
:mod:`pinswarm.components.terms`, :mod:`pinswarm.shapes`);
:func:`registry` imports that module on first use.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator, Sequence
from typing import Generic, TypeVar

T = TypeVar("T")

# registry name -> the module that defines the registry and its built-in entries
_HOMES = {
    "pin_selection": "pinswarm.network.pins",
    "planner": "pinswarm.planning.planner",
    "controller_term": "pinswarm.components.terms",
    "obstacle_shape": "pinswarm.shapes",
}
_REGISTRIES: dict[str, Registry] = {}


class RegistryError(ValueError):
    """An unknown name, or a second, different entry under a name already taken."""


class Registry(Sequence, Generic[T]):
    """Named entries of one kind, in registration order. As a sequence it is the tuple of the names."""

    def __init__(self, name: str, kind: str):
        self.name = name
        self.kind = kind
        self._entries: dict[str, T] = {}
        _REGISTRIES[name] = self

    def register(self, entry: T, name: str | None = None) -> T:
        """Add ``entry`` under ``name`` (default ``entry.name``). Registering the same entry again (a
        module imported twice) is a no-op; a different entry under a taken name raises."""
        key = name if name is not None else entry.name  # type: ignore[attr-defined]
        if not isinstance(key, str) or not key.isidentifier() and not key.replace("-", "_").isidentifier():
            raise RegistryError(f"{self.kind}: bad name {key!r} (letters, digits, _ and -)")
        old = self._entries.get(key)
        if old is not None and _identity(old) != _identity(entry):
            raise RegistryError(f"{self.kind} {key!r} is already registered (by {_identity(old)})")
        self._entries[key] = entry
        return entry

    def get(self, name: str) -> T:
        try:
            return self._entries[name]
        except (KeyError, TypeError):
            raise RegistryError(
                f"unknown {self.kind} {name!r}; expected one of {', '.join(map(repr, self._entries))}"
            ) from None

    def names(self) -> tuple[str, ...]:
        return tuple(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(tuple(self._entries))

    def __getitem__(self, key: int | str):
        """An int indexes the names (so a registry reads as a tuple of names); a string gets the entry."""
        return self.get(key) if isinstance(key, str) else self.names()[key]

    def __len__(self) -> int:
        return len(self._entries)

    def __repr__(self) -> str:
        return f"Registry({self.name!r}: {', '.join(self._entries)})"


def _identity(entry: object) -> str:
    """Where an entry was defined: equal for the same code imported twice (e.g. by path and by name)."""
    fn = (
        getattr(entry, "dense", None)
        or getattr(entry, "search", None)
        or getattr(entry, "term", None)
        or getattr(entry, "lower", None)
        or entry
    )
    code = getattr(fn, "__code__", None)
    return f"{code.co_filename}:{code.co_firstlineno}" if code is not None else repr(fn)


def registry(name: str) -> Registry:
    """The registry called ``name`` (``"pin_selection"``, ``"planner"``, ``"controller_term"`` or
    ``"obstacle_shape"``)."""
    if name not in _REGISTRIES:
        if name not in _HOMES:
            raise RegistryError(f"no registry {name!r}; known: {', '.join(_HOMES)}")
        importlib.import_module(_HOMES[name])
    return _REGISTRIES[name]
