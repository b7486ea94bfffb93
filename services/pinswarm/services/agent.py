"""Agent service: the AgentController of one shard (one agent by default, ``K`` with --agents-per-process).

Per tick k it waits for: the world's state of k, the assignment and every operator's reference in force
at k, and the freshest-state tables its agents' neighbours sent at k - c (their shards are known from
its own sense frame of tick k - c). Then it senses with the world's sensing model, runs the controller
(eq 17), and publishes its command for k and its tables sent at k. Waits are bounded; a neighbour
shard that the world reports failed is not waited for.
"""

from __future__ import annotations

import logging
import sys

import numpy as np

from pinswarm.components import AgentController, sense
from pinswarm.components.state_table import select_senders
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
        self.shard_of = np.zeros(self.n, dtype=np.int64)
        for s, ids in self.shards.items():
            self.shard_of[ids] = s
        self.c = sc.delay_ticks
        self.controller = AgentController(self.ids, self.n, sc.params, self.c, informed=sc.informed)
        self.states: dict[int, object] = {}
        self.assigns: dict[int, object] = {}
        self.refs: dict[int, dict[int, object]] = {}
        self.tables: dict[int, dict[int, list]] = {}
        self.own_out: dict[int, list] = {}
        self.need: dict[int, set[int]] = {}
        self.tick = 0
        self.trace = Trace(f"agent-{self.shard}")
        self.stop = Stop()
        bus = self.bus = Bus(f"agent-{self.shard}", args.run, args.connect, config_file=args.zenoh_config)
        k = bus.keys
        bus.on("state", self._on_state)
        bus.on("assign", self._on_assign)
        bus.on("ref", self._on_ref)
        bus.on("tables", self._on_tables)
        bus.on("status", self._on_status)
        self.world_done = False
        bus.subscribe(k.state)
        bus.subscribe(k.assign)
        bus.subscribe(k.ref("*"))
        if self.c > 0:
            bus.subscribe(k.tables("*"))
        bus.subscribe(k.status("world"))
        bus.watch_liveliness(k.alive("world"), self._on_world_liveliness)
        bus.announce()

    def _on_state(self, msg, key):
        s = pm.state_from(msg, self.n)
        self.states[s.tick] = s
        self.trace.mark(s.tick, "state")

    def _on_assign(self, msg, key):
        a = pm.assign_from(msg, self.n)[0]
        self.assigns[a.tick] = a

    def _on_ref(self, msg, key):
        op, _, ref, _ = pm.ref_from(msg, self.sc.operators)
        if msg["tick"] >= self.tick:  # a reference this shard did not wait for may come after its tick
            self.refs.setdefault(msg["tick"], {})[op] = ref

    def _on_tables(self, msg, key):
        shard, batch = pm.tables_from(msg, self.n)
        if shard != self.shard:
            self.tables.setdefault(msg["tick"], {})[shard] = batch

    def _on_world_liveliness(self, key: str, alive: bool) -> None:
        if not alive:  # the world is gone: nothing will come any more (a pause keeps it alive)
            log.warning("the world left; stopping")
            self.stop.requested = True

    def _on_status(self, msg, key):
        if msg["body"].get("state") == "done":
            self.world_done = True

    def _have_references(self, k: int) -> bool:
        """Only the references the shard uses: its pins' groups (every group of the shard if informed)."""
        a = self.assigns[k]
        users = self.ids if self.sc.informed else self.ids[a.pin[self.ids]]
        if len(users) == 0:
            return True
        gids = set(a.group[users].tolist())
        ops = {g.operator for g in a.groups if g.gid in gids}
        got = self.refs.get(k, {})
        return all(op in got for op in ops)

    def _ready(self, k: int) -> bool:
        if k not in self.states or k not in self.assigns:
            return False
        if not self._have_references(k):
            return False
        need = self.need.get(k, set())
        if need:
            failed = self.states[k].failed
            got = self.tables.get(k - self.c, {})
            for s in need:
                if s not in got and not failed[self.shards[s]].all():
                    return False
        return True

    def run(self) -> int:
        sc = self.sc
        for k in range(sc.n_ticks):
            try:
                while not self._ready(k):
                    if self.stop.requested:
                        return 0
                    if not self.bus.pump(self.args.tick_timeout):
                        if not self._ready(k):
                            log.error(
                                "tick %d: inputs did not arrive within %.1f s", k, self.args.tick_timeout
                            )
                            return 1
            except KeyboardInterrupt:
                return 0
            self.tick = k + 1
            state = self.states.pop(k)
            assignment = self.assigns.pop(k)
            refs = {r.gid: r for op, r in sorted(self.refs.pop(k, {}).items()) if r is not None}
            inbox = list(self.own_out.pop(k - self.c, []))
            for _, batch in sorted(self.tables.pop(k - self.c, {}).items()):
                inbox.append(select_senders(batch, ~state.failed))
            frame = sense(state, self.ids, sc.obstacles, sc.params)
            cmd, out = self.controller.step(frame, assignment, refs, inbox, exact_state=state)
            keys = self.bus.keys
            self.trace.mark(k, "ready")
            self.bus.send(keys.cmd(self.shard), "cmd", k, pm.cmd_body(self.shard, cmd))
            self.trace.mark(k, "sent")
            if self.c > 0 and out:
                # One batch per tick: the recipients outside the shard get it over zenoh, and the
                # shard keeps it for its own recipients (each merge accepts only its own agents).
                (batch,) = out
                if (self.shard_of[batch.recipients] != self.shard).any():
                    self.bus.send(keys.tables(self.shard), "tables", k, pm.tables_body(self.shard, batch))
                self.own_out[k] = out
                _, neighbours = self.controller.relay_links(frame, assignment)
                shards = set(self.shard_of[neighbours].tolist()) - {self.shard}
                if shards:
                    self.need[k + self.c] = shards
            self.need.pop(k, None)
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
