"""How ``pinswarm serve`` runs uvicorn: header and idle timeouts, caps on connections, no token in logs.

* :class:`HeaderTimeoutH11`: uvicorn's h11 protocol with a deadline on every request's headers, from the
  connection (or the first byte of a next request on a kept-alive one) to the end of its headers; a
  client that never finishes them is disconnected, so half-open connections cannot pile up until the
  file limit is reached (uvicorn alone waits for them forever). Idle kept-alive connections end after
  ``timeout_keep_alive``.
* :func:`uvicorn_options`: those, with h11's header size cap and uvicorn's ``limit_concurrency`` (503
  past it).
* :class:`RedactTokens`: a logging filter that replaces ``token=...`` in access log lines.
* :func:`raise_file_limit`: the soft file-descriptor limit raised to the hard one.
"""

from __future__ import annotations

import asyncio
import logging
import re
import resource

import h11
from uvicorn.protocols.http.h11_impl import H11Protocol

HEADER_TIMEOUT_S = 10.0
KEEP_ALIVE_S = 5
MAX_HEADER_BYTES = 16 * 1024
MAX_CONNECTIONS = 1000
_TOKEN_RE = re.compile(r"(?i)((?:^|[?&;])(?:access_)?token=)[^&;#\s]*")


class HeaderTimeoutH11(H11Protocol):
    """h11 protocol that closes a connection whose request headers are not complete in time."""

    header_timeout = HEADER_TIMEOUT_S
    _header_timer: asyncio.TimerHandle | None = None

    def connection_made(self, transport) -> None:
        super().connection_made(transport)
        self._arm()

    def data_received(self, data: bytes) -> None:
        super().data_received(data)
        if self.conn.their_state is h11.IDLE:  # a request has begun (or not) but its headers are not in
            if self._header_timer is None:
                self._arm()
        else:
            self._disarm()

    def connection_lost(self, exc) -> None:
        self._disarm()
        super().connection_lost(exc)

    def _arm(self) -> None:
        self._disarm()
        self._header_timer = self.loop.call_later(self.header_timeout, self._headers_late)

    def _disarm(self) -> None:
        if self._header_timer is not None:
            self._header_timer.cancel()
            self._header_timer = None

    def _headers_late(self) -> None:
        self._header_timer = None
        if self.conn.their_state is h11.IDLE and not self.transport.is_closing():
            self.transport.close()


def header_timeout_protocol(seconds: float) -> type[HeaderTimeoutH11]:
    return type("HeaderTimeoutH11", (HeaderTimeoutH11,), {"header_timeout": float(seconds)})


def uvicorn_options(header_timeout: float = HEADER_TIMEOUT_S, max_connections: int = MAX_CONNECTIONS) -> dict:
    """Keyword arguments of ``uvicorn.run`` that bound what a client can hold open."""
    return {
        "http": header_timeout_protocol(header_timeout),
        "timeout_keep_alive": KEEP_ALIVE_S,
        "h11_max_incomplete_event_size": MAX_HEADER_BYTES,
        "limit_concurrency": max_connections,
    }


def redact(text: str) -> str:
    return _TOKEN_RE.sub(r"\1<redacted>", text)


class RedactTokens(logging.Filter):
    """Drop the value of any ``token=`` query parameter from a log record (uvicorn's access log)."""

    def filter(self, record: logging.LogRecord) -> bool:
        if isinstance(record.args, tuple):
            record.args = tuple(redact(a) if isinstance(a, str) else a for a in record.args)
        if isinstance(record.msg, str):
            record.msg = redact(record.msg)
        return True


def install_redaction() -> None:
    for name in ("uvicorn.access", "uvicorn.error"):
        logger = logging.getLogger(name)
        if not any(isinstance(f, RedactTokens) for f in logger.filters):
            logger.addFilter(RedactTokens())


def raise_file_limit(cap: int = 65536) -> int:
    """Raise the soft RLIMIT_NOFILE to the hard limit (at most ``cap``); returns the soft limit in force."""
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    target = min(cap, hard) if hard != resource.RLIM_INFINITY else cap
    if target > soft:
        try:
            resource.setrlimit(resource.RLIMIT_NOFILE, (target, hard))
            soft = target
        except (ValueError, OSError):
            pass
    return soft
