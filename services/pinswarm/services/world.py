"""World service: the lockstep clock, the physics (World component) and the run record.

The order of a tick, the event log, injected faults and recording are the tick kernel's
(:mod:`pinswarm.engine.kernel`), exactly as in ``pinswarm simulate``; this service is the zenoh
transport. Per tick k, with the assignment and every operator's reference in force at k in (computed
from tick k - 1 while the shards computed k - 1), it publishes ``tick`` (k) for the agent shards: the
state, that assignment and those references, and the tables the shards sent with their commands of
k - 1 (the world relays them like a radio channel); then ``state`` (k) for the monitor and the operators
(at tick 0 ``state`` goes first: the inputs of tick 0 are derived from it). It then waits for every live
shard's ``cmd`` for k, integrates, and waits for the monitor's decision on k and the operators'
references for k+1 (the inputs of k+1), with which the kernel records row k.

Faults: a shard whose liveliness token disappears, or that misses ``--tick-timeout``, is a failed shard:
its agents get u = 0 for the tick it missed and are failed from the next tick on.
A liveliness token that goes because the world's own router is gone is not a dead shard: before it
fails a shard, declares a tick timeout, or saves a run stopped by a signal (the launcher's answer to a
dead router), the world checks whether its session still has its router (waiting ``ROUTER_GRACE`` for
a router's death to be noticed). If not, the run stops there, its record says ``runtime.router_lost``,
and the world exits 1.
Control (``control/world``): ``stop`` (save the record so far and exit), ``pause``, ``resume``, ``step``,
``pace`` {"factor": f | null}.
"""

from __future__ import annotations

import json
import logging
import os
import sys
import time
from array import array
from pathlib import Path

import numpy as np

from pinswarm.components import Command, Event, merge_commands
from pinswarm.engine import TickKernel, build_world, make_result
from pinswarm.engine.inprocess import disk_recorder
from pinswarm.engine.roles import Decisions
from pinswarm.protocol import messages as pm
from pinswarm.protocol.control import world_control
from pinswarm.record import atomic_write_text
from pinswarm.services.bus import Bus
from pinswarm.services.common import Stop, base_parser, run_service, shard_ids
from pinswarm.services.pacing import PaceWatch
from pinswarm.services.trace import Trace

log = logging.getLogger("pinswarm.world")
ROUTER_GRACE = (
    0.5  # s the world waits to learn whether its router is gone (a router's death is noticed in ms)
)
PROGRESS_EVERY = 0.5  # s between notes of the completed ticks (OUT/.pinswarm/world.progress)


def expected_services(n_operators: int, shards) -> list[str]:
    return ["monitor", *[f"operator-{i}" for i in range(n_operators)], *[f"agent-{s}" for s in shards]]


class WorldService:
    def __init__(self, args, scenario):
        self.sc = sc = scenario
        self.args = args
        self._progress_at = 0.0
        self.n = sc.n_agents
        self.shards = shard_ids(self.n, args.agents_per_process)
        self.world = build_world([sc])
        # The record streams to OUT/chunks/ as the run goes (kept up to the last flushed tick if killed).
        self.recorder, self.summary = disk_recorder(sc, args.out, args.run, "zenoh", lambda: self.events)
        self.kernel = TickKernel([sc], self.world, self, self.recorder)
        self._published = 0  # events already published with a row (--publish-rows)
        self._inputs_wait = 0.0  # s spent waiting for the inputs of the coming tick (in its latency)
        self._t0 = 0.0
        self.cmds: dict[int, dict[int, tuple]] = {}  # tick -> shard -> (Command, raw tables body or None)
        self.relay: dict[int, list[dict]] = {}  # tick k -> the tables bodies sent at k - 1, for tick(k)
        self.assigns: dict[int, tuple] = {}
        self.assign_maps: dict[int, dict] = {}  # tick -> the raw assignment map in force at it
        self.refs: dict[int, dict[int, tuple]] = {}
        self.ref_bodies: dict[int, dict[int, dict]] = {}
        self.alive: set[str] = set()
        self.dead_shards: set[int] = set()
        self.newly_dead: set[int] = set()
        self._live: list[int] = []
        self._live_key: tuple | None = None
        self.runtime_events: list[dict] = []
        self.paused = False
        self.step_budget = 0
        self.pace = args.pace_factor
        self.anchor: tuple[float, int] | None = None
        self.stop = Stop()
        self.stop_requested = False
        self.router_lost = False
        self.tick_latency = array("d")  # 8 bytes a tick: a long mission's memory stays small
        self.pace_watch = PaceWatch(self.sc.dt)
        self.trace = Trace("world")
        bus = self.bus = Bus.for_service("world", args)
        k = bus.keys
        bus.on("cmd", self._on_cmd)
        bus.on("assign", self._on_assign)
        bus.on("ref", self._on_ref)
        bus.on("control", self._on_control)
        bus.subscribe(k.cmd("*"))
        bus.subscribe(k.assign)
        bus.subscribe(k.ref("*"))
        bus.subscribe(k.control("world"))
        bus.watch_liveliness(f"{k.root}/alive/*", self._on_liveliness)
        bus.announce()

    # ------------------------------------------------------------------ handlers
    def _on_cmd(self, msg, key):
        shard, cmd, tables = pm.cmd_from(msg, self.n, self.shards)
        if cmd.tick < self.world.tick:
            return  # too late: the tick is done and the shard was failed
        raw = msg["body"]["tables"] if tables is not None else None
        self.cmds.setdefault(cmd.tick, {})[shard] = (cmd, raw)

    def _on_assign(self, msg, key):
        a, observed, metric, stranded, events = pm.assign_from(msg, self.n)
        self.assigns[a.tick] = (a, observed, metric, stranded, events)
        self.assign_maps[a.tick] = msg["body"]["assignment"]

    def _on_ref(self, msg, key):
        op, observed, ref, events = pm.ref_from(msg, self.sc.operators)
        self.refs.setdefault(msg["tick"], {})[op] = (ref, events)
        self.ref_bodies.setdefault(msg["tick"], {})[op] = msg["body"]

    def _on_control(self, msg, key):
        command, args = world_control(msg)  # a bad command raises: dropped and counted by the bus
        if command == "stop":
            self.stop_requested = True
        elif command == "pause":
            self.paused = True
        elif command == "resume":
            self.paused = False
            self.anchor = None
        elif command == "step":
            self.step_budget += args["ticks"]
            self.anchor = None
        elif command == "pace":
            self.pace = args["factor"]
            self.anchor = None

    def _on_liveliness(self, key: str, alive: bool):
        name = key.rsplit("/", 1)[-1]
        if alive:
            self.alive.add(name)
            return
        self.alive.discard(name)
        # When the router dies every token "leaves", the services' as well: before a shard is declared
        # dead, the session is given ROUTER_GRACE to notice that its router is gone.
        if self._router_gone(grace=ROUTER_GRACE if name.startswith("agent-") else 0.0):
            return
        if name.startswith("agent-"):
            shard = int(name.split("-", 1)[1])
            if shard not in self.dead_shards:
                self.dead_shards.add(shard)
                self.newly_dead.add(shard)
                log.warning("agent shard %s died", shard)

    # ------------------------------------------------------------------ helpers
    def _live_shards(self) -> list[int]:
        """Shards that are alive and have a live agent (cached: asked on every message of a tick)."""
        key = (self.world.tick, len(self.dead_shards), int(self.world.failed.sum()))
        if self._live_key != key:
            self._live = [
                s
                for s in self.shards
                if s not in self.dead_shards and not self.world.failed[self.shards[s]].all()
            ]
            self._live_key = key
        return self._live

    def _merged_command(self, k: int) -> Command:
        got = self.cmds.pop(k, {})
        # The tables of exactly the commands integrated travel on in tick(k + 1).
        self.relay[k + 1] = [raw for _, (_, raw) in sorted(got.items()) if raw is not None]
        return merge_commands([cmd for cmd, _ in got.values()], self.n, k)

    def _publish_row(self, k: int, events: list[Event]) -> None:
        """The recorded row k with its events, for the rerun recorder service (kind ``row``)."""
        row = self.recorder.sink.last
        body = {
            "row": {name: np.asarray(v) for name, v in row.items()},
            "events": [e.to_dict() for e in events],
            "tick_latency": self.tick_latency[k] if k < len(self.tick_latency) else None,
        }
        self.bus.send(self.bus.keys.row, "row", k, body)

    @property
    def events(self) -> list[Event]:
        return self.kernel.events[0]

    def _pump_until(self, done, timeout: float, what: str) -> bool:
        return self.bus.wait_until(done, timeout, what, lambda: self.stop.requested or self.stop_requested)

    # ------------------------------------------------------------------ main loop
    def run(self) -> int:
        sc = self.sc
        needed = set(expected_services(sc.operators, self.shards))
        if self.args.publish_rows:
            needed.add("recorder")
        try:
            self._pump_until(lambda: needed <= self.alive, self.args.start_timeout, "services to start")
        except TimeoutError:
            print(f"world: services never came up: {sorted(needed - self.alive)}", file=sys.stderr)
            return 1
        self.bus.send(self.bus.keys.status("world"), "status", 0, {"service": "world", "state": "running"})
        print("world: running", file=sys.stderr, flush=True)
        if self._wait_turn(0) and self.kernel.start():
            for k in range(sc.n_ticks):
                if k > 0 and not self._wait_turn(k):
                    break
                first_event = len(self.events) if k > 0 else 0  # row 0 carries the events of tick 0
                if not self.kernel.step():
                    break
                if self.args.publish_rows and k % sc.record_every == 0:
                    self._publish_row(k, self.events[first_event:])
        completed = self.world.tick
        self._write(completed)
        self.bus.send(
            self.bus.keys.status("world"),
            "status",
            completed,
            {"service": "world", "state": "done", "ticks": completed},
        )
        return 0 if completed == sc.n_ticks else 1

    # ------------------------------------------------------------------ the kernel's transport
    def initial(self, state) -> list[Decisions] | None:
        """The inputs of tick 0: the monitor and the operators derive them from state(0)."""
        self.bus.send(self.bus.keys.state, "state", 0, pm.state_body(state))
        return self._inputs(0, self.args.tick_timeout)

    def commands(self, state, assignments, references) -> Command | None:
        """Publish tick(k) (then state(k) for the monitor and the operators) and merge every live shard's
        command of k; a shard that dies or misses the tick timeout is failed (its u[k] is 0)."""
        k = state.tick
        if self.stop.requested or self.stop_requested:
            return None
        self._t0 = time.perf_counter() - self._inputs_wait  # a tick's latency counts the wait for its inputs
        self.trace.mark(k, "publish")
        self._publish_tick(k, state)
        self.trace.mark(k, "tick")
        if k > 0:  # after tick(k): the shards' inputs go first, the monitor's and operators' next
            self.bus.send(self.bus.keys.state, "state", k, pm.state_body(state))
        try:
            ok = self._wait_commands(k)
        except TimeoutError:
            if self._router_gone(grace=ROUTER_GRACE):  # the shards did not miss the tick: the router did
                return None
            missing = [s for s in self._live_shards() if s not in self.cmds.get(k, {})]
            log.warning("tick %d: shards %s missed the tick timeout: failed", k, missing)
            self.dead_shards.update(missing)
            self.newly_dead.update(missing)
            ok = True
        if not ok:
            return None
        self.trace.mark(k, "commands")
        return self._merged_command(k)

    def integrated(self, tick: int) -> None:
        if self.newly_dead:
            self._fail_shards(tick)
        self.tick_latency.append(time.perf_counter() - self._t0)
        self._note_progress(tick + 1)

    def decisions(self, state, assignments) -> list[Decisions] | None:
        """The monitor's decision on k and the operators' references for k+1 (the inputs of k+1)."""
        last = state.tick + 1 == self.sc.n_ticks
        return self._inputs(state.tick + 1, self.args.drain_timeout if last else self.args.tick_timeout)

    def _inputs(self, k: int, timeout: float) -> list[Decisions] | None:
        """Wait for the assignment in force at k and every operator's reference for k (None: stopped,
        or they never came)."""
        ops = range(self.sc.operators)
        t0 = time.perf_counter()
        try:
            ok = self._pump_until(lambda: self._tick_inputs_in(k), timeout, f"inputs of {k}")
        except TimeoutError:
            if not self._router_gone(grace=ROUTER_GRACE):
                log.error("tick %d: the assignment or a reference never came", k)
            return None
        finally:
            self._inputs_wait = time.perf_counter() - t0
        if not ok:
            return None
        a, _, metric, stranded, events = self.assigns.pop(k)
        refs = self.refs.pop(k)
        events = _events(events)
        for op in ops:
            events.extend(_events(refs[op][1]))
        served = {r.gid: r for r, _ in (refs[op] for op in ops) if r is not None}
        return [Decisions(a, served, events, metric, stranded)]

    def _router_gone(self, grace: float = 0.0) -> bool:
        """True (the run then stops with ``runtime.router_lost``) when the session has lost its router;
        ``grace``: seconds to wait for a router death to be noticed (the link's close comes in ms)."""
        deadline = time.monotonic() + grace
        while not self.router_lost:
            if not self.bus.connected:
                log.error("the zenoh router is gone: stopping at tick %d", self.world.tick)
                self.router_lost = self.stop_requested = True
            elif time.monotonic() >= deadline:
                break
            else:
                time.sleep(0.01)
        return self.router_lost

    def _note_progress(self, completed: int) -> None:
        """At most every PROGRESS_EVERY s: the completed ticks in OUT/.pinswarm/world.progress (the
        launcher's progress bar; wall-clock only, never part of the record)."""
        now = time.monotonic()
        if now - self._progress_at < PROGRESS_EVERY:
            return
        self._progress_at = now
        work = Path(self.args.out) / ".pinswarm"
        if work.is_dir():
            try:
                (work / "world.progress.tmp").write_text(str(completed))
                os.replace(work / "world.progress.tmp", work / "world.progress")
            except OSError:
                pass

    def _tick_inputs_in(self, k: int) -> bool:
        return k in self.assigns and all(op in self.refs.get(k, {}) for op in range(self.sc.operators))

    def _publish_tick(self, k: int, state) -> None:
        """tick(k): the agent shards' inputs of tick k in one message."""
        assignment = self.assign_maps.pop(k)
        bodies = self.ref_bodies.pop(k)
        refs = [bodies[op] for op in range(self.sc.operators)]
        body = pm.tick_body(state, assignment, refs, self.relay.pop(k, []))
        self.bus.send(self.bus.keys.tick, "tick", k, body)

    def _all_commands(self, k: int) -> bool:
        got = self.cmds.get(k, {})
        return all(s in got for s in self._live_shards())

    def _wait_commands(self, k: int) -> bool:
        """Wait for every live shard's command of tick k; a shard that dies meanwhile is failed."""
        what = f"commands of tick {k}"
        ok = self._pump_until(lambda: self.newly_dead or self._all_commands(k), self.args.tick_timeout, what)
        while ok and self.newly_dead and not self._all_commands(k):
            self._fail_shards(k)
            ok = self._pump_until(lambda: self._all_commands(k), self.args.tick_timeout, what)
        return ok

    def _fail_shards(self, k: int) -> None:
        """Agents of newly dead shards are failed from tick k+1 (their u[k] was 0)."""
        for s in sorted(self.newly_dead):
            agents = self.shards[s]
            for a in agents:
                self.world.fail(int(a))
            self.runtime_events.append(
                {"tick": k + 1, "kind": "process_died", "service": f"agent-{s}", "agents": agents.tolist()}
            )
        self.newly_dead.clear()
        if self.world.tick == k + 1:
            self.world.refresh()

    def _wait_turn(self, k: int) -> bool:
        """Pacing, pause and single step; False when a stop was requested."""
        while True:
            if self.stop.requested or self.stop_requested:
                return False
            if self.paused and self.step_budget <= 0:
                self.bus.pump(0.05)
                continue
            if self.pace:
                if self.anchor is None:  # re-anchored on every pace change, resume and step
                    self.anchor = (time.monotonic(), k)
                due = self.anchor[0] + (k - self.anchor[1]) * self.sc.dt / self.pace
                now = time.monotonic()
                if now < due:
                    self.bus.pump(min(0.05, due - now))
                    continue
                self._watch_pace(k, now, now - due)
            if self.paused:
                self.step_budget -= 1
            while self.bus.pump(0.0):
                pass
            return True

    def _watch_pace(self, k: int, now: float, lag: float) -> None:
        """Flag the run behind real time (or back on pace): logged, kept in runtime.pace, and sent on
        the world's status (the gateway's state and the page read it); never a record event."""
        change = self.pace_watch.observe(k, now, lag, self.pace)
        if change is None:
            return
        text = "behind real time" if change == "behind" else "back on pace"
        print(f"world: {text} at tick {k} ({lag:.2f} s late)", file=sys.stderr, flush=True)
        self.runtime_events.append({"tick": k, "kind": f"pace_{change}", "lag_s": round(lag, 3)})
        state = {"service": "world", "state": "running", "behind_real_time": change == "behind"}
        self.bus.send(self.bus.keys.status("world"), "status", k, state)

    def _write(self, completed: int) -> None:
        if self.stop.requested and completed < self.sc.n_ticks:
            # A signal mid-run may be the launcher's answer to the router dying: is it gone?
            self._router_gone(grace=ROUTER_GRACE)
        out = Path(self.args.out)
        result = make_result(
            self.sc, self.recorder, self.events, self.world.state(), wiring="zenoh", summary=self.summary
        )
        doc = result.document()
        # A stop command wins over a signal that came after it (the gateway's fallback SIGTERM).
        if self.stop_requested and not self.router_lost:
            stopped = "stop request"
        elif self.stop.requested:
            stopped = "signal"
        else:
            stopped = "stop request" if self.stop_requested else None  # the router's loss, noticed alone
        doc["runtime"] = {
            "completed_ticks": completed,
            "requested_ticks": self.sc.n_ticks,
            "agents_per_process": self.args.agents_per_process,
            "dropped_messages": {"world": self.bus.dropped},
            "process_events": self.runtime_events,
            "router_lost": self.router_lost,
            "stopped_by": stopped,
        }
        if self.pace_watch.factor is not None:
            doc["runtime"]["pace"] = self.pace_watch.summary()
        if stopped and completed < self.sc.n_ticks:
            doc["interrupted"] = {"by": stopped, "completed_ticks": completed}
        self.recorder.sink.finish(doc)
        lat = np.asarray(self.tick_latency)
        atomic_write_text(
            out / "runtime.json",
            json.dumps(
                {
                    "ticks": completed,
                    "tick_latency_s": lat.tolist(),
                    "median_tick_latency_s": float(np.median(lat)) if len(lat) else None,
                }
            ),
        )


def _events(events: list[dict]) -> list[Event]:
    """Events as a monitor or operator message carries them."""
    out = []
    for e in events:
        data = {key: v for key, v in e.items() if key not in ("tick", "kind")}
        out.append(Event(int(e["tick"]), str(e["kind"]), data))
    return out


def main(argv=None) -> int:
    p = base_parser("pinswarm world service")
    p.add_argument("--out", required=True)
    p.add_argument(
        "--pace-factor", type=float, default=None, help="real time x factor; omit for as fast as possible"
    )
    p.add_argument("--tick-timeout", type=float, default=10.0)
    p.add_argument("--start-timeout", type=float, default=120.0)
    p.add_argument("--drain-timeout", type=float, default=20.0)
    p.add_argument("--publish-rows", action="store_true", help="publish each recorded row (for the recorder)")
    args = p.parse_args(argv)
    return run_service(WorldService, args, "world")


if __name__ == "__main__":
    sys.exit(main())
