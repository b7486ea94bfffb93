"""Optional per-tick timestamps of a service (``PINSWARM_TRACE_DIR``), to see where a tick's time goes.

Each mark is ``time.monotonic()`` (one clock for every process of the machine); the trace is written at
exit as ``<dir>/<service>.trace.json``: {tick: {mark: seconds}}. Off (no cost) when the variable is unset.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path


class Trace:
    def __init__(self, service: str):
        self.service = service
        self.dir = os.environ.get("PINSWARM_TRACE_DIR")
        self.marks: dict[int, dict[str, float]] = {}

    def mark(self, tick: int, name: str) -> None:
        if self.dir:
            self.marks.setdefault(int(tick), {})[name] = time.monotonic()

    def write(self) -> None:
        if self.dir:
            Path(self.dir).mkdir(parents=True, exist_ok=True)
            (Path(self.dir) / f"{self.service}.trace.json").write_text(json.dumps(self.marks))
