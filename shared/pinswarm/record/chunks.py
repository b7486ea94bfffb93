"""Streaming a run record to disk as the run goes: ``OUT/chunks/`` of appendable npz segments.

``OUT/chunks/manifest.json`` (written first) holds the run id and the record's header (scenario,
wiring); ``OUT/chunks/000000.npz``, ``000001.npz``, ... each hold the rows of consecutive ticks (the
arrays of ``run.npz``) and, as ``events.json``, the events appended since the previous chunk. Every chunk
is written atomically (temporary name, fsync, rename, folder fsync), so after a kill -9 the chunks on
disk are a record up to the last flushed tick, which :func:`read_chunks` reads (flagged partial).

A chunk is flushed when its rows reach ``chunk_bytes`` or ``flush_seconds`` have passed since the last
one, so the writer holds at most one chunk of rows in memory. :meth:`ChunkWriter.finish` consolidates
the chunks into ``run.npz`` + ``run.json`` (one array at a time, streamed) and removes the folder.
"""

from __future__ import annotations

import io
import json
import shutil
import time
import zipfile
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from pinswarm.record.files import atomic_write, atomic_write_text, dumps_json, fsync_dir, write_npz_stream
from pinswarm.record.rows import stack_rows
from pinswarm.record.store import RecordError, commit_record, ordered_names

CHUNKS_DIR = "chunks"
MANIFEST = "manifest.json"
CHUNK_BYTES = 4 << 20
FLUSH_SECONDS = 1.0


def chunk_name(index: int) -> str:
    return f"{index:06d}.npz"


def _event_dict(e) -> dict:
    return e.to_dict() if hasattr(e, "to_dict") else dict(e)


class ChunkWriter:
    """A :class:`~pinswarm.record.rows.Recorder` sink that streams rows to ``OUT/chunks/``.

    ``events()``: the run's event list so far (appended to only); each chunk takes the new ones.
    ``on_chunk(arrays)``: called with each flushed chunk's arrays (running summaries).
    """

    def __init__(
        self,
        out: str | Path,
        run_id: str,
        header: dict[str, Any],
        *,
        events: Callable[[], list] = list,
        on_chunk: Callable[[dict[str, np.ndarray]], None] | None = None,
        chunk_bytes: int = CHUNK_BYTES,
        flush_seconds: float = FLUSH_SECONDS,
    ):
        self.out = Path(out)
        self.dir = self.out / CHUNKS_DIR
        self.run_id = run_id
        self.events = events
        self.on_chunk = on_chunk
        self.chunk_bytes = int(chunk_bytes)
        self.flush_seconds = float(flush_seconds)
        self.buffer: dict[str, list] = defaultdict(list)
        self.buffered_rows = 0
        self.buffered_bytes = 0
        self.row_bytes: int | None = None
        self.last: dict[str, np.ndarray] | None = None
        self.index = 0
        self.rows = 0
        self.layout: dict[str, tuple] = {}  # name -> (row shape, dtype)
        self.events_written = 0
        self.last_flush = time.monotonic()
        if self.dir.exists():  # the chunks of an earlier unfinished run (the caller was allowed to replace)
            shutil.rmtree(self.dir)
        self.dir.mkdir(parents=True)
        fsync_dir(self.out)
        atomic_write_text(self.dir / MANIFEST, dumps_json({"run_id": run_id, "header": header}))

    # ------------------------------------------------------------------ streaming
    def append(self, row: dict[str, np.ndarray]) -> None:
        for name, value in row.items():
            self.buffer[name].append(value)
        self.last = row
        self.buffered_rows += 1
        if self.row_bytes is None:  # every row of a run has the same size
            self.row_bytes = sum(np.asarray(v).nbytes for v in row.values())
        self.buffered_bytes += self.row_bytes
        if (
            self.buffered_bytes >= self.chunk_bytes
            or time.monotonic() - self.last_flush >= self.flush_seconds
        ):
            self.flush()

    def flush(self) -> None:
        """Write the buffered rows (and the events since the last chunk) as the next chunk."""
        self.last_flush = time.monotonic()
        events = self.events()
        new_events = [_event_dict(e) for e in events[self.events_written :]]
        if not self.buffered_rows and not new_events:
            return
        arrays = stack_rows(self.buffer)
        ticks = arrays.get("tick", np.zeros(0, dtype=np.int64))
        meta = {
            "run_id": self.run_id,
            "index": self.index,
            "rows": self.buffered_rows,
            "first_tick": int(ticks[0]) if len(ticks) else None,
            "last_tick": int(ticks[-1]) if len(ticks) else None,
        }
        members = [(n, arrays[n].shape, arrays[n].dtype, [arrays[n]]) for n in ordered_names(arrays)]
        extra = {
            "chunk.json": json.dumps(meta).encode(),
            "events.json": dumps_json({"events": new_events}).encode(),
        }
        atomic_write(self.dir / chunk_name(self.index), lambda fh: write_npz_stream(fh, members, extra=extra))
        for name, a in arrays.items():
            self.layout.setdefault(name, (a.shape[1:], a.dtype))
        self.index += 1
        self.rows += self.buffered_rows
        self.events_written = len(events)
        self.buffer = defaultdict(list)
        self.buffered_rows = self.buffered_bytes = 0
        if self.on_chunk is not None and len(ticks):
            self.on_chunk(arrays)

    # ------------------------------------------------------------------ the end of the run
    def finish(self, doc: dict[str, Any]) -> Path:
        """Flush, consolidate the chunks into ``run.npz`` + ``run.json`` (``doc``), remove the chunks."""
        self.flush()
        members = [
            (name, (self.rows, *shape), dtype, self._parts(name))
            for name, (shape, dtype) in ((n, self.layout[n]) for n in ordered_names(self.layout))
        ]
        commit_record(self.out, members, doc, self.run_id)
        shutil.rmtree(self.dir)
        fsync_dir(self.out)
        return self.out

    def _parts(self, name: str):
        for i in range(self.index):
            with zipfile.ZipFile(self.dir / chunk_name(i)) as zf:
                if f"{name}.npy" in zf.namelist():
                    with zf.open(f"{name}.npy") as fh:
                        yield np.lib.format.read_array(fh, allow_pickle=False)


def has_chunks(run_dir: str | Path) -> bool:
    return (Path(run_dir) / CHUNKS_DIR / MANIFEST).is_file()


def read_chunks(run_dir: str | Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The record of an unfinished run (killed, or still going) from its chunks: the arrays up to the
    last flushed tick and a run.json-like document flagged ``partial`` with ``last_tick``."""
    d = Path(run_dir) / CHUNKS_DIR
    try:
        manifest = json.loads((d / MANIFEST).read_text())
    except (OSError, ValueError) as exc:
        raise RecordError(f"{d / MANIFEST}: unreadable ({exc})") from exc
    run_id = manifest.get("run_id")
    parts: dict[str, list] = defaultdict(list)
    events: list[dict] = []
    index = 0
    while (d / chunk_name(index)).is_file():
        with zipfile.ZipFile(d / chunk_name(index)) as zf:
            meta = json.loads(zf.read("chunk.json"))
            if meta.get("run_id") != run_id:
                raise RecordError(f"{d / chunk_name(index)}: of run {meta.get('run_id')!r}, not {run_id!r}")
            for entry in zf.namelist():
                if entry.endswith(".npy"):
                    parts[entry[:-4]].append(np.lib.format.read_array(io.BytesIO(zf.read(entry))))
            events.extend(json.loads(zf.read("events.json"))["events"])
        index += 1
    arrays = {name: np.concatenate(p) for name, p in parts.items()}
    ticks = arrays.get("tick")
    last_tick = int(ticks[-1]) if ticks is not None and len(ticks) else None
    if last_tick is not None:
        events = [e for e in events if e["tick"] <= last_tick]
    doc = {
        **manifest.get("header", {}),
        "run_id": run_id,
        "events": sorted(events, key=lambda e: e["tick"]),
        "summary": {},
        "partial": True,
        "last_tick": last_tick,
        "chunks": index,
    }
    return arrays, doc
