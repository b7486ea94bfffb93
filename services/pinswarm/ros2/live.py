"""The live Foxglove WebSocket server of a run: the channels of the MCAP export, tick by tick.

A :class:`LiveServer` (``foxglove-sdk``) listens on 127.0.0.1 only, in its own ``foxglove.Context`` (one
per run, so the missions of one gateway never share channels). Each topic of :mod:`pinswarm.ros2.topics`
becomes a channel when its first message comes (``ros2msg`` schema, ``cdr`` payload: the bytes the MCAP
export writes), messages carry sim time as their log time, and the server broadcasts the sim time of each
row (the ``time`` capability), so Foxglove's clock is the run's. The latched topics (``/tf_static``, the
map, goals, plans) are sent again when a viewer subscribes to one. ``describe()`` is what the recorder
service writes to ``OUT/.pinswarm/foxglove.json`` and the gateway shows in the mission's state.

The SDK's WebSocket server has no hook to authenticate a viewer (no headers, no connect callback), so
the gateway's bearer tokens cannot guard it: it listens on loopback only, is off by default (an admin
starts a mission with it), and is read-only (only the ``time`` capability: no client publishing,
parameters or services). docs/foxglove.md, "The live server".
"""

from __future__ import annotations

import threading
from collections.abc import Iterable

from pinswarm.ros2 import topics as tp
from pinswarm.ros2.cdr import MESSAGE_ENCODING, SCHEMA_ENCODING, Encoder
from pinswarm.ros2.messages import Message
from pinswarm.ros2.msgdefs import schema_text

LOOPBACK = "127.0.0.1"
SUBPROTOCOL = "foxglove.sdk.v1"
LATCHED = (tp.TF_STATIC, tp.BOUNDS, tp.OBSTACLES, tp.GOALS, tp.PLANS)


class LiveServer:
    """A Foxglove WebSocket server on ``127.0.0.1:port`` (0: a free port; see :attr:`port`)."""

    def __init__(self, port: int = 0, *, name: str = "pinswarm"):
        import foxglove
        from foxglove.websocket import Capability, ServerListener

        self._foxglove = foxglove
        self.context = foxglove.Context()
        self.encoder = Encoder()
        self.channels: dict[str, object] = {}
        self.types: dict[str, str] = {}
        self._latched: dict[str, list[tuple[int, bytes]]] = {}
        self._resend: set[str] = set()
        self._lock = threading.Lock()
        live = self

        class Listener(ServerListener):
            def on_subscribe(self, client, channel) -> None:
                if channel.topic in LATCHED:
                    with live._lock:
                        live._resend.add(channel.topic)

        self.server = foxglove.start_server(
            name=name,
            host=LOOPBACK,
            port=int(port),
            context=self.context,
            server_listener=Listener(),
            capabilities=[Capability.Time],
        )
        self.port = int(self.server.port)

    @property
    def url(self) -> str:
        return f"ws://{LOOPBACK}:{self.port}"

    def _channel(self, topic: str, type_name: str):
        ch = self.channels.get(topic)
        if ch is None:
            schema = self._foxglove.Schema(
                name=type_name, encoding=SCHEMA_ENCODING, data=schema_text(type_name).encode()
            )
            ch = self._foxglove.Channel(
                topic, schema=schema, message_encoding=MESSAGE_ENCODING, context=self.context
            )
            self.channels[topic] = ch
            self.types[topic] = type_name
        return ch

    def publish(self, messages: Iterable[Message], time_ns: int | None = None) -> None:
        """Log ``messages`` on their channels; then broadcast ``time_ns`` (the row's sim time) if given."""
        with self._lock:
            resend, self._resend = self._resend, set()
        for topic in sorted(resend):
            for t, data in self._latched.get(topic, []):
                self.channels[topic].log(data, log_time=t)
        for m in messages:
            data = self.encoder.encode(m.type, m.data)
            self._channel(m.topic, m.type).log(data, log_time=m.time_ns)
            if m.topic in LATCHED:
                kept = self._latched.setdefault(m.topic, [])
                if m.topic in (tp.GOALS,):  # the latest goals replace the earlier ones
                    kept.clear()
                kept.append((m.time_ns, data))
                del kept[:-64]
        if time_ns is not None:
            self.server.broadcast_time(int(time_ns))

    def describe(self) -> dict:
        """``{"url", "port", "channels": [{"topic", "type"}, ...]}`` (sorted by topic)."""
        return {
            "url": self.url,
            "port": self.port,
            "channels": [{"topic": t, "type": self.types[t]} for t in sorted(self.types)],
        }

    def stop(self) -> None:
        self.server.stop()
