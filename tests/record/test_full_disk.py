"""A full disk (a real, small tmpfs) fails the run cleanly and leaves the previous record whole."""

from __future__ import annotations

import os

from pinswarm.record import load_run

from .helpers import cli
from .mounts import tmpfs

RUN = ("simulate", "paper-navigation", "--duration", "20", "--quiet")


def _fill(folder, leave: int) -> None:
    st = os.statvfs(folder)
    free = st.f_bavail * st.f_frsize
    with open(folder / "filler", "wb") as fh:
        fh.write(b"\0" * max(0, free - leave))


def test_full_disk_keeps_the_previous_record(tmp_path):
    with tmpfs(tmp_path / "disk", size="8m") as disk:
        out = disk / "run"
        assert cli(*RUN, "--out", str(out)).returncode == 0
        before = {f: (out / f).read_bytes() for f in ("run.npz", "run.json")}
        _fill(disk, leave=300_000)
        proc = cli(*RUN, "--seed", "2", "--force", "--out", str(out))
        assert proc.returncode == 1, proc.stderr
        assert "cannot write the record" in proc.stderr and "No space left" in proc.stderr
        assert "Traceback" not in proc.stderr
        assert {f: (out / f).read_bytes() for f in before} == before
        assert not [p.name for p in out.iterdir() if p.name.startswith(".tmp-")]
        arrays, doc = load_run(out)  # the earlier record, digest-checked
        assert doc["scenario"]["seed"] == 1 and len(arrays["tick"]) == 1000
        # Space again: the forced run replaces the record (and its leftover chunks).
        (disk / "filler").unlink()
        assert cli(*RUN, "--seed", "2", "--force", "--out", str(out)).returncode == 0
        _, doc = load_run(out)
        assert doc["scenario"]["seed"] == 2 and not (out / "chunks").exists()
