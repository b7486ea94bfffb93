"""Monitor service: the NetworkMonitor component over zenoh.

On the world's state of tick k it publishes the assignment in force from k+1 (with its observation of k:
the metric, stranded agents and events). On tick 0 it first publishes the initial assignment.
Control (``control/monitor``): ``goal`` {"group": id | null, "goal": [x, y], "at": tick} takes effect at
tick ``at`` (the decision on tick at-1), or with the next decision when ``at`` has passed, exactly as
``Engine.schedule_goal`` in-process; ``merge`` {"groups": [a, b], "at": tick} is decided the same way
(``Engine.schedule_merge``). Both go through :class:`pinswarm.engine.roles.MonitorRole`, as in every
wiring; the event log holds the tick each took effect.
"""

from __future__ import annotations

import logging
import sys

from pinswarm.engine import build_monitor
from pinswarm.engine.roles import MonitorRole
from pinswarm.protocol import messages as pm
from pinswarm.protocol.control import monitor_control
from pinswarm.services.bus import Bus
from pinswarm.services.common import Stop, base_parser, run_service
from pinswarm.services.trace import Trace

log = logging.getLogger("pinswarm.monitor")


class MonitorService:
    def __init__(self, args, scenario):
        self.sc = scenario
        self.args = args
        self.role = MonitorRole(build_monitor(scenario))
        self.states: dict[int, object] = {}
        self.trace = Trace("monitor")
        self.stop = Stop()
        bus = self.bus = Bus.for_service("monitor", args)
        bus.on("state", self._on_state)
        bus.on("control", self._on_control)
        bus.subscribe(bus.keys.state)
        bus.subscribe(bus.keys.control("monitor"))
        bus.announce()

    def _on_state(self, msg, key):
        s = pm.state_from(msg, self.sc.n_agents)
        self.states[s.tick] = s

    def _on_control(self, msg, key):
        # Checked as the gateway checks them (finite, in the bounds, clear of obstacles): a bad one raises
        # and is dropped and counted by the bus.
        command, args = monitor_control(msg, self.sc)
        at = args["at"] if args["at"] is not None else 0
        if command == "goal":
            self.role.inputs.goal(at, args["group"], args["goal"])
        elif command == "merge":
            self.role.inputs.merge(at, *args["groups"])

    def run(self) -> int:
        keys = self.bus.keys
        for k in range(self.sc.n_ticks):
            while k not in self.states:
                if self.stop.requested:
                    return 0
                if not self.bus.pump_until_stop(self.args.tick_timeout, self.stop) and k not in self.states:
                    log.error("no state for tick %d within %.1f s", k, self.args.tick_timeout)
                    return 1
            state = self.states.pop(k)
            self.trace.mark(k, "state")
            if k == 0:
                a0, events = self.role.initial(state)
                self.bus.send(
                    keys.assign,
                    "assign",
                    0,
                    pm.assign_body(a0, -1, None, None, [e.to_dict() for e in events]),
                )
            out = self.role.decide(state)  # with the inputs promised for k+1 (or already due)
            body = pm.assign_body(
                out.assignment, k, out.metric, out.stranded, [e.to_dict() for e in out.events]
            )
            self.bus.send(keys.assign, "assign", out.assignment.tick, body)
            self.trace.mark(k, "sent")
        return 0


def main(argv=None) -> int:
    p = base_parser("pinswarm network monitor service")
    p.add_argument("--tick-timeout", type=float, default=600.0)
    args = p.parse_args(argv)
    return run_service(MonitorService, args, "monitor")


if __name__ == "__main__":
    sys.exit(main())
