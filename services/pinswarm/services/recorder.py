"""Recorder service: the rerun timeline and the live Foxglove server of a distributed run, from the world's
rows.

It subscribes to ``world/row`` (each recorded row with its events, assembled by the world exactly as
``run.npz`` rows). With ``--rrd`` it logs them with ``pinswarm.timeline.TickLogger``, the same conversion
that ``pinswarm simulate --rerun`` uses, plus the runtime's tick latency (sinks: ``OUT/run.rrd``, and
optionally a gRPC server on loopback). With ``--foxglove-port`` it serves them on a Foxglove WebSocket
server on 127.0.0.1 (``pinswarm.ros2.live``: the channels of the MCAP export, converted by the same
``RosStream``) and writes the server's port and channels to ``OUT/.pinswarm/foxglove.json`` as they
appear. It ends when the world reports ``done`` or on SIGTERM.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path

import numpy as np

from pinswarm.protocol import messages as pm
from pinswarm.services.bus import Bus
from pinswarm.services.common import Stop, base_parser, run_service

log = logging.getLogger("pinswarm.recorder")
FOXGLOVE_FILE = "foxglove.json"


class RecorderService:
    def __init__(self, args, scenario):
        self.sc = scenario
        self.args = args
        self.rec = self.logger = self.served = None
        if args.rrd:
            from pinswarm.timeline.logger import TickLogger, new_recording
            from pinswarm.timeline.sinks import attach_sinks

            self.rec = new_recording(scenario, wiring="zenoh")
            self.served = attach_sinks(
                self.rec,
                scenario,
                rrd_path=Path(args.out) / "run.rrd",
                serve_port=args.serve_port,
                tick_latency=True,
            )
            self.logger = TickLogger(self.rec, scenario)
        self.live = self.ros = None
        if args.foxglove_port is not None:
            from pinswarm.ros2.live import LiveServer
            from pinswarm.ros2.messages import RosStream

            self.live = LiveServer(args.foxglove_port, name=f"pinswarm {args.run}")
            self.ros = RosStream(scenario)
            self._channels = -1
            self.live.publish(self.ros.static_messages(), 0)
            self._describe()
        self.done = False
        self.rows = 0
        self.stop = Stop()
        bus = self.bus = Bus.for_service("recorder", args)
        bus.on("row", self._on_row)
        bus.on("status", self._on_status)
        bus.subscribe(bus.keys.row)
        bus.subscribe(bus.keys.status("world"))
        bus.announce()

    def _describe(self) -> None:
        """``.pinswarm/foxglove.json``: the live server's URL, port and channels (when they changed)."""
        if len(self.live.channels) == self._channels:
            return
        from pinswarm.record import atomic_write_text, dumps_json

        self._channels = len(self.live.channels)
        work = Path(self.args.status_dir or Path(self.args.out) / ".pinswarm")
        work.mkdir(parents=True, exist_ok=True)
        atomic_write_text(work / FOXGLOVE_FILE, dumps_json(self.live.describe()))

    def _on_row(self, msg, key):
        row, events, latency = pm.row_from(msg, self.sc.n_agents)
        if self.logger is not None:
            self.logger.log_tick(row, events, tick_latency=latency)
        if self.live is not None:
            rows = {k: np.asarray(v)[None] for k, v in row.items()}
            lat = None if latency is None else np.array([float(latency)])
            msgs = [*self.ros.event_messages(events), *self.ros.row_messages(rows, lat)]
            self.live.publish(msgs, msgs[-1].time_ns if msgs else None)
            self._describe()
        self.rows += 1

    def _on_status(self, msg, key):
        if msg["body"].get("state") == "done":
            self.done = True

    def run(self) -> int:
        while not (self.done or self.stop.requested):
            self.bus.pump(0.2)
        while self.bus.pump(0.05):  # rows still queued behind the done status
            pass
        if self.rec is not None:
            self.rec.flush()
            self.rec.disconnect()
        if self.served is not None:
            self.served.stop()
        if self.live is not None:
            self.live.stop()
        log.info("recorded %d rows", self.rows)
        return 0


def main(argv=None) -> int:
    p = base_parser("pinswarm recorder service (rerun timeline, live Foxglove server)")
    p.add_argument("--out", required=True, help="run folder: the recording goes to OUT/run.rrd")
    p.add_argument("--rrd", action="store_true", help="log the rerun timeline to OUT/run.rrd")
    p.add_argument("--serve-port", type=int, default=None, help="also serve gRPC on 127.0.0.1:PORT")
    p.add_argument(
        "--foxglove-port", type=int, default=None, help="serve a Foxglove WebSocket server on 127.0.0.1:PORT"
    )
    args = p.parse_args(argv)
    return run_service(RecorderService, args, "recorder")


if __name__ == "__main__":
    sys.exit(main())
