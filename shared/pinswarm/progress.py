"""Progress bars (tqdm on stderr) for anything that may take more than a couple of seconds.

A bar appears only on a terminal (``disable=None``: tqdm stays silent when stderr is a file or a pipe,
so logs get no ``\\r`` frames) and only once the work has lasted ``DELAY`` seconds (``delay=``), so a
quick command prints nothing extra however large it looked beforehand. ``PINSWARM_PROGRESS_DELAY``
(seconds) changes that wait.
"""

from __future__ import annotations

import os
import sys

DELAY = 2.0  # s before a bar shows (default)


def progress_bar(
    total: int, *, unit: str, desc: str | None = None, enabled: bool = True, leave: bool = False
):
    """A tqdm bar of ``total`` steps; ``enabled=False`` (``--quiet``) turns it off everywhere."""
    from tqdm import tqdm

    try:
        delay = max(0.0, float(os.environ.get("PINSWARM_PROGRESS_DELAY", DELAY)))
    except ValueError:
        delay = DELAY

    return tqdm(
        total=total,
        desc=desc,
        unit=unit,
        file=sys.stderr,
        leave=leave,
        delay=delay,
        disable=None if enabled else True,
        dynamic_ncols=True,
    )
