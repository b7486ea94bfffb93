"""up's services fork from one warm interpreter (pinswarm.services.zygote) and still look and end like
processes of their own: real PIDs, their own command line, none left after the run."""

from __future__ import annotations

import os
from pathlib import Path

from .helpers import free_port, manifest, start_up, wait_world_running


def test_forked_services_name_themselves_and_end_with_the_run(tmp_path):
    out = tmp_path / "up"
    proc = start_up("paper-navigation", "--out", str(out), "--port", str(free_port()), "--duration", "20")
    try:
        pids = manifest(out)["pids"]
        wait_world_running(out)
        # one title string (setproctitle), as ps shows it
        titles = {
            name: Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").split()
            for name, pid in pids.items()
        }
    finally:
        proc.terminate()
        proc.communicate(timeout=120)
    for name, argv in titles.items():
        module = "router" if name.startswith("router") else name.split("-")[0]
        assert f"pinswarm.services.{module}".encode() in argv, (name, argv[:4])
        assert b"--run" in argv or module == "router"
    assert proc.returncode == 143  # SIGTERM: the record so far is kept
    for pid in pids.values():  # every service ended with the run, by PID
        assert not os.path.exists(f"/proc/{pid}") or _zombie(pid) is not False


def _zombie(pid: int) -> bool | None:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(") ")[1].split()[0] == "Z"
    except OSError:
        return None
