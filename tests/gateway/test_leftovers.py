"""Issue 31's leftovers of ``pinswarm serve``, each on a real gateway on loopback.

* SIGTERM and SIGINT end ``serve`` with its router, and its zenoh identity folder (every password) goes
  too; a gateway killed with SIGKILL leaves it, and the next start removes it.
* ``--data-dir`` naming a file (or nothing) is bad input: exit 2, no traceback.
* A mission stopped through the API is recorded with ``interrupted.by = "stop request"``.
* ``OPTIONS`` is answered with ``Allow`` (every method of the path), and so is a 405.
"""

from __future__ import annotations

import json
import signal
from pathlib import Path

import httpx
import pytest

from pinswarm.cli.main import main

from .conftest import Gateway, pid_alive, start_mission, wait_for


def _identity_folders(tmp: Path) -> list[Path]:
    return sorted(tmp.glob("pinswarm-zenoh-*"))


def _gateway(root: Path) -> tuple[Gateway, Path]:
    """A gateway whose temp folder is its own (``TMPDIR``), so that only its identity folder is there."""
    tmp = root / "tmp"
    tmp.mkdir(parents=True)
    gw = Gateway(root, env={"TMPDIR": str(tmp), "XDG_RUNTIME_DIR": ""})
    gw.wait_ready()
    return gw, tmp


def _router_pids(gw: Gateway) -> list[int]:
    from .test_hardening import _router_pid

    pid = _router_pid(gw)
    return [pid] if pid else []


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    gw, _ = _gateway(tmp_path_factory.mktemp("leftovers"))
    try:
        yield gw
    finally:
        assert gw.stop() == []


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_ends_serve_with_its_router_and_its_identity_folder(signum, tmp_path):
    gw, tmp = _gateway(tmp_path)
    try:
        folders = _identity_folders(tmp)
        assert len(folders) == 1 and (folders[0] / "gateway.json").exists()
        routers = _router_pids(gw)
        assert routers
        gw.proc.send_signal(signum)
        assert gw.proc.wait(timeout=30) == 128 + signum
        assert _identity_folders(tmp) == []
        assert not any(pid_alive(p) for p in routers)
        assert f"stopped by {signal.Signals(signum).name}" in gw.log_text()
    finally:
        assert gw.stop() == []


def test_the_next_start_removes_the_folder_a_killed_gateway_left(tmp_path):
    gw, tmp = _gateway(tmp_path / "first")
    try:
        left = _identity_folders(tmp)
        gw.proc.send_signal(signal.SIGKILL)
        gw.proc.wait(timeout=10)
        assert _identity_folders(tmp) == left and len(left) == 1  # SIGKILL: nothing could clean up
    finally:
        gw.stop()
    (tmp_path / "second").mkdir()
    again = Gateway(tmp_path / "second", env={"TMPDIR": str(tmp), "XDG_RUNTIME_DIR": ""})
    try:
        again.wait_ready()
        now = _identity_folders(tmp)
        assert len(now) == 1 and now != left
    finally:
        again.stop()


@pytest.mark.parametrize("kind", ["file", "empty"])
def test_a_data_dir_that_is_a_file_or_empty_exits_2(kind, tmp_path, capsys):
    target = tmp_path / "not-a-folder"
    target.write_text("x")
    value = str(target) if kind == "file" else ""
    assert main(["serve", "--port", "1", "--data-dir", value]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pinswarm: error: --data-dir") and "Traceback" not in err, err
    assert target.read_text() == "x"


def test_a_stopped_mission_is_recorded_as_stopped_by_request(served):
    m = start_mission(served, scenario="paper-pin-selection", agents_per_process=9, duration=60, id="halt")
    with served.client() as c:
        c.stop_mission(m.id)
        wait_for(lambda: c.mission(m.id).status == "stopped", 20, "the mission to stop")
        record = Path(c.mission(m.id).record)
    doc = wait_for(lambda: json.loads((record / "run.json").read_text()), 10, "run.json")
    assert doc["interrupted"]["by"] == "stop request", doc.get("interrupted")
    assert doc["runtime"]["stopped_by"] == "stop request"
    assert 0 < doc["interrupted"]["completed_ticks"] < 3000


@pytest.mark.parametrize(
    "path, allowed",
    [
        ("/healthz", "GET, OPTIONS"),
        ("/api/v1/missions", "GET, OPTIONS, POST"),
        ("/api/v1/missions/halt", "DELETE, GET, OPTIONS"),
        ("/static/app.js", "GET, HEAD, OPTIONS"),
    ],
)
def test_options_and_405_name_every_allowed_method(served, path, allowed):
    r = httpx.options(served.url + path, timeout=10)
    assert r.status_code == 204 and r.headers["allow"] == allowed, (r.status_code, r.headers, r.text)
    assert "access-control-allow-origin" not in r.headers  # no CORS grant: a preflight still fails
    r = httpx.put(served.url + path, timeout=10)
    assert r.status_code == 405 and r.headers["allow"] == allowed and "allowed: " in r.json()["detail"]


def test_options_on_an_unknown_path_is_404(served):
    r = httpx.options(served.url + "/no/such/path", timeout=10)
    assert r.status_code == 404 and "allow" not in r.headers
