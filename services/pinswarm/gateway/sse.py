"""Server-Sent Events: a mission's state at a rate the client picks.

``GET /api/v1/missions/{id}/stream?rate=R&limit=N`` answers ``text/event-stream``:

* ``event: state`` with ``id: <tick>`` and ``data: <MissionState JSON>``, at most R per second (R in
  (0, 50], default 5), only when the tick advanced (a paused mission sends nothing new);
* a ``: keepalive`` comment every 5 s without news;
* ``event: end`` with ``data: {"status": ...}`` when the mission is no longer live (or after N states),
  then the stream closes.

Every client is served from the same cached JSON of a tick, so clients cost a copy each, not a rebuild.
"""

from __future__ import annotations

import asyncio
import json
import time
from collections.abc import AsyncIterator, Awaitable, Callable

KEEPALIVE_S = 5.0


def format_event(event: str, data: str, ident: str | None = None) -> str:
    lines = [f"event: {event}"]
    if ident is not None:
        lines.append(f"id: {ident}")
    lines += [f"data: {line}" for line in data.splitlines() or [""]]
    return "\n".join(lines) + "\n\n"


async def state_events(
    get_state: Callable[[], tuple[int, str] | None],
    is_live: Callable[[], bool],
    status: Callable[[], str],
    rate: float,
    limit: int | None,
    is_disconnected: Callable[[], Awaitable[bool]] | None = None,
) -> AsyncIterator[str]:
    period = 1.0 / rate
    sent = 0
    last_tick = None
    last_out = time.monotonic()
    yield "retry: 2000\n\n"
    while True:
        started = time.monotonic()
        if is_disconnected is not None and await is_disconnected():
            return
        live = is_live()
        got = get_state()
        if got is not None and got[0] != last_tick:
            last_tick = got[0]
            yield format_event("state", got[1], str(got[0]))
            sent += 1
            last_out = time.monotonic()
            if limit is not None and sent >= limit:
                return
        elif time.monotonic() - last_out > KEEPALIVE_S:
            yield ": keepalive\n\n"
            last_out = time.monotonic()
        if not live:
            yield format_event("end", json.dumps({"status": status(), "tick": last_tick}))
            return
        await asyncio.sleep(max(0.0, period - (time.monotonic() - started)))
