"""Which code made a study's numbers: a fingerprint of the core's sources (``shared/pinswarm``).

``results.json`` records it, and a Dask cluster's workers must report the same one before they run a task
(:mod:`pinswarm.experiments.cluster`), so that numbers from other code never mix in.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

__all__ = ["source_fingerprint"]


def source_fingerprint() -> str:
    """SHA-1 (16 hex digits) of the core's sources (``shared/pinswarm``): which code made the numbers."""
    import pinswarm.engine

    root = Path(pinswarm.engine.__file__).resolve().parents[1]
    h = hashlib.sha1()
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]
