"""Durable file writes: a temporary name in the same folder, fsync, rename, fsync the folder.

A reader (or a crash) sees either the old file or the whole new one, never a truncated one; a write that
fails (a full disk, ENOSPC) removes its temporary file and leaves the old file as it was. A process
killed mid-write cannot remove its own: the next write of the same name does
(:func:`remove_stale_tmp`, for temporary files whose writer is no longer running).
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import zipfile
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

ZIP_DATE = (1980, 1, 1, 0, 0, 0)  # fixed zip timestamps: reproducible bytes
TMP_PREFIX = ".tmp-"


def fsync_dir(folder: str | Path) -> None:
    """Make a rename or unlink in ``folder`` durable."""
    fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _running(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process: running
        return True
    return True


def remove_stale_tmp(folder: str | Path, name: str) -> list[Path]:
    """Remove ``folder/.tmp-NAME.PID`` files whose writer (PID) is no longer running: left by a process
    killed between writing and renaming. Those of running processes (a write under way) stay."""
    removed = []
    with contextlib.suppress(OSError):
        for tmp in Path(folder).glob(f"{TMP_PREFIX}{name}.*"):
            pid = tmp.name.rsplit(".", 1)[1]
            if pid.isdigit() and int(pid) != os.getpid() and not _running(int(pid)):
                with contextlib.suppress(OSError):
                    tmp.unlink()
                    removed.append(tmp)
    return removed


def atomic_write(path: str | Path, write: Callable[[BinaryIO], None]) -> Path:
    """Call ``write(fh)`` on a temporary file beside ``path``, fsync it and rename it over ``path``
    (stale temporary files of the same name are removed first)."""
    path = Path(path)
    remove_stale_tmp(path.parent, path.name)
    tmp = path.with_name(f"{TMP_PREFIX}{path.name}.{os.getpid()}")
    try:
        with open(tmp, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    fsync_dir(path.parent)
    return path


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    return atomic_write(path, lambda fh: fh.write(data))


def atomic_write_text(path: str | Path, text: str) -> Path:
    return atomic_write_bytes(path, text.encode())


def npy_header(shape: tuple[int, ...], dtype: np.dtype) -> bytes:
    """The .npy header ``np.lib.format.write_array`` writes for a C-ordered array of ``shape``."""
    buf = io.BytesIO()
    header = {"descr": np.lib.format.dtype_to_descr(np.dtype(dtype)), "fortran_order": False, "shape": shape}
    np.lib.format.write_array_header_1_0(buf, header)
    return buf.getvalue()


def write_npz_stream(
    fh: BinaryIO,
    members: Iterable[tuple[str, tuple[int, ...], np.dtype, Iterable[np.ndarray]]],
    *,
    comment: bytes = b"",
    extra: dict[str, bytes] | None = None,
) -> None:
    """An uncompressed .npz with fixed zip metadata, each array written part by part.

    ``members``: (name, shape, dtype, parts); the parts' bytes, in order, are the array's C-ordered data.
    The bytes equal those of ``np.savez`` of the same arrays up to the zip metadata (fixed here), and
    only one part is in memory at a time. ``extra``: further (non-array) entries, written last.
    """
    with zipfile.ZipFile(fh, "w", compression=zipfile.ZIP_STORED) as zf:
        for name, shape, dtype, parts in members:
            header = npy_header(tuple(int(s) for s in shape), dtype)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=ZIP_DATE)
            info.external_attr = 0o644 << 16
            info.file_size = len(header) + int(np.prod(shape, dtype=np.int64)) * np.dtype(dtype).itemsize
            with zf.open(info, "w") as dest:
                dest.write(header)
                for part in parts:
                    dest.write(np.ascontiguousarray(part, dtype=dtype).tobytes())
        for name, data in (extra or {}).items():
            info = zipfile.ZipInfo(name, date_time=ZIP_DATE)
            info.external_attr = 0o644 << 16
            zf.writestr(info, data)
        zf.comment = comment


def file_digest(path: str | Path) -> str:
    """``sha256:<hex>`` of a file, read in blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return f"sha256:{h.hexdigest()}"


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating | float):
        f = float(obj)
        return f if np.isfinite(f) else None
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def dumps_json(doc: dict[str, Any]) -> str:
    """Sorted, indented JSON with NaN/inf as null (the run.json style)."""
    return json.dumps(_jsonable(doc), sort_keys=True, indent=1, allow_nan=False) + "\n"
