"""``pinswarm view``, the ``simulate --rerun`` hooks, and the loopback-only servers."""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rerun as rr
from timeline_rrd_reader import read_rrd

from pinswarm.cli.errors import UsageError
from pinswarm.cli.main import main
from pinswarm.cli.view_cmd import choose_mode
from pinswarm.engine import Engine
from pinswarm.record import write_run
from pinswarm.scenario import load_scenario
from pinswarm.timeline import entities as ent
from pinswarm.timeline import sinks


@pytest.fixture
def short_run(tmp_path):
    sc = load_scenario("paper-navigation", overrides={"world.duration": 1.0})
    result = Engine(sc).run()
    out = tmp_path / "run"
    write_run(out, result.arrays, result.document())
    return out, result


def test_view_convert_writes_the_rrd_once(short_run, capsys):
    run_dir, result = short_run
    assert main(["view", str(run_dir), "--convert"]) == 0
    rrd = run_dir / ent.RRD_NAME
    assert rrd.exists() and "wrote" in capsys.readouterr().out
    rec = read_rrd(rrd)
    assert len(rec.entities[ent.metric_path(0)].series("Scalars:scalars")[0]) == len(result.arrays["tick"])
    mtime = rrd.stat().st_mtime_ns
    assert main(["view", str(run_dir), "--convert"]) == 0  # up to date: not rewritten
    assert rrd.stat().st_mtime_ns == mtime and "wrote" not in capsys.readouterr().out
    assert main(["view", str(run_dir), "--convert", "--force", "--arrows"]) == 0
    assert ent.VELOCITY in read_rrd(rrd).entities
    assert main(["view", str(rrd), "--convert"]) == 0  # a .rrd file is accepted as is
    assert not list(run_dir.glob(".*tmp*"))  # no temporary file left


def test_view_bad_input_exits_2(tmp_path, capsys):
    assert main(["view", str(tmp_path / "nothing"), "--convert"]) == 2
    (tmp_path / "half").mkdir()
    (tmp_path / "half" / "run.json").write_text("{}")
    assert main(["view", str(tmp_path / "half"), "--convert"]) == 2
    assert "run.npz" in capsys.readouterr().err


def test_view_mode_follows_the_display():
    ns = argparse.Namespace(convert=False, serve=None, spawn=False)
    assert choose_mode(ns, display=True) == "spawn"
    assert choose_mode(ns, display=False) == "serve"
    assert choose_mode(argparse.Namespace(convert=False, serve=9000, spawn=False), display=True) == "serve"
    with pytest.raises(UsageError):
        choose_mode(argparse.Namespace(convert=False, serve=None, spawn=True), display=False)


def test_simulate_hooks_write_the_rrd(short_run, capsys):
    run_dir, result = short_run
    parser = argparse.ArgumentParser()
    sinks.add_rerun_arguments(parser)
    assert sinks.write_rerun_for_run(run_dir, result.arrays, result.document(), parser.parse_args([])) is None
    assert not (run_dir / ent.RRD_NAME).exists()
    args = parser.parse_args(["--rerun"])
    path = sinks.write_rerun_for_run(run_dir, result.arrays, result.document(), args)
    assert path == run_dir / ent.RRD_NAME and path.exists()
    assert "pinswarm view" in capsys.readouterr().out
    assert parser.parse_args(["--rerun-serve", "9100"]).rerun_serve == 9100
    with pytest.raises(SystemExit):
        parser.parse_args(["--rerun-serve", "0"])


def _listening_addresses(port: int) -> set[str]:
    """Local addresses listening on ``port`` (Linux /proc/net/tcp{,6})."""
    found = set()
    for name in ("tcp", "tcp6"):
        table = Path("/proc/net") / name
        if not table.exists():
            continue
        for line in table.read_text().splitlines()[1:]:
            parts = line.split()
            local, state = parts[1], parts[3]
            addr, p = local.rsplit(":", 1)
            if state == "0A" and int(p, 16) == port:  # 0A = LISTEN
                found.add(addr)
    return found


def _connectable(port: int) -> bool:
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=0.5):
            return True
    except OSError:
        return False


needs_proc = pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="needs Linux /proc/net/tcp")


@needs_proc
def test_serve_binds_loopback_only_and_stops(short_run):
    run_dir, _ = short_run
    rrd = sinks.convert_run(run_dir)
    served = sinks.serve_rrd(rrd)  # free ports, gRPC + web viewer
    try:
        grpc_port = int(served.grpc_url.rsplit(":", 1)[1].split("/")[0])
        web_port = int(served.web_url.split(":")[2].split("/")[0])
        assert served.grpc_url == f"rerun+http://127.0.0.1:{grpc_port}/proxy"
        assert served.web_url.startswith(f"http://127.0.0.1:{web_port}/?url=")
        for port in (grpc_port, web_port):
            assert _listening_addresses(port) == {"0100007F"}  # 127.0.0.1, nothing else
    finally:
        served.stop()
    assert all(p.poll() is not None for p in served.processes)
    assert not _connectable(grpc_port) and not _connectable(web_port)


def test_serve_refuses_a_busy_port(short_run):
    run_dir, _ = short_run
    rrd = sinks.convert_run(run_dir)
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with pytest.raises(RuntimeError, match="in use"):
            sinks.serve_rrd(rrd, grpc_port=port, web=False)
        assert main(["view", str(run_dir), "--serve", str(port)]) == 1


def test_write_rrd_leaves_nothing_on_error(short_run, tmp_path):
    _, result = short_run
    out = tmp_path / "out"
    with pytest.raises(ValueError, match="tick_latency"):
        sinks.write_rrd(out / "x.rrd", result.arrays, result.document(), tick_latency=[0.1, 0.2])
    assert list(out.iterdir()) == []


@needs_proc
def test_live_grpc_sink_binds_loopback(short_run, tmp_path):
    _, result = short_run
    from pinswarm.timeline.logger import TickLogger, new_recording, scenario_from_doc

    sc = scenario_from_doc(result.document())
    rec = new_recording(sc)
    port = sinks.free_port()
    served = sinks.attach_sinks(rec, sc, rrd_path=tmp_path / "live.rrd", serve_port=port)
    try:
        logger = TickLogger(rec, sc)
        row = {k: v[0] for k, v in result.arrays.items()}
        logger.log_tick(row, [e for e in result.events if e["tick"] <= 1])
        rec.flush()
        assert _listening_addresses(port) == {"0100007F"}
        assert served is not None and served.grpc_url == sinks.grpc_url(port)
    finally:
        rec.disconnect()
        if served is not None:
            served.stop()
    assert ent.AGENTS in read_rrd(tmp_path / "live.rrd").entities


def test_rerun_executable_is_found():
    exe = sinks.rerun_executable()
    assert os.access(exe, os.X_OK) or shutil.which(exe)


def test_has_display_reads_the_environment(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    if os.sys.platform.startswith("linux"):
        assert not sinks.has_display()
        monkeypatch.setenv("DISPLAY", ":0")
        assert sinks.has_display()


def test_recording_stream_is_deterministic_by_default():
    from pinswarm.timeline.logger import new_recording

    sc = load_scenario("paper-navigation", overrides={"world.duration": 0.1})
    rec = new_recording(sc)
    assert isinstance(rec, rr.RecordingStream)
    assert rec.get_recording_id() == new_recording(sc).get_recording_id()
    other = load_scenario("paper-navigation", overrides={"world.duration": 0.1, "seed": 2})
    assert new_recording(other).get_recording_id() != rec.get_recording_id()
    assert new_recording(sc, wiring="inprocess").get_recording_id() == rec.get_recording_id()
    assert new_recording(sc, wiring="services").get_recording_id() == rec.get_recording_id() + "-services"


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        out += [int(c) for c in (task / "children").read_text().split()]
    return out


def _listening_pids(port: int) -> set[int]:
    """PIDs holding a socket that listens on ``port`` (Linux /proc)."""
    inodes = set()
    for name in ("tcp", "tcp6"):
        table = Path("/proc/net") / name
        for line in table.read_text().splitlines()[1:] if table.exists() else []:
            parts = line.split()
            if parts[3] == "0A" and int(parts[1].rsplit(":", 1)[1], 16) == port:
                inodes.add(f"socket:[{parts[9]}]")
    pids = set()
    for fd_dir in Path("/proc").glob("[0-9]*/fd"):
        try:
            if any(os.readlink(fd) in inodes for fd in fd_dir.iterdir()):
                pids.add(int(fd_dir.parent.name))
        except OSError:
            continue
    return pids


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return False
    return stat.rsplit(") ", 1)[1][0] != "Z"


@needs_proc
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGKILL])
def test_a_signalled_view_ends_its_rerun_server(short_run, signum):
    """`pinswarm view --serve` ended by PID (SIGTERM, even SIGKILL) leaves no rerun child listening."""
    run_dir, _ = short_run
    port = sinks.free_port()
    while _connectable(port + 1):
        port = sinks.free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "pinswarm.cli.main", "view", str(run_dir), "--serve", str(port)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    children: list[int] = []
    try:
        deadline = time.monotonic() + 90
        lines = []
        while time.monotonic() < deadline and proc.poll() is None:
            line = proc.stdout.readline()
            lines.append(line)
            if "Ctrl-C to stop" in line:
                break
        assert proc.poll() is None, "".join(lines)
        children = _children(proc.pid)
        assert children and _connectable(port) and _connectable(port + 1)
        # gRPC: the rerun child; the web viewer's page: pinswarm itself, in front of rerun's (web_viewer.py)
        assert _listening_pids(port) & set(children) and _listening_pids(port + 1) & {proc.pid}
        proc.send_signal(signum)
        proc.wait(timeout=20)
        if signum == signal.SIGTERM:
            assert proc.returncode == 0
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and any(_alive(c) for c in children):
            time.sleep(0.1)
        assert not any(_alive(c) for c in children)
        # Nothing of ours listens there any more (another test on this machine may have taken the port).
        assert not (_listening_pids(port) | _listening_pids(port + 1)) & {proc.pid, *children}
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        for c in children:
            if _alive(c):
                os.kill(c, signal.SIGKILL)
        proc.stdout.close()
