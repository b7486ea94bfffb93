"""Claimed waypoints follow the core's rule (``WaypointFollower``): a group already past its first
waypoint is served the next one, not steered back. Real gateway and services; the mission is paused, so
the group's tracked point stays where it is while the gateway decides."""

from __future__ import annotations

import time

from .conftest import start_mission, wait_for


def test_a_group_past_its_first_waypoint_is_served_the_next(gateway):
    m = start_mission(gateway, scenario="paper-navigation", pace="realtime", duration=120, id="claim-wp")
    c = gateway.client()
    try:
        c.pause(m.id)
        wait_for(lambda: c.state(m.id).paused, 10, "the pause in state")
        tick = c.state(m.id).tick
        time.sleep(0.5)
        st = c.state(m.id)
        assert st.tick == tick or st.tick - tick <= 2  # paused (a tick in flight may land)
        g = st.groups[0]
        x, y = st.agents[g.pin].q  # the tracked point of a non-minimal group: its pin
        # 1.5 m behind the pin, 1.2 m and 3.5 m ahead of it: none within the scenario's 1 m acceptance
        # radius of the pin, and the second closer than the first.
        wps = [(x, y - 1.5), (x, y + 1.2), (x, y + 3.5)]
        c.claim(m.id, g.id)
        assert c.waypoints(m.id, g.id, wps).waypoints == 3

        def served():
            claim = next(cl for cl in c.claims(m.id).claims if cl.group == g.id)
            return claim.reference == list(wps[1]) and claim

        wait_for(served, 10, "the second waypoint served (the group is past the first)")
        wait_for(lambda: c.state(m.id).groups[0].waypoint_index == 1, 10, "waypoint 1 in state")
        time.sleep(0.5)  # and it stays there: the third is 3.5 m off
        assert served()
    finally:
        c.stop_mission(m.id)
        c.close()
