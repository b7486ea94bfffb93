"""Operator service: one Operator component (RRT, Algorithm 1) per process.

From the world's state of tick k and the assignment in force at k it serves its group's reference for
k+1; on tick 0 it first serves the reference for tick 0 from the initial assignment.
Control (``control/operator-<i>``): ``claim`` {"claimant"}, ``release``, ``reference`` {"q_ref": [x, y]}.
"""

from __future__ import annotations

import logging
import sys

from pinswarm.engine import build_operators
from pinswarm.protocol import messages as pm
from pinswarm.protocol.control import operator_control
from pinswarm.services.bus import Bus
from pinswarm.services.common import Stop, base_parser, run_service

log = logging.getLogger("pinswarm.operator")


class OperatorService:
    def __init__(self, args, scenario):
        self.sc = scenario
        self.args = args
        (self.op,) = build_operators(scenario, [args.op])
        self.states: dict[int, object] = {}
        self.assigns: dict[int, object] = {}
        self.stop = Stop()
        name = f"operator-{args.op}"
        bus = self.bus = Bus.for_service(name, args)
        bus.on("state", self._on_state)
        bus.on("assign", self._on_assign)
        bus.on("control", self._on_control)
        bus.subscribe(bus.keys.state)
        bus.subscribe(bus.keys.assign)
        bus.subscribe(bus.keys.control(name))
        bus.announce()

    def _on_state(self, msg, key):
        s = pm.state_from(msg, self.sc.n_agents)
        self.states[s.tick] = s

    def _on_assign(self, msg, key):
        a = pm.assign_from(msg, self.sc.n_agents)[0]
        self.assigns[a.tick] = a

    def _on_control(self, msg, key):
        command, args = operator_control(msg, self.sc)  # a bad one raises: dropped and counted by the bus
        if command == "claim":
            self.op.claim(args["claimant"])
        elif command == "release":
            self.op.release()
        elif command == "reference":
            self.op.set_external_reference(args["q_ref"])

    def _serve(self, state, assignment, observed: int, tick: int) -> None:
        ref, events = self.op.step(state, assignment, tick)
        body = pm.ref_body(self.op.op_id, observed, ref, [e.to_dict() for e in events])
        self.bus.send(self.bus.keys.ref(self.op.op_id), "ref", tick, body)

    def _wait(self, ready) -> bool:
        while not ready():
            if self.stop.requested:
                return False
            if not self.bus.pump_until_stop(self.args.tick_timeout, self.stop) and not ready():
                log.error("inputs did not arrive within %.1f s", self.args.tick_timeout)
                return False
        return True

    def run(self) -> int:
        if not self._wait(lambda: 0 in self.states and 0 in self.assigns):
            return 1
        self._serve(self.states[0], self.assigns[0], -1, 0)
        for k in range(self.sc.n_ticks):
            if not self._wait(lambda k=k: k in self.states and k in self.assigns):
                return 0 if self.stop.requested else 1
            self._serve(self.states.pop(k), self.assigns.pop(k), k, k + 1)
        return 0


def main(argv=None) -> int:
    p = base_parser("pinswarm operator service")
    p.add_argument("--op", type=int, required=True)
    p.add_argument("--tick-timeout", type=float, default=600.0)
    args = p.parse_args(argv)
    return run_service(OperatorService, args, f"operator-{args.op}")


if __name__ == "__main__":
    sys.exit(main())
