"""The private folder that holds a run's zenoh identity files: made with its owner's name, swept when stale.

:func:`make_folder` creates ``pinswarm-zenoh-XXXX`` (mode 0700) in ``$XDG_RUNTIME_DIR`` or the temp folder
and writes an ``owner`` file into it: the creating process's PID and its start time (field 22 of
``/proc/PID/stat``, so that a reused PID is not mistaken for the owner). The owner removes the folder when
its run or gateway ends; a process killed before that (SIGKILL, a power cut) cannot, so every new folder
first sweeps the old ones (:func:`remove_stale`): a folder of this user whose owner is no longer running
is removed. A folder without an ``owner`` file (made by an older pinswarm, or still being made) is left
alone, whoever made it.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from pathlib import Path

PREFIX = "pinswarm-zenoh-"
OWNER = "owner"


def base_folder() -> str | None:
    """``$XDG_RUNTIME_DIR`` when it is a writable folder, else None (the temp folder)."""
    base = os.environ.get("XDG_RUNTIME_DIR")
    return base if base and os.path.isdir(base) and os.access(base, os.W_OK) else None


def start_time(pid: int) -> int | None:
    """When process ``pid`` started (clock ticks since boot), or None if there is no such process."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            fields = fh.read().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None
    if fields[0] == "Z":  # a zombie has ended; only its parent has not reaped it yet
        return None
    return int(fields[19])


def _owner_alive(folder: Path) -> bool:
    try:
        owner = json.loads((folder / OWNER).read_text())
        pid, started = int(owner["pid"]), int(owner["start"])
    except FileNotFoundError:
        return True  # not ours to judge (see the module docstring)
    except (OSError, ValueError, KeyError, TypeError):
        return False  # an owner file we wrote cannot be unreadable unless the folder was left half-made
    return start_time(pid) == started


def remove_stale(base: str | None = None) -> list[Path]:
    """Remove this user's identity folders in ``base`` (default: :func:`base_folder` or the temp folder)
    whose owner process has ended; returns the folders removed."""
    root = Path(base or tempfile.gettempdir())
    removed = []
    uid = os.getuid()
    with contextlib.suppress(OSError):
        for folder in root.glob(f"{PREFIX}*"):
            with contextlib.suppress(OSError):
                if folder.is_symlink() or not folder.is_dir() or folder.stat().st_uid != uid:
                    continue
                if not _owner_alive(folder):
                    shutil.rmtree(folder, ignore_errors=True)
                    removed.append(folder)
    return removed


def make_folder() -> Path:
    """A new 0700 identity folder owned by this process (after sweeping stale ones)."""
    base = base_folder()
    remove_stale(base)
    folder = Path(tempfile.mkdtemp(prefix=PREFIX, dir=base))  # mode 0700
    body = json.dumps({"pid": os.getpid(), "start": start_time(os.getpid())})
    fd = os.open(folder / OWNER, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w") as fh:
        fh.write(body)
    return folder
