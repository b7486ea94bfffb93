"""Write a run record as an MCAP file of ROS 2 messages (profile ``ros2``, CDR, zstd chunks).

The file is written to a temporary name beside ``path`` and renamed over it at the end, so a failed export
leaves no half file. Its content is deterministic: sim-time stamps only, and a ``pinswarm`` metadata
record (run id, scenario, seed, dt, record_every, wiring). Read it with ``mcap.reader.make_reader`` and
``mcap_ros2.decoder.DecoderFactory``, Foxglove, ``ros2 bag`` (the MCAP storage plugin) or any MCAP tool.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from pinswarm.record.files import atomic_write
from pinswarm.ros2.cdr import MESSAGE_ENCODING, SCHEMA_ENCODING, Encoder
from pinswarm.ros2.messages import Message, run_messages
from pinswarm.ros2.msgdefs import schema_text


class McapSink:
    """Messages -> an open MCAP writer: registers each type's schema and each topic's channel once."""

    def __init__(self, stream, metadata: Mapping[str, str] | None = None):
        from mcap.writer import CompressionType, Writer

        self.writer = Writer(stream, compression=CompressionType.ZSTD)
        self.writer.start(profile="ros2", library="pinswarm")
        if metadata:
            self.writer.add_metadata("pinswarm", {k: str(v) for k, v in metadata.items()})
        self.encoder = Encoder()
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._seq: dict[str, int] = {}
        self.count = 0

    def channel(self, topic: str, type_name: str) -> int:
        cid = self._channels.get(topic)
        if cid is None:
            sid = self._schemas.get(type_name)
            if sid is None:
                sid = self.writer.register_schema(type_name, SCHEMA_ENCODING, schema_text(type_name).encode())
                self._schemas[type_name] = sid
            cid = self.writer.register_channel(topic, MESSAGE_ENCODING, sid)
            self._channels[topic] = cid
        return cid

    def write(self, msg: Message) -> None:
        cid = self.channel(msg.topic, msg.type)
        seq = self._seq.get(msg.topic, 0)
        self._seq[msg.topic] = seq + 1
        data = self.encoder.encode(msg.type, msg.data)
        self.writer.add_message(cid, log_time=msg.time_ns, data=data, publish_time=msg.time_ns, sequence=seq)
        self.count += 1

    def finish(self) -> None:
        self.writer.finish()


def run_metadata(doc: Mapping[str, Any], scenario) -> dict[str, str]:
    return {
        "run_id": str(doc.get("run_id", "")),
        "scenario": scenario.name,
        "seed": str(scenario.seed),
        "dt": repr(float(scenario.dt)),
        "record_every": str(scenario.record_every),
        "wiring": str(doc.get("wiring", "")),
        "partial": str(bool(doc.get("partial", False))).lower(),
    }


def write_messages(path: str | os.PathLike, messages: Iterable[Message], metadata=None) -> tuple[Path, int]:
    """Write ``messages`` (in time order) to ``path`` atomically; returns (path, message count)."""
    count = 0

    def write(fh) -> None:
        nonlocal count
        sink = McapSink(fh, metadata)
        for m in messages:
            sink.write(m)
        sink.finish()
        count = sink.count

    path = atomic_write(path, write)
    return path, count


def write_mcap(
    path: str | os.PathLike, arrays: Mapping[str, Any], doc: Mapping[str, Any], *, tick_latency=None
) -> tuple[Path, int]:
    """The MCAP export of a run record (``run.npz`` arrays, ``run.json`` document)."""
    from pinswarm.scenario import parse_scenario

    sc = parse_scenario(doc["scenario"], source="run.json")
    msgs = run_messages(arrays, doc, scenario=sc, tick_latency=tick_latency)
    return write_messages(path, msgs, run_metadata(doc, sc))


def export_run(run_dir: str | os.PathLike, out: str | os.PathLike) -> tuple[Path, int]:
    """``RUN_DIR/run.npz`` + ``run.json`` (or the chunks of an unfinished run) -> ``out`` (.mcap)."""
    from pinswarm.record import load_run

    arrays, doc = load_run(run_dir)
    return write_mcap(out, arrays, doc)
