"""How ``pinswarm serve`` runs uvicorn: request deadlines, connection caps, bounded logs, no token in logs.

* :func:`uvicorn_options`: the protocol of :mod:`.slow_clients` (a deadline on every request, headers and
  body; caps on connections per client and in all, ``/healthz`` served past them; refusals logged at a
  bounded rate) in place of uvicorn's ``limit_concurrency``, idle kept-alive connections ended after
  ``timeout_keep_alive``, and h11's header size cap.
* :class:`RepeatFilter`: uvicorn's own warnings (``Invalid HTTP request received.``) at most once per
  ten seconds each, with the count of the ones left out, so no client can flood the log.
* :class:`RedactTokens`: a logging filter that replaces ``token=...`` in access log lines.
* :func:`raise_file_limit`: the soft file-descriptor limit raised to the hard one.
"""

from __future__ import annotations

import logging
import re
import resource
import time

from .slow_clients import (
    HEADER_TIMEOUT_S,
    LOG_INTERVAL_S,
    MAX_CONNECTIONS,
    MAX_PER_CLIENT,
    REQUEST_TIMEOUT_S,
    ConnectionBook,
    Guard,
    guarded_protocol,
)

KEEP_ALIVE_S = 5
MAX_HEADER_BYTES = 16 * 1024
FD_RESERVE = 256  # descriptors kept for the router link, missions' logs, the thread pool
_TOKEN_RE = re.compile(r"(?i)((?:^|[?&;])(?:access_)?token=)[^&;#\s]*")


def uvicorn_options(
    header_timeout: float = HEADER_TIMEOUT_S,
    request_timeout: float = REQUEST_TIMEOUT_S,
    max_connections: int = MAX_CONNECTIONS,
    per_client: int = MAX_PER_CLIENT,
    file_limit: int | None = None,
) -> dict:
    """Keyword arguments of ``uvicorn.run`` that bound what a client can hold open (``file_limit``: the
    soft RLIMIT_NOFILE in force; the caps are kept below it)."""
    ceiling = (file_limit or resource.getrlimit(resource.RLIMIT_NOFILE)[0]) - FD_RESERVE
    total = max(1, min(max_connections, ceiling))
    book = ConnectionBook(total=total, per_client=min(per_client, total), ceiling=max(total, ceiling))
    guard = Guard(header_timeout=header_timeout, request_timeout=request_timeout, book=book)
    return {
        "http": guarded_protocol(guard),
        "timeout_keep_alive": KEEP_ALIVE_S,
        "h11_max_incomplete_event_size": MAX_HEADER_BYTES,
        "limit_concurrency": None,  # it answered 503 to /healthz too; the caps above replace it
    }


class RepeatFilter(logging.Filter):
    """Pass each distinct message at most once per ``interval`` seconds; the next one that passes says how
    many were left out."""

    def __init__(self, interval: float = LOG_INTERVAL_S):
        super().__init__()
        self.interval = interval
        self._seen: dict[str, list] = {}  # message -> [next time it may pass, left out since]

    def filter(self, record: logging.LogRecord) -> bool:
        if record.levelno < logging.WARNING or getattr(record, "summary", False):  # summaries: rated already
            return True
        key = str(record.msg)
        now = time.monotonic()
        entry = self._seen.get(key)
        if entry is not None and now < entry[0]:
            entry[1] += 1
            return False
        left_out = entry[1] if entry is not None else 0
        if len(self._seen) > 1000:
            self._seen.clear()
        self._seen[key] = [now + self.interval, 0]
        if left_out:
            record.msg = f"{record.msg} (and {left_out} more like it in the last {self.interval:g} s)"
        return True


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
    """Tokens out of uvicorn's logs, and its repeated warnings held to :class:`RepeatFilter`'s rate."""
    for name in ("uvicorn.access", "uvicorn.error"):
        logger = logging.getLogger(name)
        if not any(isinstance(f, RedactTokens) for f in logger.filters):
            logger.addFilter(RedactTokens())
    error = logging.getLogger("uvicorn.error")
    if not any(isinstance(f, RepeatFilter) for f in error.filters):
        error.addFilter(RepeatFilter())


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
