"""The zenoh identity folder names its owner, and a new one sweeps the folders of owners that ended
(issue 31: a ``serve`` killed before its cleanup left every password behind, 0700)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from pinswarm.services import identity_folder
from pinswarm.services.credentials import ZenohCredentials

MAKE_AND_DIE = (
    "import os\n"
    "from pinswarm.services.credentials import ZenohCredentials\n"
    "c = ZenohCredentials(['world', 'router'])\n"
    "c.identity('world')\n"
    "print(c.folder, flush=True)\n"
    "os._exit(0)  # as a killed process would: no cleanup\n"
)


def _env(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "XDG_RUNTIME_DIR"}
    return {**env, "TMPDIR": str(tmp_path)}


def test_the_folder_names_its_owner_and_is_private(tmp_path, monkeypatch):
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.delenv("XDG_RUNTIME_DIR", raising=False)
    monkeypatch.setattr("tempfile.tempdir", None)
    c = ZenohCredentials(["world", "router"])
    try:
        assert c.folder.parent == tmp_path and (c.folder.stat().st_mode & 0o777) == 0o700
        owner = json.loads((c.folder / "owner").read_text())
        assert owner["pid"] == os.getpid()
        assert owner["start"] == identity_folder.start_time(os.getpid())
        assert (c.folder / "owner").stat().st_mode & 0o077 == 0
    finally:
        c.remove()
    assert not c.folder.exists()


def test_a_new_folder_removes_the_folders_of_ended_owners_and_no_other(tmp_path, monkeypatch):
    proc = subprocess.run(
        [sys.executable, "-c", MAKE_AND_DIE], capture_output=True, text=True, env=_env(tmp_path), timeout=60
    )
    assert proc.returncode == 0, proc.stderr
    dead = tmp_path / os.path.basename(proc.stdout.strip())
    assert (dead / "world.json").exists()  # left behind, with a password in it
    unowned = tmp_path / "pinswarm-zenoh-older"  # made by an older pinswarm (no owner file): not ours
    unowned.mkdir(mode=0o700)
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.delenv("XDG_RUNTIME_DIR", raising=False)
    monkeypatch.setattr("tempfile.tempdir", None)
    first = ZenohCredentials(["world", "router"])  # a live owner: this process
    second = ZenohCredentials(["world", "router"])
    try:
        assert not dead.exists()
        assert first.folder.exists() and second.folder.exists() and unowned.exists()
    finally:
        first.remove()
        second.remove()
