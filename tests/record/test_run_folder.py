"""``--out`` is claimed before the run: files, read-only folders, existing records, concurrent runs."""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess

import pytest

from pinswarm.record import load_run
from pinswarm.record.outdir import LOCK_NAME, OutFolderError, claim_out

from .helpers import cli, start, wait_for_chunks
from .mounts import tmpfs

SHORT = ("--duration", "2", "--quiet")


def children_cpu() -> float:
    """User + system CPU seconds of this process's ended children."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def test_existing_file_is_refused_before_the_run(tmp_path):
    target = tmp_path / "file"
    target.write_text("x")
    started = children_cpu()
    proc = cli("simulate", "paper-navigation", "--out", str(target), "--quiet")
    assert proc.returncode == 2, proc.stderr
    assert "--out" in proc.stderr and "existing file" in proc.stderr and "Traceback" not in proc.stderr
    # Refused up front, not after a 4000-tick run: the command's CPU time (its work, which a loaded
    # machine does not inflate the way it stretches wall time).
    assert children_cpu() - started < 60
    assert target.read_text() == "x"


@pytest.mark.parametrize("command", ["simulate", "up"])
def test_read_only_folder_is_refused(tmp_path, command):
    with tmpfs(tmp_path / "ro", size="1m", read_only=True) as ro:
        proc = cli(command, "paper-navigation", "--out", str(ro / "run"))
        assert proc.returncode == 2, proc.stderr
        assert "--out" in proc.stderr and "Traceback" not in proc.stderr
        proc = cli(command, "paper-navigation", "--out", str(ro))
        assert proc.returncode == 2 and "not writable" in proc.stderr, proc.stderr


def test_existing_record_needs_force(tmp_path):
    out = tmp_path / "run"
    assert cli("simulate", "paper-navigation", "--out", str(out), "--seed", "1", *SHORT).returncode == 0
    before = (out / "run.npz").read_bytes()
    proc = cli("simulate", "paper-navigation", "--out", str(out), "--seed", "2", *SHORT)
    assert proc.returncode == 2 and "--out" in proc.stderr and "--force" in proc.stderr, proc.stderr
    assert (out / "run.npz").read_bytes() == before
    proc = cli("simulate", "paper-navigation", "--out", str(out), "--seed", "2", "--force", *SHORT)
    assert proc.returncode == 0, proc.stderr
    _, doc = load_run(out)
    assert doc["scenario"]["seed"] == 2


def test_two_runs_cannot_write_one_folder(tmp_path):
    """A second run into a folder a running one is writing to is refused (exit 2, naming the pid), even
    with --force; after the first ends, its record is whole."""
    out = tmp_path / "run"
    first = start("simulate", "paper-navigation", "--out", str(out), "--quiet")
    try:
        wait_for_chunks(out, 1, first)
        # Hold the first run still (it keeps its lock) so that it cannot end before the others try, however
        # fast the machine is.
        os.kill(first.pid, signal.SIGSTOP)
        try:
            second = cli("simulate", "paper-navigation", "--out", str(out), "--force", *SHORT)
            assert second.returncode == 2, second.stderr
            assert f"pid {first.pid}" in second.stderr and "--out" in second.stderr
            up = cli("up", "paper-navigation", "--out", str(out), "--force", "--duration", "1")
            assert up.returncode == 2 and "another run" in up.stderr, up.stderr
        finally:
            os.kill(first.pid, signal.SIGCONT)
        assert first.wait(timeout=600) == 0, first.stderr.read()
    finally:
        if first.poll() is None:
            first.kill()
            first.wait()
    arrays, doc = load_run(out)
    assert len(arrays["tick"]) == doc["summary"]["ticks"] == 4000 and "partial" not in doc


def test_lock_of_a_killed_run_is_taken_over(tmp_path):
    """kill -9 leaves the lock file (naming a dead pid); the kernel released the lock, so the next run
    takes the folder (with --force: the dead run's chunks are a record)."""
    out = tmp_path / "run"
    proc = start("simulate", "paper-navigation", "--out", str(out), "--quiet")
    wait_for_chunks(out, 1, proc)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert (out / LOCK_NAME).read_text().strip() == str(proc.pid)
    refused = cli("simulate", "paper-navigation", "--out", str(out), *SHORT)
    assert refused.returncode == 2 and "chunks/" in refused.stderr, refused.stderr
    again = cli("simulate", "paper-navigation", "--out", str(out), "--force", *SHORT)
    assert again.returncode == 0, again.stderr
    assert not (out / "chunks").exists()
    assert json.loads((out / "run.json").read_text())["summary"]["ticks"] == 100


def test_claim_in_process(tmp_path):
    with claim_out(tmp_path / "a") as claim:
        assert (claim.folder / LOCK_NAME).read_text().strip() == str(os.getpid())
        with pytest.raises(OutFolderError, match=f"pid {os.getpid()}"):
            claim_out(tmp_path / "a", force=True)
    claim_out(tmp_path / "a").release()  # released: free again


def test_child_holding_the_lock_blocks_until_it_exits(tmp_path):
    code = (
        "import sys, time; from pinswarm.record.outdir import claim_out; "
        f"c = claim_out({str(tmp_path)!r}); print('held', flush=True); time.sleep(60)"
    )
    import sys

    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "held"
        with pytest.raises(OutFolderError, match=f"pid {child.pid}"):
            claim_out(tmp_path)
    finally:
        child.kill()
        child.wait()
    claim_out(tmp_path).release()
