"""A warm parent for the services of a run: one interpreter imports them once, every service forks from it.

Started as its own interpreter (multiprocessing's forkserver, which execs a fresh Python), the zygote
imports numpy, zenoh, the compiled kernels and every service module before the first fork; each
service is then a fork of it that runs ``pinswarm.services.<module>.main(argv)``. So N services pay the
imports once instead of N times (15 processes at ~0.9 s each were ~13 s of CPU on 2 cores). No zenoh
session exists in the zygote: each service opens its own after the fork.

Each forked service gets, as an exec'd one did: its output on its log file, /dev/null on stdin, the
launcher's child environment (:func:`pinswarm.services.launcher.child_env`: the gateway's tokens
stripped) and PR_SET_PDEATHSIG, here on the zygote, which itself ends when the launcher does (its
control pipe closes). The zygote is started from an environment without the tokens too, so no
service's /proc/PID/environ holds them. :class:`ForkedService` gives the launcher the ``subprocess``
handle it supervises (``pid``, ``poll``, ``wait``, ``send_signal``, ``terminate``, ``kill``,
``returncode``); PIDs are real, so every process is still ended by PID. Each service retitles itself
(setproctitle) with the command line an exec'd one would have, so ``ps`` and /proc/PID/cmdline say
which service it is.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import subprocess
import sys
from pathlib import Path

SERVICES = ("agent", "monitor", "operator", "recorder", "router", "world")
# setproctitle first: it must see the process's environ before anything changes it
PRELOAD = (
    "setproctitle",
    "numpy",
    "zenoh",
    "pinswarm.kernels",
    *(f"pinswarm.services.{s}" for s in SERVICES),
)

_context = None


def _context_started(env: dict):
    """multiprocessing's forkserver context, its server started under ``env`` (once per process)."""
    global _context
    if _context is None:
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(list(PRELOAD))
        saved = dict(os.environ)
        try:  # the server inherits the environment it is started in: the child environment
            os.environ.clear()
            os.environ.update(env)
            from multiprocessing import forkserver

            forkserver.ensure_running()
            from pinswarm.kernels import lib

            lib()  # the kernels' cache is warm before any service needs it
        finally:
            os.environ.clear()
            os.environ.update(saved)
        _context = ctx
    return _context


def _run_service(module: str, argv: list[str], log_path: str, env: dict) -> None:
    """In the forked child: the service's stdio and environment, then its ``main``."""
    from pinswarm.services.launcher import _die_with_parent

    _die_with_parent()
    fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    null = os.open(os.devnull, os.O_RDONLY)
    for target, source in ((0, null), (1, fd), (2, fd)):
        os.dup2(source, target)
    os.close(fd)
    os.close(null)
    sys.stdout = open(1, "w", buffering=1, closefd=False)  # noqa: SIM115 - the process's own stdio
    sys.stderr = open(2, "w", buffering=1, closefd=False)  # noqa: SIM115
    import importlib

    import setproctitle

    # ps, top and /proc/PID/cmdline name the service as an exec'd one would, not the forkserver (before
    # the environment is replaced: setproctitle finds the title's room from the process's own environ)
    setproctitle.setproctitle(" ".join([sys.executable, "-m", f"pinswarm.services.{module}", *argv]))
    os.environ.clear()
    os.environ.update(env)

    main = importlib.import_module(f"pinswarm.services.{module}").main
    sys.exit(main(argv))


class ForkedService:
    """The ``subprocess.Popen`` surface the launcher uses, over a service forked from the zygote."""

    def __init__(self, module: str, argv: list[str], log_path: Path, env: dict):
        ctx = _context_started(env)
        self._proc = ctx.Process(target=_run_service, args=(module, argv, str(log_path), env), daemon=False)
        self._proc.start()
        self.pid = self._proc.pid
        self.args = [f"pinswarm.services.{module}", *argv]

    @property
    def returncode(self) -> int | None:
        return self._proc.exitcode

    def poll(self) -> int | None:
        return self._proc.exitcode

    def wait(self, timeout: float | None = None) -> int:
        self._proc.join(timeout)
        if self._proc.exitcode is None:
            raise subprocess.TimeoutExpired(self.args, timeout)
        return self._proc.exitcode

    def send_signal(self, sig: int) -> None:
        if self._proc.exitcode is None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(self.pid, sig)

    def terminate(self) -> None:
        self._proc.terminate()

    def kill(self) -> None:
        self._proc.kill()
