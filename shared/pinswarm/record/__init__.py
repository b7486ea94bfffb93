"""The run record: ``run.npz`` (one row per recorded tick) and ``run.json`` (scenario, events, summary).

Both files are byte-for-byte deterministic: the zip entries carry a fixed timestamp, arrays are written in
a fixed order, and the JSON is sorted with no wall-clock content. They carry one run id (the npz's zip
comment, run.json's ``run_id``) and run.json holds the npz's SHA-256 (``npz_digest``), which
:func:`load_run` checks. A run writing to a folder streams its rows to ``OUT/chunks/`` as it goes
(:mod:`pinswarm.record.chunks`) and consolidates them at the end; :func:`load_run` reads the chunks of
a run that never finished (flagged ``partial``). Every file is written atomically
(:mod:`pinswarm.record.files`). The format in full: docs/record-format.md.

Arrays (row k: the state at tick k, the input applied from k to k+1, and the grouping used to compute it):

===========  =========  ==========================================================================
``t``        (T,)       time of tick k, seconds
``tick``     (T,)       tick index k
``q, p, u``  (T, N, 2)  position, velocity, the input integrated (after the safety filter)
``u_nominal`` (T, N, 2) the nominal input of eq 17 (equal to ``u`` under the paper model)
``safety``   (T, N)     safety filter mode: 0 untouched, 1 saturated at u_max, 2 a barrier row binds,
                        3 infeasible (least-violation fallback); see ``pinswarm.model.safety``
``group``    (T, N)     group id, -1 for a failed agent
``pin``      (T, N)     pin flag (g_i of eq 16)
``minimal``  (T, N)     member of a minimal group
``metric``   (T, N)     connectivity metric (eq 11), NaN when isolated
``q_ref``    (T, N, 2)  navigation reference of eq 16 (waypoint), NaN where g_i = 0
``q_vn``     (T, N, 2)  the agent's own virtual-node estimate (eq 14), NaN outside minimal groups
``p_vn``     (T, N, 2)  its velocity part
``stranded`` (T, N)     live agent in a graph component holding no pin
===========  =========  ==========================================================================
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from pinswarm.record.chunks import CHUNKS_DIR, ChunkWriter, has_chunks, read_chunks
from pinswarm.record.files import atomic_write_text, dumps_json
from pinswarm.record.rows import ARRAY_DTYPES, ARRAY_ORDER, MemoryRows, Recorder
from pinswarm.record.store import (
    JSON,
    NPZ,
    RECORD_VERSION,
    RecordError,
    check_pair,
    content_run_id,
    read_npz,
    write_run,
)

__all__ = [
    "ARRAY_DTYPES",
    "ARRAY_ORDER",
    "CHUNKS_DIR",
    "RECORD_VERSION",
    "ChunkWriter",
    "MemoryRows",
    "RecordError",
    "Recorder",
    "atomic_write_text",
    "content_run_id",
    "dumps_json",
    "load_run",
    "write_run",
]


def load_run(run_dir: str | Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The arrays and the document of the record in ``run_dir``.

    A complete record (run.json + run.npz) is checked: run.json must name the run id of run.npz and
    hold its digest, else :class:`RecordError`. Without a consistent complete record, the chunks of an
    unfinished run are read (``doc["partial"]`` is True, ``doc["last_tick"]`` the last flushed tick).
    """
    d = Path(run_dir)
    complete = (d / NPZ).is_file() and (d / JSON).is_file()
    if complete:
        try:
            doc = check_pair(d)
        except RecordError:
            if not has_chunks(d):
                raise
        else:
            return read_npz(d / NPZ), doc
    if has_chunks(d):
        return read_chunks(d)
    missing = [f for f in (NPZ, JSON) if not (d / f).is_file()]
    raise RecordError(f"{d}: no run record (missing {' and '.join(missing)}, no {CHUNKS_DIR}/)")
