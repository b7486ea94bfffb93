"""Claiming a run folder before a run starts: checked, refused when it holds a record, locked.

:func:`claim_out` runs before any simulation work, so a bad ``--out`` costs nothing:

* a path naming an existing file, or a folder that cannot be created or written (read-only), is refused;
* a folder that already holds a record (run.json, run.npz, or the chunks of an unfinished run) is
  refused unless ``force``;
* two runs cannot write to one folder at once: the claim holds an exclusive ``fcntl.flock`` on
  ``OUT/.pinswarm.lock`` (which names the holder's PID) until released. The kernel drops the lock when its
  holder dies, so a lock left by a killed run is stale by construction: the next run takes it over.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
from pathlib import Path

from pinswarm.record.chunks import has_chunks
from pinswarm.record.store import JSON, NPZ

LOCK_NAME = ".pinswarm.lock"


class OutFolderError(ValueError):
    """A run folder that cannot be used (the message names the option)."""


class OutClaim:
    """An exclusive claim on a run folder (a held flock); ``release()`` or use as a context manager."""

    def __init__(self, folder: Path, fd: int):
        self.folder = folder
        self._fd: int | None = fd

    def release(self) -> None:
        if self._fd is not None:
            with contextlib.suppress(OSError):
                fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()


def _holder(lock: Path) -> str:
    with contextlib.suppress(OSError, ValueError):
        pid = int(lock.read_text().strip() or "0")
        if pid:
            return f"pid {pid}"
    return "another process"


def claim_out(folder: str | Path, *, force: bool = False, option: str = "--out") -> OutClaim:
    """Check and lock ``folder`` for a new record (see the module docstring); raises OutFolderError."""
    d = Path(folder)
    if d.exists() and not d.is_dir():
        raise OutFolderError(f"{option} {d}: is an existing file, not a folder")
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutFolderError(f"{option} {d}: cannot create the folder ({exc.strerror})") from exc
    lock = d / LOCK_NAME
    try:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise OutFolderError(f"{option} {d}: the folder is not writable ({exc.strerror})") from exc
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as exc:
        os.close(fd)
        if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
            raise OutFolderError(
                f"{option} {d}: another run ({_holder(lock)}) is writing to this folder"
            ) from None
        raise OutFolderError(f"{option} {d}: cannot lock the folder ({exc.strerror})") from exc
    claim = OutClaim(d, fd)
    try:
        existing = [f for f in (JSON, NPZ) if (d / f).exists()] + (["chunks/"] if has_chunks(d) else [])
        if existing and not force:
            raise OutFolderError(
                f"{option} {d}: already holds a record ({', '.join(existing)}); pass --force to replace it"
            )
        try:  # proves the folder writable (os.access says yes to root on a read-only mount)
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            os.fsync(fd)
        except OSError as exc:
            raise OutFolderError(f"{option} {d}: the folder is not writable ({exc.strerror})") from exc
    except BaseException:
        claim.release()
        raise
    return claim
