"""Bounded resources of the gateway: request bodies, event streams, missions and their processes.

* :class:`BodyLimit` (ASGI middleware, outermost but for the server): a request whose ``Content-Length``
  exceeds the limit is answered 413 before a byte of its body is read, and a streamed (chunked) body is
  counted as it arrives and refused with 413 as soon as it passes the limit (the rest is read and thrown
  away for at most a second and 8 MiB, so that the answer is not lost in a reset), so nothing past the
  limit is ever buffered, whatever its content type, before authentication and parsing.
* :class:`StreamSlots`: Server-Sent Event streams held at once, in all and per token (streams opened
  without a valid token share one "anonymous" budget); one more is 429.
* :func:`machine_limits`: the default live missions and service processes from this machine's memory
  (``/proc/meminfo``) and cores (``os.cpu_count``) instead of fixed numbers.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import threading
import weakref
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass

from starlette.exceptions import HTTPException

MAX_BODY_BYTES = 1024 * 1024  # the largest legitimate body (an inline scenario) is a few kB
PROCESS_MB = 100  # resident memory of one service process after a long run (measured ~50-90 MB)
MEMORY_SHARE = 0.5  # of the memory available at start, the share missions may take
SSE_PER_CORE = 32
SSE_PER_TOKEN = 16
DRAIN_S = 1.0
DRAIN_BYTES = 8 * 1024 * 1024


class _TooLarge(HTTPException):
    """Raised from ``receive`` past the limit: an HTTPException, so that FastAPI's body parsing passes it
    on (it turns other errors into 400) and the app answers it as 413."""

    def __init__(self, detail: str):
        super().__init__(413, detail, headers={"Connection": "close"})


def _reject(status: int, detail: str):
    body = json.dumps({"detail": detail}).encode()
    headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]
    headers.append((b"connection", b"close"))
    return [
        {"type": "http.response.start", "status": status, "headers": headers},
        {"type": "http.response.body", "body": body},
    ]


async def _drain(receive, seconds: float = DRAIN_S, max_bytes: int = DRAIN_BYTES) -> None:
    """Read and discard the rest of a body past the limit, for at most ``seconds`` and ``max_bytes``,
    before the 413: closing with unread input is a TCP reset, which can destroy the answer before the
    client reads it. A client that keeps sending past that bound gets the reset."""
    loop = asyncio.get_running_loop()
    deadline = loop.time() + seconds
    read = 0
    with contextlib.suppress(TimeoutError, asyncio.TimeoutError):
        while read <= max_bytes:
            left = deadline - loop.time()
            if left <= 0:
                return
            message = await asyncio.wait_for(receive(), left)
            if message["type"] != "http.request" or not message.get("more_body", False):
                return
            read += len(message.get("body", b""))


class BodyLimit:
    """Pure ASGI middleware: 413 for a body over ``max_bytes`` (declared or streamed)."""

    def __init__(self, app, max_bytes: int = MAX_BODY_BYTES):
        self.app = app
        self.max_bytes = int(max_bytes)

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        detail = f"body: larger than this gateway's limit of {self.max_bytes} bytes"
        for name, value in scope.get("headers", ()):
            if name == b"content-length":
                try:
                    declared = int(value)
                except ValueError:
                    declared = -1
                if declared < 0 or declared > self.max_bytes:
                    return await self._answer(send, 413 if declared >= 0 else 400, detail)
        seen = 0
        started = over = False  # the answer has begun; the body passed the limit

        async def counted_receive():
            nonlocal seen, over
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.max_bytes:
                    over = True
                    if message.get("more_body", False):
                        await _drain(receive)
                    raise _TooLarge(detail)
            return message

        async def tracked_send(message):
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, counted_receive, tracked_send)
        except _TooLarge:  # read past the limit outside FastAPI's body parsing
            if not started and over:
                await self._answer(send, 413, detail)

    @staticmethod
    async def _answer(send, status: int, detail: str) -> None:
        if status == 400:
            detail = "content-length: not a non-negative integer"
        for message in _reject(status, detail):
            await send(message)


class StreamSlots:
    """Counts open event streams; ``acquire`` gives False past the total or the per-key cap."""

    def __init__(self, total: int, per_key: int):
        self.total = int(total)
        self.per_key = int(per_key)
        self._open: dict[str, int] = {}
        self._lock = threading.Lock()

    def acquire(self, key: str) -> bool:
        with self._lock:
            if sum(self._open.values()) >= self.total or self._open.get(key, 0) >= self.per_key:
                return False
            self._open[key] = self._open.get(key, 0) + 1
            return True

    def release(self, key: str) -> None:
        with self._lock:
            left = self._open.get(key, 0) - 1
            if left > 0:
                self._open[key] = left
            else:
                self._open.pop(key, None)

    def refusal(self) -> str:
        return f"streams: {self.count()} open; at most {self.total} in all and {self.per_key} per token"

    def count(self, key: str | None = None) -> int:
        with self._lock:
            return sum(self._open.values()) if key is None else self._open.get(key, 0)


def stream_key(headers, query, tokens) -> str:
    """Whose stream a request opens: its token's name (bearer header or ``token`` query), else the
    anonymous pool (an unknown token counts as none)."""
    auth = headers.get("authorization", "")
    token = auth[7:].strip() if auth[:7].lower() == "bearer " else query.get("token")
    who = tokens.identify(token) if token else None
    return f"token:{who.name}" if who is not None else "anonymous"


def held_stream(body: AsyncIterator, release: Callable[[], None]) -> AsyncIterator:
    """``body`` that calls ``release`` once when it ends, fails, is closed, or is dropped unstarted."""
    done = threading.Event()

    def once() -> None:
        if not done.is_set():
            done.set()
            release()

    async def wrapped():
        try:
            async for chunk in body:
                yield chunk
        finally:
            once()

    gen = wrapped()
    weakref.finalize(gen, once)  # a response that never started iterating still frees its slot
    return gen


@dataclass(frozen=True)
class MachineLimits:
    processes_total: int  # service processes of all live missions together
    processes_per_mission: int
    missions: int
    streams_total: int
    streams_per_token: int


def available_memory_mb(meminfo: str = "/proc/meminfo") -> float | None:
    """MemAvailable (else MemTotal) in MB, or None where /proc/meminfo is not readable."""
    try:
        with open(meminfo) as fh:
            fields = dict(line.split(":", 1) for line in fh if ":" in line)
    except OSError:
        return None
    for name in ("MemAvailable", "MemTotal"):
        if name in fields:
            return int(fields[name].split()[0]) / 1024
    return None


def machine_limits(memory_mb: float | None = None, cores: int | None = None) -> MachineLimits:
    """Defaults that fit the machine: processes within ``MEMORY_SHARE`` of the available memory at
    ``PROCESS_MB`` each, two missions per core, ``SSE_PER_CORE`` streams per core."""
    memory_mb = available_memory_mb() if memory_mb is None else memory_mb
    cores = max(1, (os.cpu_count() or 1) if cores is None else cores)
    total = 64 if memory_mb is None else max(4, int(memory_mb * MEMORY_SHARE / PROCESS_MB))
    return MachineLimits(
        processes_total=total,
        processes_per_mission=min(64, total),
        missions=max(1, min(2 * cores, total // 4)),
        streams_total=SSE_PER_CORE * cores,
        streams_per_token=SSE_PER_TOKEN,
    )
