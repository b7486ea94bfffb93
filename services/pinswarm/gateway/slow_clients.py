"""Slow and greedy HTTP clients: a deadline on every request, caps on connections, health served first.

uvicorn's own guards were not enough (issue 31): its header timer stopped once the headers were in, so a
body trickled a byte at a time was never timed out, and its ``limit_concurrency`` answered 503 to
*every* request, ``/healthz`` included, once slow connections filled it (55 of 56 probes over 60 s), and
logged one line per refusal (49 720 lines). :class:`GuardedH11` is uvicorn's h11 protocol with:

* **A deadline on the whole request.** From its first byte (or the connection, for the first request) a
  request's headers must be in within ``header_timeout`` and the whole request, body included, within
  ``request_timeout``. A request still arriving then is answered ``408 Request Timeout`` and its
  connection closed (a connection that sent nothing is just closed). A request that has arrived is not
  timed: an answer may take as long as it takes (an event stream runs for hours).
* **A cap on connections per client address** (``per_client``) **and in all** (``total``). A connection
  past either may still ask ``GET /healthz`` (or ``HEAD``), which is served ahead of the caps, once, if
  its request is in within ``over_cap_hold`` seconds; anything else is answered ``503`` with
  ``Retry-After`` and closed *at the end* of that hold, its bytes read and dropped meanwhile. Refusing
  at once invited the client to reconnect at once: a client that reopens every connection as soon as
  it closes made a thousand connections a second, and the health probe waited behind them in the
  accept queue for a second. Held, it makes ``over-cap connections / over_cap_hold`` a second. So a
  client that holds its share cannot take the health check down with it, even from the same address.
  Past ``ceiling`` open connections (the file descriptors the process may use), a new one is closed at
  once.
* **Refusals logged at a bounded rate** (:class:`RefusalLog`): one summary line per ``interval`` seconds
  at most, whatever the number refused.

The server runs one event loop thread, so the book needs no lock.
"""

from __future__ import annotations

import json
import logging
from collections import Counter
from dataclasses import dataclass, field

import h11
from uvicorn.protocols.http.h11_impl import H11Protocol

HEADER_TIMEOUT_S = 10.0
REQUEST_TIMEOUT_S = 20.0
MAX_CONNECTIONS = 1024
MAX_PER_CLIENT = 64
OVER_CAP_HOLD_S = 5.0  # a connection past the caps: its time to ask for /healthz, and when it is refused
LOG_INTERVAL_S = 10.0
HEALTH_LINES = (b"GET /healthz ", b"GET /healthz?", b"HEAD /healthz ", b"HEAD /healthz?")
_ARRIVED = (h11.DONE, h11.MUST_CLOSE, h11.CLOSED, h11.ERROR)


def health_verdict(start: bytes) -> bool | None:
    """Whether the first bytes of a connection are a health request: True, False, or None (too few yet)."""
    for line in HEALTH_LINES:
        n = min(len(start), len(line))
        if start[:n] == line[:n]:
            return True if len(start) >= len(line) else None
    return False


def _answer(status: int, reason: str, detail: str, extra: str = "") -> bytes:
    body = json.dumps({"detail": detail}).encode()
    head = (
        f"HTTP/1.1 {status} {reason}\r\ncontent-type: application/json\r\ncontent-length: {len(body)}\r\n"
        f"connection: close\r\n{extra}\r\n"
    )
    return head.encode() + body


class RefusalLog:
    """Counts refusals and timeouts and logs one summary line per ``interval`` seconds at most."""

    def __init__(self, logger: logging.Logger, interval: float = LOG_INTERVAL_S):
        self.logger = logger
        self.interval = interval
        self.counts: Counter = Counter()
        self.clients: Counter = Counter()
        self._next: float | None = None

    def note(self, kind: str, client: str, now: float) -> None:
        self.counts[kind] += 1
        self.clients[client] += 1
        if self._next is None:
            self._next = now  # the first one is logged at once, the rest summed up per interval
        if now >= self._next:
            self.flush(now)

    def flush(self, now: float) -> None:
        if not self.counts:
            return
        kinds = ", ".join(f"{n} {kind}" for kind, n in sorted(self.counts.items()))
        top = ", ".join(f"{c} x{n}" for c, n in self.clients.most_common(3))
        self.logger.warning(
            "pinswarm gateway: refused or timed out: %s (clients: %s)", kinds, top, extra={"summary": True}
        )
        self.counts.clear()
        self.clients.clear()
        self._next = now + self.interval


@dataclass
class ConnectionBook:
    """Open connections per client address and in all (those within the caps; ``over``: the others)."""

    total: int = MAX_CONNECTIONS
    per_client: int = MAX_PER_CLIENT
    ceiling: int = 60_000
    by_client: Counter = field(default_factory=Counter)
    admitted: int = 0
    over: int = 0

    def admit(self, client: str) -> bool:
        if self.admitted >= self.total or self.by_client[client] >= self.per_client:
            self.over += 1
            return False
        self.admitted += 1
        self.by_client[client] += 1
        return True

    def release(self, client: str, admitted: bool) -> None:
        if not admitted:
            self.over -= 1
            return
        self.admitted -= 1
        self.by_client[client] -= 1
        if self.by_client[client] <= 0:
            del self.by_client[client]

    @property
    def full(self) -> bool:
        return self.admitted + self.over > self.ceiling


@dataclass
class Guard:
    """The settings and shared state of one server's connections."""

    header_timeout: float = HEADER_TIMEOUT_S
    request_timeout: float = REQUEST_TIMEOUT_S
    over_cap_hold: float = OVER_CAP_HOLD_S
    book: ConnectionBook = field(default_factory=ConnectionBook)
    log: RefusalLog = field(default_factory=lambda: RefusalLog(logging.getLogger("uvicorn.error")))


class GuardedH11(H11Protocol):
    """uvicorn's h11 protocol with the request deadline and the connection caps (module docstring)."""

    guard: Guard = Guard()

    def connection_made(self, transport) -> None:
        super().connection_made(transport)
        g = self.guard
        self._client = self.client[0] if self.client else "?"
        self._admitted = g.book.admit(self._client)
        self._booked = True
        self._timer = None
        self._started: float | None = None  # when the request now arriving began
        self._headers_in = False
        self._limit = 0.0  # the deadline in force (s), for the 408's words
        self._probe = b""  # first bytes of a connection past the caps, until they tell what it asks
        self._health_only = False
        self._refused = False  # past the caps and not a health request: read and dropped until the hold ends
        if self._admitted:
            self._begin_request()
        elif g.book.full:
            self._refuse("open connections past the file budget", answer=False)
        else:
            self._set_timer(g.over_cap_hold)

    def connection_lost(self, exc) -> None:
        self._cancel_timer()
        if self._booked:
            self._booked = False
            self.guard.book.release(self._client, self._admitted)
        super().connection_lost(exc)

    def data_received(self, data: bytes) -> None:
        if not self._admitted and not self._health_only:
            if self._refused:
                return
            self._probe += data
            verdict = health_verdict(self._probe)
            if verdict is None:
                return
            if not verdict:
                self._refused = True  # answered when the hold's timer ends (_late)
                return
            self._health_only = True
            data, self._probe = self._probe, b""
            self._started = self.loop.time()  # the hold's timer runs on: the request must be in by then
            self._limit = self.guard.over_cap_hold
        elif self._started is None:  # the first byte of a next request on a kept-alive connection
            self._begin_request()
        super().data_received(data)
        if self._health_only and self.cycle is not None:
            self.cycle.keep_alive = False  # served once, then closed
        self._track()

    def on_response_complete(self) -> None:
        super().on_response_complete()
        if not self.transport.is_closing() and self._started is None and self._pending():
            self._begin_request()  # a pipelined request already in the buffer
        self._track()

    # -- the request deadline
    def _pending(self) -> bool:
        state = self.conn.their_state
        return state is h11.SEND_BODY or (state is h11.IDLE and bool(self.conn.trailing_data[0]))

    def _begin_request(self) -> None:
        self._started = self.loop.time()
        self._headers_in = False
        g = self.guard
        self._limit = min(g.header_timeout, g.request_timeout)
        self._set_timer(self._limit)

    def _track(self) -> None:
        """After h11 has read what came: restart the timer for the body, or stop it once all is in."""
        if self._started is None or self.transport.is_closing():
            return
        state = self.conn.their_state
        if state in _ARRIVED:
            self._started = None
            self._cancel_timer()
        elif state is h11.SEND_BODY and not self._headers_in and self._admitted:
            self._headers_in = True
            self._limit = self.guard.request_timeout
            self._set_timer(max(0.0, self._started + self._limit - self.loop.time()))

    def _set_timer(self, delay: float) -> None:
        self._cancel_timer()
        self._timer = self.loop.call_later(delay, self._late)

    def _cancel_timer(self) -> None:
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None

    def _late(self) -> None:
        self._timer = None
        if self.transport.is_closing():
            return
        if not self._admitted and not self._health_only:  # past the caps: the hold is over
            self._refuse(self._cap_detail(), answer=self._refused or bool(self._probe))
            return
        if self.conn.their_state in _ARRIVED:
            return
        if self.cycle is not None and self.cycle.response_started:  # answered early (413): just close
            self._close()
            return
        partial = self.conn.their_state is h11.SEND_BODY or bool(self.conn.trailing_data[0])
        what = "request" if self._headers_in else "request headers"
        self.guard.log.note("timed out (408)", self._client, self.loop.time())
        if partial:
            detail = f"{what}: not complete within {self._limit:g} s (--request-timeout, --header-timeout)"
            self.transport.write(_answer(408, "Request Timeout", detail))
        self._close()

    # -- refusals
    def _cap_detail(self) -> str:
        b = self.guard.book
        return (
            f"connections: {b.by_client.get(self._client, 0)} open from {self._client} and {b.admitted} in "
            f"all; at most {b.per_client} per client and {b.total} in all (only /healthz is served past that)"
        )

    def _refuse(self, detail: str, answer: bool = True) -> None:
        self.guard.log.note("refused (503)", self._client, self.loop.time())
        if answer:
            self.transport.write(_answer(503, "Service Unavailable", detail, "retry-after: 1\r\n"))
        self._close()

    def _close(self) -> None:
        self._cancel_timer()
        if self.cycle is not None and not self.cycle.response_complete:
            self.cycle.disconnected = True
            self.cycle.message_event.set()
        self.transport.close()


def guarded_protocol(guard: Guard) -> type[GuardedH11]:
    """A :class:`GuardedH11` class bound to ``guard`` (uvicorn takes a protocol class as ``http``)."""
    return type("GuardedH11", (GuardedH11,), {"guard": guard})
