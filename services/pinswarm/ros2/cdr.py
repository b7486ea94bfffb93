"""ROS 2 messages (dicts) -> CDR bytes, with the encoders of ``mcap-ros2-support`` built from our schemas.

The same bytes go into the MCAP file and onto the live Foxglove server's channels. ``mcap_ros2`` is
imported here only (lazily, by the commands that write or serve), so other commands do not pay for it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from pinswarm.ros2.msgdefs import schema_text

SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"


class Encoder:
    """One CDR encoder per ROS 2 type, built on first use."""

    def __init__(self) -> None:
        self._fns: dict[str, Callable[[Any], bytes]] = {}

    def encode(self, type_name: str, data: dict) -> bytes:
        fn = self._fns.get(type_name)
        if fn is None:
            from mcap_ros2._dynamic import serialize_dynamic

            fn = serialize_dynamic(type_name, schema_text(type_name))[type_name]
            self._fns[type_name] = fn
        return bytes(fn(data))
