"""Progress bars (tqdm on stderr) for anything that may take more than a couple of seconds.

A bar appears only on a terminal (``disable=None``: tqdm stays silent when stderr is a file or a pipe,
so logs get no ``\\r`` frames) and only once the work has lasted ``DELAY`` seconds (``delay=``), so a
quick command prints nothing extra however large it looked beforehand.
"""

from __future__ import annotations

import sys

DELAY = 2.0  # s before a bar shows


def progress_bar(
    total: int, *, unit: str, desc: str | None = None, enabled: bool = True, leave: bool = False
):
    """A tqdm bar of ``total`` steps; ``enabled=False`` (``--quiet``) turns it off everywhere."""
    from tqdm import tqdm

    return tqdm(
        total=total,
        desc=desc,
        unit=unit,
        file=sys.stderr,
        leave=leave,
        delay=DELAY,
        disable=None if enabled else True,
        dynamic_ncols=True,
    )
