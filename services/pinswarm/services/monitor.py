"""Monitor service: the NetworkMonitor component over zenoh.

On the world's state of tick k it publishes the assignment in force from k+1 (with its observation of k:
the metric, stranded agents and events). On tick 0 it first publishes the initial assignment.
Control (``control/monitor``): ``goal`` {"group": id | null, "goal": [x, y], "at": tick} takes effect at
tick ``at`` (the decision on tick at-1), or with the next decision when ``at`` has passed, exactly as
``Engine.schedule_goal`` in-process; ``merge`` {"groups": [a, b], "at": tick} is decided the same way
(``Engine.schedule_merge``). Both go through :class:`pinswarm.components.schedule.MonitorInputs`; the
event log holds the tick each took effect.
"""

from __future__ import annotations

import logging
import sys

from pinswarm.components.schedule import MonitorInputs
from pinswarm.engine import build_monitor
from pinswarm.protocol import ProtocolError
from pinswarm.protocol import messages as pm
from pinswarm.services.bus import Bus
from pinswarm.services.common import Stop, base_parser, run_service
from pinswarm.services.trace import Trace

log = logging.getLogger("pinswarm.monitor")


class MonitorService:
    def __init__(self, args, scenario):
        self.sc = scenario
        self.args = args
        self.monitor = build_monitor(scenario)
        self.states: dict[int, object] = {}
        self.inputs = MonitorInputs()
        self.trace = Trace("monitor")
        self.stop = Stop()
        bus = self.bus = Bus(
            "monitor",
            args.run,
            args.connect,
            config_file=args.zenoh_config,
            identity_file=args.zenoh_identity,
        )
        bus.on("state", self._on_state)
        bus.on("control", self._on_control)
        bus.subscribe(bus.keys.state)
        bus.subscribe(bus.keys.control("monitor"))
        bus.announce()

    def _on_state(self, msg, key):
        s = pm.state_from(msg, self.sc.n_agents)
        self.states[s.tick] = s

    def _on_control(self, msg, key):
        command, args = pm.control_from(msg)
        if command == "goal":
            goal = args.get("goal")
            if not (
                isinstance(goal, list) and len(goal) == 2 and all(isinstance(v, int | float) for v in goal)
            ):
                raise ProtocolError("control.args.goal: expected [x, y]")
            group = args.get("group")
            if group is not None and not isinstance(group, int):
                raise ProtocolError("control.args.group: expected an integer or nil")
            self.inputs.goal(_at(args), group, (float(goal[0]), float(goal[1])))
        elif command == "merge":
            groups = args.get("groups")
            if not (
                isinstance(groups, list)
                and len(groups) == 2
                and all(isinstance(g, int) and not isinstance(g, bool) for g in groups)
            ):
                raise ProtocolError("control.args.groups: expected [a, b], two group ids")
            self.inputs.merge(_at(args), groups[0], groups[1])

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
                a0, events = self.monitor.initial(state)
                self.bus.send(
                    keys.assign,
                    "assign",
                    0,
                    pm.assign_body(a0, -1, None, None, [e.to_dict() for e in events]),
                )
            # Inputs promised for tick k+1 (or already due) join the decision taken on tick k.
            self.inputs.apply_due(self.monitor, k)
            out = self.monitor.step(state)
            body = pm.assign_body(
                out.assignment, k, out.metric, out.stranded, [e.to_dict() for e in out.events]
            )
            self.bus.send(keys.assign, "assign", out.assignment.tick, body)
            self.trace.mark(k, "sent")
        return 0


def _at(args: dict) -> int:
    at = args.get("at")
    if at is not None and (not isinstance(at, int) or isinstance(at, bool)):
        raise ProtocolError("control.args.at: expected a tick")
    return at if at is not None else 0


def main(argv=None) -> int:
    p = base_parser("pinswarm network monitor service")
    p.add_argument("--tick-timeout", type=float, default=600.0)
    args = p.parse_args(argv)
    return run_service(MonitorService, args, "monitor")


if __name__ == "__main__":
    sys.exit(main())
