"""Plug-in modules named by a scenario: ``plugins = ["my_package.toy_pin", "toy_pin.py"]``.

Each entry is imported before the scenario is validated, so the methods it registers (see
:mod:`pinswarm.registry`) are valid names in it. An entry is either a dotted module name, imported with
``importlib.import_module`` (it must be on ``sys.path``), or a path to a ``.py`` file, relative to the
scenario file's folder; a path is stored absolute in the resolved scenario (``Scenario.to_dict``), so
every process of a distributed run (``pinswarm up``), which parses that resolved scenario, imports the
same file and has the same registry. A file is imported once per process, under a module name derived
from its absolute path.

Importing a module runs its code: only scenarios one trusts should name plug-ins. The gateway refuses
plug-ins that its own process has not imported already (``parse_scenario(allow_plugins=False)``).
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import re
import sys
from pathlib import Path

_MODULE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")
_loaded: set[str] = set()


class PluginError(ValueError):
    def __init__(self, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


def _is_path(entry: str) -> bool:
    return entry.endswith(".py") or "/" in entry


def _module_name(path: Path) -> str:
    digest = hashlib.sha256(str(path).encode()).hexdigest()[:12]
    return f"pinswarm_plugin_{re.sub(r'[^A-Za-z0-9_]', '_', path.stem)}_{digest}"


def _import_file(path: Path) -> None:
    name = _module_name(path)
    if name in sys.modules:
        return
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot load {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise


def load_plugins(entries: list, source: str) -> list[str]:
    """Import every entry (see the module docstring); return them resolved (paths made absolute).

    ``source`` is the scenario's source; a relative path is taken from its folder (the working folder for
    an inline or bundled scenario). Raises :class:`PluginError` naming ``plugins[i]``.
    """
    base = Path(source).parent if source and not source.startswith(("<", "bundled:")) else Path.cwd()
    out = []
    for i, entry in enumerate(entries):
        where = f"plugins[{i}]"
        if not isinstance(entry, str):
            raise PluginError(where, f"must be a module name or a .py path, got {type(entry).__name__}")
        try:
            if _is_path(entry):
                path = Path(entry) if Path(entry).is_absolute() else base / entry
                path = path.resolve()
                if path.suffix != ".py" or not path.is_file():
                    raise PluginError(where, f"no such plug-in file {str(path)!r}")
                _import_file(path)
                resolved = str(path)
            else:
                if not _MODULE.match(entry):
                    raise PluginError(where, f"{entry!r} is not a module name")
                importlib.import_module(entry)
                resolved = entry
        except PluginError:
            raise
        except Exception as exc:  # the plug-in's own error: name the entry, not a traceback
            raise PluginError(where, f"importing {entry!r} failed: {type(exc).__name__}: {exc}") from None
        _loaded.add(resolved)
        out.append(resolved)
    return out


def loaded(entry: object) -> bool:
    """True when ``entry`` (as stored in a resolved scenario) was imported by :func:`load_plugins`."""
    return isinstance(entry, str) and (entry in _loaded or (not _is_path(entry) and entry in sys.modules))
