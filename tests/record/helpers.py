"""Real ``pinswarm`` processes writing records, for the record tests."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np

PINSWARM = [sys.executable, "-m", "pinswarm.cli.main"]


def cli(*args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([*PINSWARM, *args], capture_output=True, text=True, timeout=timeout)


def start(*args: str) -> subprocess.Popen:
    return subprocess.Popen([*PINSWARM, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_for_chunks(out: Path, n: int, proc: subprocess.Popen, timeout: float = 300) -> None:
    """Wait until ``out/chunks/`` holds ``n`` flushed chunks (the process must still be running)."""
    deadline = time.monotonic() + timeout
    while len(list((out / "chunks").glob("[0-9]*.npz"))) < n:
        assert proc.poll() is None, f"the run ended before {n} chunks: {proc.stderr.read()[-2000:]}"
        assert time.monotonic() < deadline, f"no {n} chunks in {timeout} s"
        time.sleep(0.05)


def assert_prefix(partial: dict, full: dict, names) -> int:
    """Every array of ``partial`` is, bit for bit, the first rows of the same array of ``full``."""
    rows = len(partial["tick"])
    assert 0 < rows < len(full["tick"])
    for name in names:
        assert partial[name].dtype == full[name].dtype, name
        assert np.array_equal(partial[name], full[name][:rows], equal_nan=True), name
    return rows
