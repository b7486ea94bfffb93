"""A complete run record on disk: ``run.npz`` + ``run.json``, written atomically, checked on load.

``run.npz`` carries the run id in its zip comment; ``run.json`` carries the same run id and the
SHA-256 of ``run.npz`` (``npz_digest``). Both are written under temporary names and fsynced first, then
renamed (``run.npz`` first), so a crash leaves the earlier record, or a pair :func:`load_run` refuses
(and reads the unfinished run's chunks instead when they are still there). A crash between the renames
leaves ``.tmp-run.json.PID``; the next record written to the folder removes it.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import zipfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from pinswarm.record.files import (
    TMP_PREFIX,
    dumps_json,
    file_digest,
    fsync_dir,
    remove_stale_tmp,
    write_npz_stream,
)
from pinswarm.record.rows import ARRAY_ORDER

RECORD_VERSION = 2
NPZ, JSON = "run.npz", "run.json"
COMMENT_PREFIX = b"pinswarm-run-id:"


class RecordError(ValueError):
    """A run folder that holds no readable record, or a run.json that does not describe its run.npz."""


def ordered_names(names: Iterable[str]) -> list[str]:
    names = set(names)
    return [n for n in ARRAY_ORDER if n in names] + sorted(names - set(ARRAY_ORDER))


def content_run_id(scenario: dict, prefix: str = "sim") -> str:
    """A run id derived from the resolved scenario: the same scenario gives the same record, byte for
    byte, so an in-process run's id is reproducible too."""
    digest = hashlib.sha256(dumps_json(scenario).encode()).hexdigest()[:12]
    return f"{prefix}-{digest}"


def commit_record(out: Path, members, doc: dict[str, Any], run_id: str) -> Path:
    """Write ``out/run.npz`` from ``members`` (see ``write_npz_stream``) and ``out/run.json`` from
    ``doc`` atomically, tied by ``run_id`` and the npz digest; returns ``out``."""
    out = Path(out)
    for name in (NPZ, JSON):  # left by a writer killed before or between the renames
        remove_stale_tmp(out, name)
    pid = os.getpid()
    tmp_npz, tmp_json = out / f"{TMP_PREFIX}{NPZ}.{pid}", out / f"{TMP_PREFIX}{JSON}.{pid}"
    try:
        with open(tmp_npz, "wb") as fh:
            write_npz_stream(fh, members, comment=COMMENT_PREFIX + run_id.encode())
            fh.flush()
            os.fsync(fh.fileno())
        full = {"record_version": RECORD_VERSION, **doc, "run_id": run_id, "npz_digest": file_digest(tmp_npz)}
        with open(tmp_json, "wb") as fh:
            fh.write(dumps_json(full).encode())
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp_npz, out / NPZ)
        os.replace(tmp_json, out / JSON)
    except BaseException:
        for tmp in (tmp_npz, tmp_json):
            with contextlib.suppress(OSError):
                tmp.unlink()
        raise
    fsync_dir(out)
    return out


def write_run(
    out_dir: str | Path, arrays: dict[str, np.ndarray], doc: dict[str, Any], run_id: str | None = None
) -> Path:
    """Write ``OUT/run.npz`` and ``OUT/run.json`` from arrays in memory; returns the folder."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if run_id is None:
        run_id = content_run_id(doc.get("scenario", {}))
    members = [
        (name, arrays[name].shape, arrays[name].dtype, [arrays[name]]) for name in ordered_names(arrays)
    ]
    return commit_record(out, members, doc, run_id)


def npz_run_id(path: Path) -> str | None:
    with zipfile.ZipFile(path) as zf:
        comment = zf.comment
    return comment[len(COMMENT_PREFIX) :].decode() if comment.startswith(COMMENT_PREFIX) else None


def check_pair(d: Path) -> dict[str, Any]:
    """run.json of ``d``, after checking that it describes the run.npz beside it (RecordError if not)."""
    try:
        doc = json.loads((d / JSON).read_text())
    except (OSError, ValueError) as exc:
        raise RecordError(f"{d / JSON}: unreadable ({exc})") from exc
    if doc.get("record_version", 1) < 2:
        return doc  # written before run ids and digests: nothing to check against
    npz_id = npz_run_id(d / NPZ)
    if npz_id != doc.get("run_id"):
        raise RecordError(
            f"{d}: run.json is of run {doc.get('run_id')!r} but run.npz is of run {npz_id!r}: "
            "the two files come from different runs"
        )
    digest = file_digest(d / NPZ)
    if digest != doc.get("npz_digest"):
        raise RecordError(
            f"{d}: run.npz does not match the digest in run.json ({digest} != {doc.get('npz_digest')}): "
            "the arrays are not the ones this run.json was written with"
        )
    return doc


def read_npz(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}
