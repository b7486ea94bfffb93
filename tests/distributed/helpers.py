"""Run `pinswarm up` / `pinswarm simulate` as real processes on loopback, and compare records."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from pinswarm.record import load_run

COMPARED = ("q", "p", "u", "group", "pin", "minimal", "metric", "q_ref", "q_vn", "p_vn", "stranded")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def cli(*args: str, timeout: float = 900) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "pinswarm.cli.main", *args], capture_output=True, text=True, timeout=timeout
    )


def start_up(*args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "pinswarm.cli.main", "up", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def manifest(out: Path, timeout: float = 60) -> dict:
    path = out / ".pinswarm" / "processes.json"
    deadline = time.monotonic() + timeout
    while not path.exists():
        if time.monotonic() > deadline:
            raise TimeoutError("no processes.json")
        time.sleep(0.1)
    time.sleep(0.1)
    return json.loads(path.read_text())


def wait_world_running(out: Path, timeout: float = 180) -> None:
    """Wait until the world has every service up and starts ticking (it logs ``world: running``)."""
    deadline = time.monotonic() + timeout
    log = out / ".pinswarm" / "world.log"
    while time.monotonic() < deadline:
        if log.exists() and "world: running" in log.read_text(errors="replace"):
            return
        time.sleep(0.1)
    raise TimeoutError("the world never started ticking")


def up_and_kill(out: Path, victim: str, *args: str) -> tuple[int, str, dict]:
    """`pinswarm up paper-navigation` into ``out``; 2 s after the world starts ticking, SIGKILL the process
    named ``victim`` in the manifest. Returns (exit code, stderr, the manifest's pids)."""
    proc = start_up("paper-navigation", "--out", str(out), "--port", str(free_port()), *args)
    pids = {}
    try:
        pids = manifest(out)["pids"]
        wait_world_running(out)
        time.sleep(2.0)
        os.kill(pids[victim], signal.SIGKILL)
        _, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    return proc.returncode, stderr, pids


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is dead for our purposes
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(") ")[1][0] != "Z"
    except FileNotFoundError:
        return False


def kill_leftovers(pids) -> list[int]:
    left = [p for p in pids if pid_alive(p)]
    for p in left:
        os.kill(p, signal.SIGKILL)
    return left


def assert_same_record(dir_a: Path, dir_b: Path, names=COMPARED) -> None:
    a, _ = load_run(dir_a)
    b, _ = load_run(dir_b)
    for name in names:
        assert a[name].shape == b[name].shape, name
        assert np.array_equal(a[name], b[name], equal_nan=True), name


@contextlib.contextmanager
def launched(scenario, out: Path, run_id: str, **kw):
    """A run launched in this process as `pinswarm up` launches it, with credentials the test holds
    (every principal of the run, and the gateway's, which may publish control)."""
    from pinswarm.services.common import shard_ids
    from pinswarm.services.credentials import ZenohCredentials, run_principals
    from pinswarm.services.launcher import Launcher

    n_shards = len(shard_ids(scenario.n_agents, kw.get("agents_per_process", 1)))
    creds = ZenohCredentials(run_principals(scenario.operators, n_shards, gateway=True), run=run_id)
    launcher = Launcher(scenario, out, run_id=run_id, credentials=creds, **kw)
    try:
        launcher.start_routers()
        launcher.start_services()
        launcher.write_manifest()
        yield launcher
    finally:
        launcher.shutdown()
        launcher.merge_exit_reports()
        creds.remove()


def session_as(endpoint: str, user: str | None = None, password: str | None = None):
    """A zenoh client session on ``endpoint``, with user/password credentials when given."""
    import zenoh

    from pinswarm.services.bus import zenoh_config

    cfg = zenoh_config("client", connect=[endpoint])
    if user is not None:
        cfg.insert_json5("transport/auth/usrpwd", json.dumps({"user": user, "password": password}))
    return zenoh.open(cfg)
