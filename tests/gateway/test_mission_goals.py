"""Mission control end to end (issue 13): a gateway mission driven through three successive goals, with
a split and a merge on the way, ends as one group at the last goal. Real gateway, router and services.

The mission is the bundled ``paper-navigation`` (10 agents, 3 operators, N_min = 3) at its seed, run at
the fast pace. The goals lead the swarm between the two circles at x = 18.5, past the small circle at
(23.5, 7) (the group is stretched beside it and splits under the safe model's rule, which needs an
obstacle within sensing range), to the scenario's own goal beyond it, and then up to (26, 11). Each goal
is sent once the swarm has arrived at the one before: one group, every live agent within the arrival
radius. The split parts share the goal, so they merge when they meet there (the safe model's merge
rule); should they still be apart, at the goal, after the merge rule's cool-down, the test asks the
gateway for the merge (``POST /missions/{id}/merge``) instead.

Bounds are on simulated time (each leg arrives within LEG_SECONDS of its goal taking effect); the
wall-clock bound only keeps a stalled machine from hanging the suite.
"""

from __future__ import annotations

import math
import time

from pinswarm.arrival import arrival_radius
from pinswarm.scenario import load_scenario

from .conftest import start_mission

GOALS = [(20.0, 7.0), (28.0, 7.0), (26.0, 11.0)]
LEG_SECONDS = 60.0  # simulated: the longest leg takes about 25 s
MERGE_WAIT_SECONDS = 8.0  # simulated, both parts at the goal: past the merge cool-down (5 s) and debounce
WALL_SECONDS = 300.0  # per leg


def all_events(c, mid: str) -> list:
    out, since = [], 0
    for _ in range(1000):  # bounded paging
        page = c.events(mid, since=since, limit=1000)
        out += page.events
        if not page.events:
            return out
        since = page.next
    return out


def at_goal(st, goal, radius) -> bool:
    """Every live agent within ``radius`` of ``goal``."""
    return all(math.dist(a.q, goal) <= radius for a in st.agents if not a.failed)


def test_three_goals_with_a_split_and_a_merge_end_as_one_group(gateway):
    sc = load_scenario("paper-navigation")
    radius = arrival_radius(sc.n_agents, sc.params.d)
    m = start_mission(gateway, scenario="paper-navigation", pace="fast", duration=400, id="goals3")
    c = gateway.client()
    accepted, requested_merges, log = [], [], []
    try:
        for goal in GOALS:
            acc = c.set_goal(m.id, *goal)
            assert acc.goal == list(goal) and acc.effective_tick >= acc.current_tick
            accepted.append(acc)
            deadline_tick = acc.effective_tick + round(LEG_SECONDS / sc.dt)
            wall = time.monotonic() + WALL_SECONDS
            together_since = None  # tick since which two or more groups are all at the goal
            while True:
                st = c.state(m.id)
                log.append((st.tick, len(st.groups)))
                if st.tick >= acc.effective_tick and len(st.groups) == 1 and at_goal(st, goal, radius):
                    break
                assert st.tick < deadline_tick, (
                    f"goal {goal}: not one group at it {LEG_SECONDS} s after it took effect "
                    f"(tick {st.tick}, groups {[(g.id, len(g.members), g.status) for g in st.groups]}, "
                    f"events {[(e.tick, e.kind) for e in all_events(c, m.id) if e.kind != 'plan']})"
                )
                assert time.monotonic() < wall, f"goal {goal}: the mission ran too slowly (tick {st.tick})"
                if len(st.groups) >= 2 and at_goal(st, goal, radius):
                    together_since = st.tick if together_since is None else together_since
                    if st.tick - together_since >= MERGE_WAIT_SECONDS / sc.dt:
                        a, b = sorted(g.id for g in st.groups)[:2]
                        requested_merges.append(c.merge(m.id, a, b))
                        together_since = None
                else:
                    together_since = None
                time.sleep(0.1)
        final = c.state(m.id)
        events = all_events(c, m.id)
    finally:
        c.stop_mission(m.id)
        c.close()
    # -- one group, at the last goal, with the last goal
    assert len(final.groups) == 1 and final.groups[0].goal == list(GOALS[-1])
    assert at_goal(final, GOALS[-1], radius)
    # -- each goal took effect no earlier than promised, in the order sent
    goal_events = [e for e in events if e.kind == "goal" and e.source == "monitor"]
    assert [e.data["goal"] for e in goal_events][-3:] == [list(g) for g in GOALS]
    for acc, ev in zip(accepted, goal_events[-3:], strict=True):
        assert ev.tick >= acc.effective_tick
    # -- a split on the way after the first goal, and a merge after it
    first = accepted[0].effective_tick
    splits = [e for e in events if e.kind == "split" and e.tick >= first]
    merges = [e for e in events if e.kind == "merge" and e.tick >= first]
    seen = [(e.tick, e.kind, e.data.get("reason")) for e in events if e.kind in ("split", "merge", "regroup")]
    assert splits, f"no split on the way; split/merge events: {seen}"
    assert merges and merges[-1].tick > splits[0].tick, f"no merge after the split; events: {seen}"
    for acc in requested_merges:  # a merge the test asked for was decided as promised
        assert any(e.tick >= acc.effective_tick and e.data.get("reason") == "requested" for e in merges)
    print(f"\nsplit/merge events: {seen}; merges requested: {len(requested_merges)}; final tick {final.tick}")
