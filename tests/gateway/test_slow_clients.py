"""Slow clients against a real gateway on loopback (issue 31, item 1).

* 1 100 slow connections, each reopened as soon as the server closes it, held for 30 s
  (``slow_attack.py``, its own process): ``/healthz`` answers 200 within 1 s in >= 95 % of probes,
  and the log holds at most 100 refusal lines (it held 49 720 before).
* 200 trickled bodies (and trickled headers) are answered 408 and closed by the deadline; a body that
  arrives slowly but in time is served.
* The pieces without a server: the health verdict on a connection's first bytes, the book of
  connections, the refusal log's rate, uvicorn's repeated warnings held to one per interval.

Every socket is a raw one on 127.0.0.1 held by one thread; every process is ended by PID.
"""

from __future__ import annotations

import json
import logging
import re
import resource
import selectors
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pinswarm.gateway.http_server import RepeatFilter
from pinswarm.gateway.slow_clients import ConnectionBook, RefusalLog, health_verdict

from .conftest import Gateway

ATTACK = Path(__file__).with_name("slow_attack.py")
CONNECTIONS = 1100
HOLD_S = 30.0
PROBE_EVERY_S = 0.5
PROBE_BOUND_S = 1.0
REFUSAL_LINES = 100


def _need_files(n: int) -> None:
    """Raise this process's soft file limit to ``n`` (skip if the hard limit does not allow it)."""
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if soft >= n:
        return
    if hard != resource.RLIM_INFINITY and hard < n:
        pytest.skip(f"RLIMIT_NOFILE hard limit {hard} < {n}")
    resource.setrlimit(resource.RLIMIT_NOFILE, (n, hard))


def probe_health(port: int, timeout: float = PROBE_BOUND_S) -> tuple[int | str, float]:
    """One ``GET /healthz`` on a new connection: (status or error name, seconds taken)."""
    started = time.perf_counter()
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=timeout) as s:
            s.sendall(b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n")
            data = b""
            while len(data) < 12 and (chunk := s.recv(4096)):
                data += chunk
        status: int | str = int(data.split()[1]) if len(data) >= 12 else "no answer"
    except OSError as exc:
        status = type(exc).__name__
    return status, time.perf_counter() - started


def _refusal_lines(text: str) -> list[str]:
    words = ("refused", "timed out", "Exceeded concurrency", "503", "408")
    return [line for line in text.splitlines() if any(w in line for w in words)]


@pytest.mark.slow
def test_1100_slow_connections_for_30_s_leave_health_answering(tmp_path):
    """The issue's attack from the gateway's own address, with the default limits."""
    _need_files(CONNECTIONS + 512)
    gw = Gateway(tmp_path)
    attack = None
    try:
        gw.wait_ready()
        log_before = gw.log_text()
        stats_path = tmp_path / "attack.json"
        attack = subprocess.Popen(
            [sys.executable, str(ATTACK), str(gw.port), str(CONNECTIONS), str(HOLD_S), str(stats_path)],
            stderr=subprocess.PIPE,
        )
        time.sleep(1.0)  # every connection is open
        probes = []
        deadline = time.monotonic() + HOLD_S - 2.0
        while time.monotonic() < deadline:
            probes.append(probe_health(gw.port))
            time.sleep(PROBE_EVERY_S)
        _, err = attack.communicate(timeout=HOLD_S + 30)
        assert attack.returncode == 0, err
        stats = json.loads(stats_path.read_text())
        new_log = gw.log_text()[len(log_before) :]
        assert probe_health(gw.port, timeout=5)[0] == 200
    finally:
        if attack is not None and attack.poll() is None:
            attack.kill()
            attack.wait(timeout=10)
        assert gw.stop() == []
    good = [t for status, t in probes if status == 200 and t <= PROBE_BOUND_S]
    times = sorted(t for _, t in probes)
    median = times[len(times) // 2]
    figures = (
        f"{len(good)}/{len(probes)} probes 200 within {PROBE_BOUND_S} s; median {median:.3f} s, "
        f"max {times[-1]:.3f} s; attack {stats}"
    )
    print(figures)
    assert len(probes) >= 40, figures
    assert len(good) >= 0.95 * len(probes), figures
    # The attack was the issue's: 1 100 held at once, reopened as closed, refused past the caps.
    assert stats["max_open"] == CONNECTIONS and stats["opened"] > 2 * CONNECTIONS, figures
    assert stats["answered_503"] > 0 and stats["answered_408"] > 0, figures
    lines = _refusal_lines(new_log)
    print(f"{len(lines)} refusal lines in the log: {lines}")
    assert len(lines) <= REFUSAL_LINES, (len(lines), lines[:5])
    assert any("refused" in line for line in lines), new_log[-2000:]


def _open_all(port: int, n: int, head: bytes, opened: dict) -> list[socket.socket]:
    socks = []
    for _ in range(n):
        s = socket.create_connection(("127.0.0.1", port), timeout=10)
        opened[s] = time.monotonic()
        s.sendall(head)
        s.setblocking(False)
        socks.append(s)
    return socks


def _trickle_until_closed(socks: list[socket.socket], byte: bytes, seconds: float) -> dict:
    """Send ``byte`` on each socket every 0.5 s until the server closes it (or ``seconds`` pass);
    returns {socket: (when it was closed (monotonic), what the server sent)} for those it closed."""
    sel = selectors.DefaultSelector()
    started = time.monotonic()
    got = {s: b"" for s in socks}
    closed = {}
    for s in socks:
        sel.register(s, selectors.EVENT_READ)
    next_send = started
    while len(closed) < len(socks) and time.monotonic() - started < seconds:
        now = time.monotonic()
        if now >= next_send:
            next_send = now + 0.5
            for s in socks:
                if s not in closed:
                    try:
                        s.send(byte)
                    except OSError:
                        pass
        for key, _ in sel.select(timeout=0.05):
            s = key.fileobj
            try:
                chunk = s.recv(4096)
            except BlockingIOError:
                continue
            except OSError:
                chunk = b""
            if chunk:
                got[s] += chunk
                continue
            closed[s] = (time.monotonic(), got[s])
            sel.unregister(s)
    sel.close()
    return closed


def test_trickled_bodies_and_headers_get_408_by_the_deadline(tmp_path):
    request_timeout, header_timeout = 4.0, 2.0
    _need_files(1024)
    gw = Gateway(
        tmp_path,
        extra=(
            "--request-timeout",
            str(request_timeout),
            "--header-timeout",
            str(header_timeout),
            "--max-connections-per-client",
            "512",
        ),
    )
    socks: list[socket.socket] = []
    try:
        gw.wait_ready()
        body_head = (
            b"POST /api/v1/scenarios/parse HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
            b"Content-Length: 100000\r\n\r\n{"
        )
        opened: dict = {}
        bodies = _open_all(gw.port, 200, body_head, opened)
        slow_head = b"POST /api/v1/missions HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: "
        headers = _open_all(gw.port, 50, slow_head, opened)
        socks = bodies + headers
        # A body that comes slowly but in time is served (here: refused 401 for want of a token).
        ontime = socket.create_connection(("127.0.0.1", gw.port), timeout=10)
        socks.append(ontime)
        ontime.sendall(body_head.replace(b"100000", b"10") + b'"a": ')
        time.sleep(request_timeout / 2)
        ontime.sendall(b"1}\n    ")
        answer = ontime.recv(4096)
        assert answer.startswith(b"HTTP/1.1 401"), answer[:200]
        closed = _trickle_until_closed(bodies + headers, b" ", request_timeout + 10)
        assert health_ok(gw.port)
    finally:
        for s in socks:
            s.close()
        assert gw.stop() == []
    slack = 2.0  # the server's timer, and this loop's own pace on a loaded machine
    for group, limit in ((bodies, request_timeout), (headers, header_timeout)):
        assert all(s in closed for s in group), f"{sum(s not in closed for s in group)} still open"
        times = sorted(closed[s][0] - opened[s] for s in group)  # from its connection to its close
        assert times[-1] <= limit + slack, times[-5:]
        assert times[0] >= limit - 0.5, times[:5]  # not before the deadline: they were sending
        answers = {closed[s][1][:30] for s in group}
        assert all(a.startswith(b"HTTP/1.1 408 ") for a in answers), answers
    assert b"not complete within 4 s" in closed[bodies[0]][1]


def test_past_the_cap_only_health_is_served_and_the_rest_refused_after_the_hold(tmp_path):
    from pinswarm.gateway.slow_clients import OVER_CAP_HOLD_S

    gw = Gateway(tmp_path, extra=("--max-connections-per-client", "2"))
    held: list[socket.socket] = []
    try:
        gw.wait_ready()
        for _ in range(2):  # the client's whole share, idle
            held.append(socket.create_connection(("127.0.0.1", gw.port), timeout=10))
        time.sleep(0.3)
        status, took = probe_health(gw.port)
        assert status == 200 and took < PROBE_BOUND_S, (status, took)  # ahead of the cap
        other = socket.create_connection(("127.0.0.1", gw.port), timeout=OVER_CAP_HOLD_S + 10)
        held.append(other)
        started = time.monotonic()
        other.sendall(b"GET /api/v1/missions HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
        answer = b""
        while chunk := other.recv(4096):
            answer += chunk
        waited = time.monotonic() - started
        assert answer.startswith(b"HTTP/1.1 503 ") and b"retry-after: 1" in answer.lower(), answer[:300]
        assert b"at most 2 per client" in answer
        assert OVER_CAP_HOLD_S - 0.5 <= waited <= OVER_CAP_HOLD_S + 3, waited
        for s in held[:2]:
            s.close()
        time.sleep(0.5)
        r = socket.create_connection(("127.0.0.1", gw.port), timeout=10)  # a share is free again
        held.append(r)
        r.sendall(b"GET /api/v1/missions HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n")
        assert r.recv(12) == b"HTTP/1.1 200"
    finally:
        for s in held:
            s.close()
        assert gw.stop() == []


def health_ok(port: int) -> bool:
    return probe_health(port, timeout=5)[0] == 200


# ----------------------------------------------------------------------------- pieces
def test_the_health_verdict_reads_only_the_first_bytes():
    assert health_verdict(b"GET /healthz HTTP/1.1\r\n") is True
    assert health_verdict(b"HEAD /healthz?x=1 HTTP/1.1") is True
    assert health_verdict(b"GET /hea") is None  # not yet known
    assert health_verdict(b"") is None
    assert health_verdict(b"GET /healthzX HTTP/1.1") is False
    assert health_verdict(b"POST /healthz HTTP/1.1") is False
    assert health_verdict(b"GET /api/v1/missions HTTP/1.1") is False


def test_the_book_caps_per_client_and_in_all():
    book = ConnectionBook(total=3, per_client=2, ceiling=5)
    assert book.admit("a") and book.admit("a") and not book.admit("a")  # per client
    assert book.admit("b") and not book.admit("c")  # in all
    assert book.admitted == 3 and book.over == 2 and not book.full
    book.release("a", True)
    book.release("a", False)
    assert book.admit("c") and book.by_client == {"a": 1, "b": 1, "c": 1}
    assert not book.admit("d") and not book.admit("d") and book.full  # 3 + 3 > 5


def test_the_refusal_log_writes_one_line_per_interval():
    records = []

    class Keep(logging.Handler):
        def emit(self, record):
            records.append(record.getMessage())

    logger = logging.getLogger("test.refusals")
    logger.addHandler(Keep())
    log = RefusalLog(logger, interval=10.0)
    for i in range(50_000):  # 50 000 refusals over 25 s
        log.note("refused (503)", "127.0.0.1", i * 0.0005)
    assert len(records) == 3, records  # at 0, 10 and 20 s
    assert "1 refused (503)" in records[0] and "127.0.0.1 x" in records[1]
    log.flush(30.0)
    assert len(records) == 4
    assert sum(int(re.search(r"out: (\d+) refused", r).group(1)) for r in records) == 50_000  # none lost


def test_uvicorns_repeated_warnings_pass_once_per_interval():
    f = RepeatFilter(interval=10.0)

    def record(msg: str, level: int = logging.WARNING) -> logging.LogRecord:
        return logging.LogRecord("uvicorn.error", level, __file__, 1, msg, None, None)

    passed = [f.filter(record("Invalid HTTP request received.")) for _ in range(1000)]
    assert passed[0] and sum(passed) == 1
    assert f.filter(record("another message"))
    assert f.filter(record("debug lines are not held", logging.INFO)) and f.filter(
        record("debug lines are not held", logging.INFO)
    )
    f._seen["Invalid HTTP request received."][0] = 0.0  # the interval is over
    again = record("Invalid HTTP request received.")
    assert f.filter(again) and "and 999 more like it" in again.msg
