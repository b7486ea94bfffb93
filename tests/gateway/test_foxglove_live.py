"""A mission's live Foxglove server: a WebSocket client with the Foxglove subprotocol subscribes to the
agents' channel and receives consecutive ticks whose positions equal the mission's record."""

from __future__ import annotations

import asyncio
import json
import struct
import time

import numpy as np
import pytest

from pinswarm.record import load_run
from pinswarm.ros2 import topics as tp
from pinswarm.scenario import parse_scenario
from pinswarm.timeline.convert import sim_time_ns

from .conftest import wait_for

websockets = pytest.importorskip("websockets")
dynamic = pytest.importorskip("mcap_ros2._dynamic")

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA = 0x01  # server binary opcode: uint32 subscription id, uint64 log time (ns), payload


async def collect(url: str, want: int, timeout: float) -> list[tuple[int, object]]:
    """Subscribe to /swarm/agents; [(log time ns, decoded PoseArray)] until ``want`` or ``timeout``."""
    out = []
    async with websockets.connect(url, subprotocols=[SUBPROTOCOL], max_size=None) as ws:
        assert ws.subprotocol == SUBPROTOCOL
        decode = None
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and len(out) < want:
            try:
                frame = await asyncio.wait_for(ws.recv(), max(0.1, deadline - time.monotonic()))
            except TimeoutError:
                break
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg["op"] == "advertise" and decode is None:
                    for ch in msg["channels"]:
                        if ch["topic"] == tp.AGENTS:
                            assert (ch["encoding"], ch["schemaEncoding"]) == ("cdr", "ros2msg")
                            decode = dynamic.generate_dynamic(ch["schemaName"], ch["schema"])[
                                ch["schemaName"]
                            ]
                            sub = {"op": "subscribe", "subscriptions": [{"id": 1, "channelId": ch["id"]}]}
                            await ws.send(json.dumps(sub))
                continue
            if frame[0] == MESSAGE_DATA:
                sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
                assert sub_id == 1
                out.append((log_time, decode(frame[13:])))
    return out


def test_a_mission_serves_its_agents_live_on_foxglove(gateway):
    c = gateway.client()
    m = c.start_mission(
        "paper-navigation",
        pace="realtime",
        duration=10,
        agents_per_process=5,
        id="foxglove",
        wait=None,
        foxglove=True,
    )

    def served():
        st = c.state(m.id)
        return st if st.foxglove and any(ch.topic == tp.AGENTS for ch in st.foxglove.channels) else None

    st = wait_for(served, 90, "the live Foxglove server in the mission's state", interval=0.2)
    fx = st.foxglove
    assert fx.url == f"ws://127.0.0.1:{fx.port}"
    types = {ch.topic: ch.type for ch in fx.channels}
    assert (
        types[tp.AGENTS] == tp.POSE_ARRAY
        and types[tp.ROSOUT] == tp.LOG
        and types[tp.OBSTACLES] == tp.MARKER_ARRAY
    )
    received = asyncio.run(collect(fx.url, want=80, timeout=60))
    wait_for(lambda: c.mission(m.id).status == "finished", 60, "the mission's end", interval=0.2)
    arrays, doc = load_run(gateway.data / m.id)
    sc = parse_scenario(doc["scenario"], source="run.json")
    times = sim_time_ns(arrays["tick"], sc.dt)
    row_of = {int(t): k for k, t in enumerate(times.tolist())}
    run, best, prev = 0, 0, None
    for log_time, msg in received:
        assert log_time == msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        k = row_of[log_time]
        xy = np.array([(p.position.x, p.position.y) for p in msg.poses])
        assert np.array_equal(xy, arrays["q"][k]), f"tick {arrays['tick'][k]}"
        run = run + 1 if prev is not None and k == prev + 1 else 1
        best, prev = max(best, run), k
    assert best >= 50, f"{len(received)} messages, longest run of consecutive ticks {best}"
