"""Recorder service: the rerun timeline of a distributed run, logged live from the world's rows.

It subscribes to ``world/row`` (each recorded row with its events, assembled by the world exactly as
``run.npz`` rows) and logs them with ``pinswarm.timeline.TickLogger``, the same conversion that
``pinswarm simulate --rerun`` uses, plus the runtime's tick latency. Sinks: ``OUT/run.rrd``, and
optionally a gRPC server / web viewer on loopback. It ends when the world reports ``done`` or on SIGTERM.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path

from pinswarm.protocol import messages as pm
from pinswarm.services.bus import Bus
from pinswarm.services.common import Stop, base_parser, run_service

log = logging.getLogger("pinswarm.recorder")


class RecorderService:
    def __init__(self, args, scenario):
        from pinswarm.timeline.logger import TickLogger, new_recording
        from pinswarm.timeline.sinks import attach_sinks

        self.sc = scenario
        self.args = args
        self.rec = new_recording(scenario, wiring="zenoh")
        self.served = attach_sinks(
            self.rec,
            scenario,
            rrd_path=Path(args.out) / "run.rrd",
            serve_port=args.serve_port,
            tick_latency=True,
        )
        self.logger = TickLogger(self.rec, scenario)
        self.done = False
        self.rows = 0
        self.stop = Stop()
        bus = self.bus = Bus.for_service("recorder", args)
        bus.on("row", self._on_row)
        bus.on("status", self._on_status)
        bus.subscribe(bus.keys.row)
        bus.subscribe(bus.keys.status("world"))
        bus.announce()

    def _on_row(self, msg, key):
        row, events, latency = pm.row_from(msg, self.sc.n_agents)
        self.logger.log_tick(row, events, tick_latency=latency)
        self.rows += 1

    def _on_status(self, msg, key):
        if msg["body"].get("state") == "done":
            self.done = True

    def run(self) -> int:
        while not (self.done or self.stop.requested):
            self.bus.pump(0.2)
        while self.bus.pump(0.05):  # rows still queued behind the done status
            pass
        self.rec.flush()
        self.rec.disconnect()
        if self.served is not None:
            self.served.stop()
        log.info("recorded %d rows", self.rows)
        return 0


def main(argv=None) -> int:
    p = base_parser("pinswarm rerun recorder service")
    p.add_argument("--out", required=True, help="run folder: the recording goes to OUT/run.rrd")
    p.add_argument("--serve-port", type=int, default=None, help="also serve gRPC on 127.0.0.1:PORT")
    args = p.parse_args(argv)
    return run_service(RecorderService, args, "recorder")


if __name__ == "__main__":
    sys.exit(main())
