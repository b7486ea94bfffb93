"""SIGTERM / SIGINT during a run: caught, so the run stops between ticks and keeps its record.

A run stopped this way says so ("interrupted by SIGTERM"), flags its record ``interrupted`` and exits
with the shell's code for the signal, 128 + its number (130 for SIGINT, 143 for SIGTERM), which is
neither a success (0), a failed run (1) nor bad input (2).

:class:`ExitOnSignal` is for a command that serves until it is told to stop (``serve``): the signal
unwinds it as an exception (:class:`Stopped`), so every ``finally`` runs (the router ended, the identity
folder removed). uvicorn catches SIGTERM / SIGINT while it serves and raises the signal again once it has
shut down; with the default handler in place that second signal killed the process before its
``finally`` blocks, leaving the zenoh identity folder behind.
"""

from __future__ import annotations

import signal
from collections.abc import Callable

SIGNALS = (signal.SIGTERM, signal.SIGINT)


class Interrupt:
    """Within ``with Interrupt(on_signal):`` the first SIGTERM / SIGINT is recorded (``signum``) and
    ``on_signal()`` is called; the previous handlers are restored on exit."""

    def __init__(self, on_signal: Callable[[], None] | None = None):
        self.on_signal = on_signal
        self.signum: int | None = None
        self._previous: dict = {}

    def _handle(self, signum, frame) -> None:
        if self.signum is None:
            self.signum = signum
        if self.on_signal is not None:
            self.on_signal()

    def __enter__(self) -> Interrupt:
        self._previous = {s: signal.signal(s, self._handle) for s in SIGNALS}
        return self

    def __exit__(self, *exc) -> None:
        for s, h in self._previous.items():
            signal.signal(s, h)

    @property
    def caught(self) -> bool:
        return self.signum is not None

    @property
    def name(self) -> str:
        return signal.Signals(self.signum).name if self.signum is not None else ""

    @property
    def exit_code(self) -> int:
        return 128 + int(self.signum or 0)


class Stopped(BaseException):
    """A SIGTERM / SIGINT turned into an exception by :class:`ExitOnSignal` (not an ``Exception``, so that
    no ``except Exception`` swallows it)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum

    @property
    def name(self) -> str:
        return signal.Signals(self.signum).name

    @property
    def exit_code(self) -> int:
        return 128 + int(self.signum)


class ExitOnSignal:
    """Within ``with ExitOnSignal():`` the first SIGTERM / SIGINT raises :class:`Stopped` in the main
    thread (a later one while unwinding is ignored); the previous handlers are restored on exit."""

    def __init__(self):
        self._previous: dict = {}
        self._raised = False

    def _handle(self, signum, frame) -> None:
        if not self._raised:
            self._raised = True
            raise Stopped(signum)

    def __enter__(self) -> ExitOnSignal:
        self._previous = {s: signal.signal(s, self._handle) for s in SIGNALS}
        return self

    def __exit__(self, *exc) -> None:
        for s, h in self._previous.items():
            signal.signal(s, h)
