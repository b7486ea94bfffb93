"""The two closing figures: goal POST -> the tick it takes effect, and the SSE rate held with 5 clients.

Run alone with ``pytest tests/gateway/test_perf.py -s`` to read them (also written to
``$PINSWARM_FIGURES`` when set). Bounds asserted here are loose; the figures are what matters.
"""

from __future__ import annotations

import json
import os
import statistics
import threading
import time

import httpx

from .conftest import wait_for

CLIENTS = 5
SECONDS = 4.0


def test_goal_latency_and_sse_rate_with_five_clients(gateway, mission, admin):
    # -- goal POST -> effect
    points = [[5.0, 12.0], [4.0, 11.0], [6.0, 12.5], [3.0, 11.5], [5.5, 11.0]]
    posts, effects, promised = [], [], []
    for x, y in points:
        t0 = time.monotonic()
        acc = admin.set_goal("main", x, y, group=0)
        t1 = time.monotonic()
        # Wait for the promised tick (the group's goal may equal a goal an earlier test set), then
        # check that the state of that tick carries the goal.
        st = wait_for(
            lambda acc=acc: (lambda s: s if s.tick >= acc.effective_tick else None)(admin.state("main")),
            10,
            "the promised tick in state",
            interval=0.005,
        )
        t2 = time.monotonic()
        posts.append(t1 - t0)
        effects.append(t2 - t0)
        promised.append(acc.margin_ticks * 0.02)
        assert next(g for g in st.groups if g.id == 0).goal == acc.goal
        ev = admin.events("main", kind="goal").events[-1]
        assert ev.tick == acc.effective_tick and ev.data["goal"] == acc.goal  # the promise held
    # -- SSE with 5 clients at once, at 20/s and at 50/s (the world's own rate in real time)
    rates = {}
    for rate in (20, 50):
        counts = [0] * CLIENTS

        def client(i, rate=rate, counts=counts):
            url = f"{gateway.url}/api/v1/missions/main/stream"
            deadline = time.monotonic() + SECONDS
            with httpx.stream("GET", url, params={"rate": rate}, timeout=10) as r:
                for line in r.iter_lines():
                    if line.startswith("event: state"):
                        counts[i] += 1
                    if time.monotonic() > deadline:
                        break

        threads = [threading.Thread(target=client, args=(i,)) for i in range(CLIENTS)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=SECONDS + 10)
        rates[rate] = [c / SECONDS for c in counts]
    figures = {
        "goal_post_response_s_median": statistics.median(posts),
        "goal_post_to_effect_in_state_s_median": statistics.median(effects),
        "goal_post_to_effect_in_state_s_max": max(effects),
        "promised_margin_s": promised[0],
        "sse_5_clients_rate_20_per_s": rates[20],
        "sse_5_clients_rate_50_per_s": rates[50],
    }
    print("\nclosing figures:", json.dumps(figures, indent=1))
    if os.environ.get("PINSWARM_FIGURES"):
        with open(os.environ["PINSWARM_FIGURES"], "w") as fh:
            json.dump(figures, fh, indent=1)
    assert max(effects) < 1.5 and statistics.median(posts) < 0.5
    assert min(rates[20]) >= 10
