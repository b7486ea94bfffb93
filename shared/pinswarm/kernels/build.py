"""Compile the tick kernels' C sources once and load them as the CPython module ``_pk``.

The kernels (``*.c`` beside this module) are plain C99 loops over whole arrays; ``module.c`` wraps them
for Python. They are compiled with the machine's C compiler (``$CC``, else ``cc``/``gcc``), against this
Python's and numpy's headers, into a module cached under ``$PINSWARM_KERNEL_CACHE`` (default
``~/.cache/pinswarm/kernels``), named by a digest of the sources, the flags, the compiler's name and
the Python and numpy versions, so a changed source or ABI gives a new module and never a stale one.
``make setup`` warms the cache (``python -m pinswarm.kernels``); a cold cache compiles at first use
with a line on stderr (about 1 s), and concurrent first uses (test workers, service processes) each
write a private temporary file and rename it into place, so none sees a half-written library.

Floating point stays IEEE: ``-ffp-contract=off`` (no fused multiply-add the numpy expressions do not
have), no ``-ffast-math``, no ``-march=native``; the results are bit for bit those of the same
expression evaluated by numpy, and the same on every machine of one architecture (docs/choices.md,
"Compiled kernels").
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

import numpy as np

SOURCES = ("module.c", "graph.c", "sense.c", "terms.c", "safety.c", "tables.c")
HEADERS = ("common.h", "kernels.h")
FLAGS = ("-O2", "-std=c99", "-fPIC", "-shared", "-ffp-contract=off", "-fno-fast-math", "-fno-math-errno")
_HERE = Path(__file__).resolve().parent


class KernelBuildError(RuntimeError):
    """The C compiler is missing or failed; the message carries its command and output."""


def compiler() -> str:
    for name in (os.environ.get("CC"), "cc", "gcc"):
        if name and shutil.which(name):
            return name
    raise KernelBuildError("no C compiler found (set CC, or install gcc): pinswarm's tick kernels need one")


def cache_dir() -> Path:
    """``$PINSWARM_KERNEL_CACHE``, else ``~/.cache/pinswarm/kernels``, else (a home that cannot be
    written) a folder of this user's in the temporary directory."""
    root = os.environ.get("PINSWARM_KERNEL_CACHE")
    if root:
        return Path(root)
    home = Path.home() / ".cache" / "pinswarm" / "kernels"
    try:
        home.mkdir(parents=True, exist_ok=True)
        if os.access(home, os.W_OK):
            return home
    except OSError:
        pass
    return Path(tempfile.gettempdir()) / f"pinswarm-kernels-{os.getuid()}"


def _digest(cc: str) -> str:
    """The cache key: the sources, the flags and includes, the compiler's name, Python's and numpy's
    versions (the ABI). Not the compiler's version (asking it costs a process at every start):
    ``python -m pinswarm.kernels --rebuild`` recompiles after a compiler upgrade."""
    h = hashlib.sha256()
    for name in SOURCES + HEADERS:
        h.update(name.encode())
        h.update((_HERE / name).read_bytes())
    h.update(" ".join((cc, *FLAGS, *_includes())).encode())
    h.update(f"{sys.version} {np.__version__} {sysconfig.get_config_var('EXT_SUFFIX')}".encode())
    return h.hexdigest()[:20]


def library_path(rebuild: bool = False) -> Path:
    """The cached module of the current sources (compiled now if absent, or if ``rebuild``)."""
    cc = compiler()
    path = cache_dir() / f"pinswarm-kernels-{_digest(cc)}{sysconfig.get_config_var('EXT_SUFFIX') or '.so'}"
    if rebuild or not path.exists():
        _compile(cc, path)
    return path


def _compile(cc: str, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    print("pinswarm: compiling the tick kernels (once per source change, about 1 s) ...", file=sys.stderr)
    fd, tmp = tempfile.mkstemp(prefix=".build-", suffix=".so", dir=path.parent)
    os.close(fd)
    cmd = [cc, *FLAGS, *_includes(), "-o", tmp, *(str(_HERE / s) for s in SOURCES), "-lm"]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        if proc.returncode != 0:
            raise KernelBuildError(f"{' '.join(cmd)} failed:\n{proc.stderr}")
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _includes() -> tuple[str, ...]:
    return (f"-I{sysconfig.get_paths()['include']}", f"-I{np.get_include()}")


def load():
    """The module ``_pk`` (compiled first if its cache is cold)."""
    path = str(library_path())
    loader = importlib.machinery.ExtensionFileLoader("_pk", path)
    spec = importlib.util.spec_from_file_location("_pk", path, loader=loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module
