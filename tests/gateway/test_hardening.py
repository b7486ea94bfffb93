"""Hostile clients against a real gateway (uvicorn on loopback, its router, real missions): issue 14.

Health tells no address; the router admits no stranger; bodies are cut before authentication; streams,
connections and header waits are bounded; tokens stay out of logs, argv and the services' environment."""

from __future__ import annotations

import contextlib
import json
import re
import resource
import socket
import time
from pathlib import Path

import httpx
import pytest

from .conftest import ADMIN, ALICE, Gateway, start_mission, wait_for


def _rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as fh:
        return next(int(line.split()[1]) for line in fh if line.startswith("VmRSS:")) / 1024


def _router_endpoint(gw: Gateway) -> str:
    text = wait_for(lambda: "(router tcp/" in gw.log_text() and gw.log_text(), 20, "the serve line")
    return re.search(r"\(router (tcp/[0-9.:]+),", text).group(1)


def _raw(port: int, data: bytes, timeout: float = 10.0) -> socket.socket:
    s = socket.create_connection(("127.0.0.1", port), timeout=timeout)
    s.sendall(data)
    return s


def _until_closed(s: socket.socket) -> bytes:
    """Everything the server sends until it hangs up (socket.timeout if it does not)."""
    chunks = []
    while chunk := s.recv(65536):
        chunks.append(chunk)
    return b"".join(chunks)


def _answer(s: socket.socket) -> bytes:
    chunks = []
    with contextlib.suppress(OSError):
        while True:
            chunk = s.recv(65536)
            if not chunk:
                break
            chunks.append(chunk)
    return b"".join(chunks)


@pytest.fixture(scope="module")
def guarded(tmp_path_factory):
    """A gateway with small stream caps, an access log, and its tokens in the environment only."""
    root = tmp_path_factory.mktemp("guarded")
    gw = Gateway(
        root,
        tokens=False,
        env={"PINSWARM_ADMIN_TOKEN": ADMIN, "PINSWARM_OPERATOR_TOKENS": f"alice={ALICE}"},
        extra=("--max-streams", "3", "--max-streams-per-token", "2", "--log-level", "info"),
    )
    try:
        gw.wait_ready()
        yield gw
    finally:
        assert gw.stop() == []


def test_healthz_tells_health_and_no_router_address(guarded):
    endpoint = _router_endpoint(guarded)
    r = httpx.get(f"{guarded.url}/healthz", timeout=5)
    assert r.status_code == 200
    body = r.json()
    assert set(body) == {"status", "gateway", "router_reachable", "missions"}
    assert body["status"] == "ok" and body["router_reachable"] is True
    assert endpoint.rsplit(":", 1)[1] not in r.text and "tcp/" not in r.text


def test_the_gateways_router_refuses_unauthenticated_sessions(guarded):
    import zenoh

    from pinswarm.services.bus import zenoh_config

    endpoint = _router_endpoint(guarded)
    for user, password in ((None, None), ("gateway", "guessed"), ("admin", ADMIN)):
        cfg = zenoh_config("client", connect=[endpoint])
        if user is not None:
            cfg.insert_json5("transport/auth/usrpwd", json.dumps({"user": user, "password": password}))
        with pytest.raises(Exception, match="connect"):
            zenoh.open(cfg)


def test_a_huge_body_without_a_token_is_refused_413_before_it_is_read(guarded):
    before = _rss_mb(guarded.proc.pid)
    # Declared: 300 MB announced, a few bytes sent: 413 at once, nothing waits for the rest.
    s = _raw(
        guarded.port,
        b"POST /api/v1/missions HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: text/plain\r\n"
        b"Content-Length: 300000000\r\n\r\n",
    )
    assert _answer(s).startswith(b"HTTP/1.1 413")
    s.close()
    # Streamed (chunked, no length), 4 MiB in all: refused once past the limit, the rest thrown away.
    chunk = b"%x\r\n%s\r\n" % (1 << 16, b"y" * (1 << 16))
    s = _raw(
        guarded.port,
        b"POST /api/v1/missions HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: text/plain\r\n"
        b"Transfer-Encoding: chunked\r\n\r\n" + chunk * 64 + b"0\r\n\r\n",
    )
    reply = _answer(s)
    s.close()
    assert reply.startswith(b"HTTP/1.1 413") and b"limit" in reply, reply[:200]
    # A client that streams on and on (64 MiB) is cut off: the gateway does not buffer it.
    s = _raw(
        guarded.port,
        b"POST /api/v1/missions HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: text/plain\r\n"
        b"Transfer-Encoding: chunked\r\n\r\n",
    )
    sent = 0
    with contextlib.suppress(OSError):
        for _ in range(1024):
            s.sendall(chunk)
            sent += len(chunk)
    s.close()
    assert sent < 32 << 20  # the connection ended long before 64 MiB went through
    assert _rss_mb(guarded.proc.pid) - before < 40

    # A body under the limit still gets its proper answer: no token -> 401.
    r = httpx.post(f"{guarded.url}/api/v1/missions", content=b"{}", timeout=5)
    assert r.status_code == 401


def test_event_streams_are_capped_per_token_and_in_all(guarded):
    start_mission(guarded, duration=120, pace="realtime", id="streams")
    url = f"{guarded.url}/api/v1/missions/streams/stream"
    with contextlib.ExitStack() as stack:
        client = stack.enter_context(httpx.Client(timeout=10))

        def open_stream(token: str | None = None) -> int:
            headers = {"Authorization": f"Bearer {token}"} if token else {}
            r = stack.enter_context(client.stream("GET", url, headers=headers))
            return r.status_code

        assert open_stream() == 200 and open_stream() == 200
        assert open_stream() == 429  # the anonymous pool holds 2
        assert open_stream(ADMIN) == 200  # 3 in all
        r = client.get(url, headers={"Authorization": f"Bearer {ALICE}"})
        assert r.status_code == 429 and "at most 3 in all" in r.json()["detail"]
    # The closed streams give their slots back (once the server has seen them go).
    deadline = time.monotonic() + 15
    codes = []
    while time.monotonic() < deadline and codes[-1:] != [200]:
        with httpx.stream("GET", url, params={"limit": 1}, timeout=10) as r:
            codes.append(r.status_code)
        time.sleep(0.2)
    assert codes[-1] == 200, codes


def test_tokens_stay_out_of_logs_argv_and_the_services_environment(guarded):
    wait_for(lambda: guarded.client().state("streams"), 60, "the mission of the stream test")
    httpx.get(f"{guarded.url}/api/v1/missions", params={"token": ADMIN}, timeout=5)
    log = wait_for(lambda: "token=<redacted>" in guarded.log_text() and guarded.log_text(), 10, "access line")
    assert ADMIN not in log
    pids = guarded.child_pids()
    router_pid = _router_pid(guarded)
    assert pids and router_pid
    for pid in [*pids, router_pid]:
        with contextlib.suppress(FileNotFoundError, ProcessLookupError):
            with open(f"/proc/{pid}/environ", "rb") as fh:
                env = fh.read()
            with open(f"/proc/{pid}/cmdline", "rb") as fh:
                argv = fh.read()
            assert ADMIN.encode() not in env and ALICE.encode() not in env, pid
            assert b"PINSWARM_ADMIN_TOKEN" not in env and ADMIN.encode() not in argv, pid


def _router_pid(gw: Gateway) -> int | None:
    """The router child of the gateway process (found by its parent pid and its command line)."""
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        with contextlib.suppress(OSError, IndexError):
            ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            if ppid == gw.proc.pid and b"pinswarm.services.router" in (entry / "cmdline").read_bytes():
                return int(entry.name)
    return None


def test_half_open_connections_do_not_starve_health(tmp_path):
    """More connections that never finish their headers than the soft file limit the gateway was started
    with: it raises that limit to the hard one, answers /healthz, and answers each of them 408 and hangs
    up after the header timeout (uvicorn alone would keep them forever)."""
    soft, hard = 200, 4096

    def low_file_limit():
        resource.setrlimit(resource.RLIMIT_NOFILE, (soft, hard))

    gw = Gateway(tmp_path, extra=("--header-timeout", "2"), preexec_fn=low_file_limit)
    held: list[socket.socket] = []
    try:
        gw.wait_ready()
        for _ in range(soft + 100):
            held.append(_raw(gw.port, b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ", timeout=30))
        r = httpx.get(f"{gw.url}/healthz", timeout=20)
        assert r.status_code == 200 and r.json()["status"] == "ok", r.text
        answers = []
        for s in held:
            s.settimeout(20)
            answers.append(_until_closed(s))
        assert all(a.startswith(b"HTTP/1.1 408 ") for a in answers), {a[:40] for a in answers}
        assert httpx.get(f"{gw.url}/healthz", timeout=20).status_code == 200
    finally:
        for s in held:
            s.close()
        assert gw.stop() == []


def test_mission_limits_follow_the_machine():
    from pinswarm.gateway.limits import machine_limits

    small = machine_limits(memory_mb=4096, cores=2)
    assert small.processes_total == 20 and small.processes_per_mission == 20 and small.missions == 4
    big = machine_limits(memory_mb=23_000, cores=2)
    assert big.processes_total * 100 <= 23_000 * 0.5 and big.processes_per_mission == 64
    tiny = machine_limits(memory_mb=512, cores=1)
    assert tiny.processes_total == 4 and tiny.missions == 1
    assert json.dumps(big.__dict__)


def test_the_mission_cli_reads_its_token_from_a_file_or_stdin(guarded, tmp_path, capsys, monkeypatch):
    import io

    from pinswarm.cli.main import main

    token_file = tmp_path / "admin.token"
    token_file.write_text(ADMIN + "\n")
    base = ["mission", "--url", guarded.url]
    # An unknown mission is bad input (exit 2, like every 404), and it is "no such mission", not the 401 of
    # an unknown token: the token was read.
    assert main([*base, "--token-file", str(token_file), "pause", "no-such"]) == 2
    assert "no such mission" in capsys.readouterr().err
    monkeypatch.setattr("sys.stdin", io.StringIO(ADMIN + "\n"))
    assert main([*base, "--token-file", "-", "pause", "no-such"]) == 2
    assert "no such mission" in capsys.readouterr().err
    assert main([*base, "--token-file", str(tmp_path / "missing"), "list"]) == 2
    assert "--token-file" in capsys.readouterr().err
    assert main([*base, "--token", ADMIN, "pause", "no-such"]) == 2
    assert "visible to every user" in capsys.readouterr().err
