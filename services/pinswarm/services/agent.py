"""Agent service: the AgentController of one shard (one agent by default, ``K`` with --agents-per-process).

Per tick k it waits for one message, the world's ``tick`` of k: the state, the assignment and every
operator's reference in force at k, and the tables every shard sent with its command of k - 1. It
merges the tables sent at k - c (c = Δt/dt; buffered until then), senses with the world's sensing model,
runs the controller (eq 17), and publishes its command for k with the tables its agents send at k. The
world relays those tables to every shard in its next ``tick`` message, like a radio channel: a table
still travels one hop per link delay, from the agent that wrote it to the neighbours that merge it, and
a shard receives exactly one message per tick. Waits are bounded.
"""

from __future__ import annotations

import logging
import sys

from pinswarm.components import TableBatch
from pinswarm.engine import build_controller
from pinswarm.engine.roles import controller_command
from pinswarm.protocol import messages as pm
from pinswarm.services.bus import Bus
from pinswarm.services.common import Stop, base_parser, run_service, shard_ids
from pinswarm.services.trace import Trace

log = logging.getLogger("pinswarm.agent")


class AgentService:
    def __init__(self, args, scenario):
        self.sc = sc = scenario
        self.n = sc.n_agents
        self.args = args
        self.shards = shard_ids(self.n, args.agents_per_process)
        self.shard = args.shard
        self.ids = self.shards[self.shard]
        self.c = sc.delay_ticks
        self.controller = build_controller(sc, self.ids)
        self.inputs: dict[int, tuple] = {}
        self.tables: dict[int, list[TableBatch]] = {}  # by send tick
        self.tick = 0
        self.trace = Trace(f"agent-{self.shard}")
        self.stop = Stop()
        bus = self.bus = Bus.for_service(f"agent-{self.shard}", args)
        k = bus.keys
        bus.on("tick", self._on_tick)
        bus.on("status", self._on_status)
        self.world_done = False
        bus.subscribe(k.tick)
        bus.subscribe(k.status("world"))
        bus.watch_liveliness(k.alive("world"), self._on_world_liveliness)
        bus.announce()

    def _on_tick(self, msg, key):
        state, assignment, refs, tables = pm.tick_from(msg, self.n, self.sc.operators)
        if state.tick < self.tick or state.tick in self.inputs:
            return  # a tick this shard has done, or a second copy: the first one counts
        self.inputs[state.tick] = (state, assignment, refs)
        if self.c > 0 and tables:
            self.tables[state.tick - 1] = tables
        self.trace.mark(state.tick, "state")

    def _on_world_liveliness(self, key: str, alive: bool) -> None:
        if not alive:  # the world is gone: nothing will come any more (a pause keeps it alive)
            log.warning("the world left; stopping")
            self.stop.requested = True

    def _on_status(self, msg, key):
        if msg["body"].get("state") == "done":
            self.world_done = True

    def run(self) -> int:
        sc = self.sc
        keys = self.bus.keys
        for k in range(sc.n_ticks):
            try:
                while k not in self.inputs:
                    if self.stop.requested:
                        return 0
                    if not self.bus.pump(self.args.tick_timeout) and k not in self.inputs:
                        log.error("tick %d: inputs did not arrive within %.1f s", k, self.args.tick_timeout)
                        return 1
            except KeyboardInterrupt:
                return 0
            self.tick = k + 1
            state, assignment, refs_by_op = self.inputs.pop(k)
            refs = {r.gid: r for _, r in sorted(refs_by_op.items()) if r is not None}
            inbox = self.tables.pop(k - self.c, []) if self.c > 0 else []
            cmd, out = controller_command(
                self.controller, state, sc.obstacles, sc.params, assignment, refs, inbox
            )
            self.trace.mark(k, "ready")
            tables = out[0] if out else None
            self.bus.send(keys.cmd(self.shard), "cmd", k, pm.cmd_body(self.shard, cmd, tables))
            self.trace.mark(k, "sent")
        # Stay alive until the world has the last command: a vanished shard is a failed one.
        try:
            self.bus.wait_until(
                lambda: self.world_done,
                self.args.tick_timeout,
                "the world to finish",
                lambda: self.stop.requested,
            )
        except TimeoutError:
            pass
        return 0


def main(argv=None) -> int:
    p = base_parser("pinswarm agent shard service")
    p.add_argument("--shard", type=int, required=True)
    p.add_argument(
        "--tick-timeout", type=float, default=600.0, help="bound on any wait (a paused world is alive)"
    )
    args = p.parse_args(argv)
    return run_service(AgentService, args, f"agent-{args.shard}")


if __name__ == "__main__":
    sys.exit(main())
