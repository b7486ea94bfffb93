"""Goal timing and the SSE stream on the real-time mission, asserting only what holds at any speed.

The wall-clock figures (POST response time, POST -> effect, states per second with 5 clients) are
measured by ``pinswarm bench --only gateway``, not asserted here: a loaded machine may be slow, never
wrong. What holds at any speed:

* a goal never takes effect before its promised ``effective_tick`` (the monitor applies it with its
  decision on ``effective_tick - 1``, or later if the promise came late); the ``goal`` event holds the
  tick it took effect, and the state of that tick (and every later one) carries the goal;
* an SSE client is sent at most one state per period of its rate (``rate x seconds + 1`` in a window),
  and gets states while the mission runs.
"""

from __future__ import annotations

import threading
import time

import httpx

from .conftest import wait_for

CLIENTS = 5
SECONDS = 4.0


def test_goals_take_effect_no_earlier_than_promised_and_show_in_state(mission, admin):
    points = [[5.0, 12.0], [4.0, 11.0], [6.0, 12.5]]
    for x, y in points:
        since = admin.events("main", kind="goal").next
        acc = admin.set_goal("main", x, y, group=0)
        assert acc.effective_tick >= acc.current_tick + 2 and acc.goal == [x, y]
        ev = wait_for(
            lambda since=since: admin.events("main", since=since, kind="goal").events,
            30,
            "the goal event",
            interval=0.02,
        )[-1]
        assert ev.data["goal"] == acc.goal and ev.data["group"] == 0
        assert ev.tick >= acc.effective_tick  # never early
        st = wait_for(
            lambda t=ev.tick: (lambda s: s if s.tick >= t else None)(admin.state("main")),
            30,
            "the goal's tick in state",
            interval=0.02,
        )
        assert next(g for g in st.groups if g.id == 0).goal == acc.goal


def test_sse_clients_get_states_at_no_more_than_their_rate(gateway, mission, admin):
    for rate in (20, 50):
        counts = [0] * CLIENTS
        ticks: list[list[int]] = [[] for _ in range(CLIENTS)]

        def client(i, rate=rate, counts=counts, ticks=ticks):
            url = f"{gateway.url}/api/v1/missions/main/stream"
            deadline = time.monotonic() + SECONDS
            with httpx.stream("GET", url, params={"rate": rate}, timeout=10) as r:
                for line in r.iter_lines():
                    if line.startswith("event: state"):
                        counts[i] += 1
                    elif line.startswith("id: "):
                        ticks[i].append(int(line[4:]))
                    if time.monotonic() > deadline:
                        break

        threads = [threading.Thread(target=client, args=(i,)) for i in range(CLIENTS)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=SECONDS + 20)
        assert not any(t.is_alive() for t in threads)
        for i in range(CLIENTS):
            assert 1 <= counts[i] <= rate * SECONDS + 2, (rate, counts)
            assert ticks[i] == sorted(set(ticks[i])), "each state once, ticks ascending"
