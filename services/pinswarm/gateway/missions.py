"""Missions: one launcher per mission, the gateway's zenoh session, controls, claims, supervision.

The gateway never runs the model. A mission is a run of the distributed services (world, monitor,
operators, agent shards; ``pinswarm.services.launcher``) connected to the gateway's router, isolated by
its run namespace ``pinswarm/<mission id>/...``. The gateway's one zenoh client session subscribes per
mission to ``world/state``, ``monitor/assign``, ``operator/*/ref``, ``agents/*/cmd`` and the liveliness
tokens ``alive/*``, feeding a :class:`~pinswarm.gateway.snapshot.MissionSnapshot`, and publishes the
``control/<service>`` commands of protocol v2.

Threads. Zenoh callbacks file samples under the mission's lock. Service processes are spawned by one
long-lived supervisor thread: the launcher gives each child PR_SET_PDEATHSIG, which fires when the
*thread* that forked it ends, so spawning from a short-lived request thread would kill the mission when
that thread retires. The supervisor also polls the children (``Launcher.check``), follows claimed groups'
waypoints and ends finished missions; nothing a request handler calls waits on zenoh or on a child
without a bound.

Goal timing. A goal is promised for ``effective_tick = L + margin``, L the latest tick seen, margin =
``max(2, ceil(goal_latency_s x tick rate))`` with goal_latency_s = 0.25 s and the tick rate the larger of
the nominal one (pace / dt) and the one measured over the last 2 s (fast pace: measured, 1000 ticks/s
before any measurement). The monitor applies it with its decision on tick ``effective_tick - 1``; the
``goal`` event in the log holds the tick it took effect.

Goal validity: inside the map's bounds and at least r' (``params.r_prime``, the planner's safe distance)
from every obstacle surface (``ObstacleSet.clearance(point) > r_prime``): a goal the planner could never
reach is refused with 422 and nothing is sent.
"""

from __future__ import annotations

import contextlib
import json
import logging
import math
import socket
import threading
import time
import uuid
from concurrent.futures import Future
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from queue import Empty, Queue
from typing import Any

import zenoh

from pinswarm.protocol import Keys, encode
from pinswarm.protocol.control import point_problem
from pinswarm.protocol.shards import default_agents_per_process
from pinswarm.record import atomic_write_text, dumps_json
from pinswarm.scenario import Scenario, ScenarioError, apply_overrides, bundled_names, load_scenario
from pinswarm.scenario import parse_scenario as _parse_scenario
from pinswarm.scenario.estimate import checked as check_resources

from .auth import TokenStore
from .models import (
    Bounds,
    CircleObstacle,
    ClaimInfo,
    FoxgloveServer,
    MapInfo,
    MissionCreate,
    MissionHealth,
    MissionInfo,
    WallObstacle,
    parse_pace,
)
from .snapshot import ClaimView, MissionSnapshot

log = logging.getLogger("pinswarm.gateway")
LIVE = ("starting", "running")
MAX_AGENTS = 1000
STOP_GRACE_S = 2.0  # a stopped mission's world has this long to obey the stop command before SIGTERM
DEPLOY = Path(__file__).resolve().parents[3] / "deploy" / "zenoh"


class ApiError(Exception):
    """An answer other than success: HTTP status and detail (the app turns it into ErrorModel)."""

    def __init__(self, status: int, detail: str):
        super().__init__(detail)
        self.status = status
        self.detail = detail


@dataclass
class GatewayConfig:
    router: str  # zenoh endpoint of the router the missions use, e.g. tcp/127.0.0.1:7447
    data_dir: Path
    tokens: TokenStore
    max_missions: int = 4
    max_processes: int = 64
    goal_latency_s: float = 0.25
    tick_timeout: float = 10.0
    zenoh_config: str | None = None
    max_total_processes: int | None = None  # service processes of all live missions (None: no bound)
    max_body_bytes: int = 1024 * 1024
    max_streams: int = 64
    max_streams_per_token: int = 16
    router_proc: Any = None  # the router child `pinswarm serve` started (for health), if any
    credentials: Any = None  # that router's ZenohCredentials: the gateway's identity and its missions'
    deployment: Any = None  # `serve --deploy`: missions' shards on the deployment's hosts (shard_host)


def _now_iso() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def _router_port(endpoint: str) -> tuple[str, int]:
    hostport = endpoint.split("/", 1)[-1]
    host, _, port = hostport.rpartition(":")
    return host.strip("[]") or "127.0.0.1", int(port)


def _router_lost(out: Path) -> bool:
    """Whether the world's record says it stopped because its router was gone."""
    try:
        return bool(json.loads((out / "run.json").read_text()).get("runtime", {}).get("router_lost"))
    except (OSError, ValueError, AttributeError):
        return False


def expected_services(sc: Scenario, apc: int) -> list[str]:
    n_shards = (sc.n_agents + apc - 1) // apc
    return ["world", "monitor", *[f"operator-{i}" for i in range(sc.operators)]] + [
        f"agent-{s}" for s in range(n_shards)
    ]


def map_info(sc: Scenario) -> MapInfo:
    b = sc.bounds
    return MapInfo(
        bounds=Bounds(xmin=b.xmin, xmax=b.xmax, ymin=b.ymin, ymax=b.ymax),
        circles=[
            CircleObstacle(center=(float(c.center[0]), float(c.center[1])), radius=float(c.radius))
            for c in sc.obstacles.circles
        ],
        walls=[
            WallObstacle(start=(float(w.start[0]), float(w.start[1])), end=(float(w.end[0]), float(w.end[1])))
            for w in sc.obstacles.walls
        ],
        areas=[[(float(x), float(y)) for x, y in a] for a in sc.obstacles.areas],
        goal=(float(sc.goal[0]), float(sc.goal[1])),
        r=float(sc.params.r),
        r_prime=float(sc.params.r_prime),
        acceptance_radius=float(sc.acceptance_radius),
    )


def check_point(sc: Scenario, x: float, y: float, what: str = "goal") -> None:
    """422 unless (x, y) is inside the bounds and more than r' from every obstacle (the services check
    the same rule on every control message: ``pinswarm.protocol.control``)."""
    problem = point_problem(sc, x, y, what)
    if problem is not None:
        raise ApiError(422, problem)


def build_scenario(req: MissionCreate) -> Scenario:
    """The mission's scenario from a bundled name or an inline mapping, overrides applied (422 if bad)."""
    overrides = dict(req.overrides)
    if req.seed is not None:
        overrides["seed"] = req.seed
    if req.duration is not None:
        overrides["world.duration"] = float(req.duration)
    try:
        mapping = apply_overrides(req.scenario, overrides) if isinstance(req.scenario, dict) else None
        agents = overrides.get("agents")
        counts = [overrides.get("agents.count"), agents.get("count") if isinstance(agents, dict) else None]
        if mapping is not None and isinstance(mapping.get("agents"), dict):
            counts.append(mapping["agents"].get("count"))
        if any(isinstance(c, int) and c > MAX_AGENTS for c in counts):
            raise ApiError(422, f"agents.count: at most {MAX_AGENTS} agents per mission")
        if isinstance(req.scenario, str):
            names = bundled_names()
            if req.scenario not in names:
                raise ApiError(
                    422, f"scenario: unknown bundled scenario {req.scenario!r} (known: {', '.join(names)})"
                )
            return check_resources(load_scenario(req.scenario, overrides=overrides or None))
        return check_resources(_parse_scenario(mapping, "<inline>", allow_plugins=False))
    except ScenarioError as exc:
        raise ApiError(422, f"scenario: {exc}") from None
    except (
        TypeError,
        ValueError,
        KeyError,
        AttributeError,
        IndexError,
        OverflowError,
        RecursionError,
    ) as exc:
        # a mapping the schema code did not expect: still the caller's input, never a 500
        raise ApiError(422, f"scenario: invalid ({type(exc).__name__}: {exc})") from None


class Mission:
    def __init__(self, mid: str, scenario: Scenario, req: MissionCreate, out: Path):
        self.id = mid
        self.sc = scenario
        self.req = req
        self.apc = req.agents_per_process
        self.pace = req.pace
        self.pace_factor = parse_pace(req.pace)
        self.out = out
        self.keys = Keys(mid)
        self.created = _now_iso()
        self.ended: str | None = None
        self.status = "starting"
        self.paused = False
        self.detail: str | None = None
        self.launcher = None
        self.lock = threading.RLock()
        self.snapshot = MissionSnapshot(mid, scenario, self.apc)
        self.alive: set[str] = set()
        self.claims: dict[int, ClaimView] = {}
        self.subscribers: list = []
        self.stop_requested = False
        self.stop_sent: float | None = None  # when the world was sent the stop command (monotonic)
        self.finalizing = False
        self.final_fatal: list[str] | None = None  # set when the mission ended
        self.historical = False
        self.map = map_info(scenario)
        self.expected = expected_services(scenario, self.apc)
        self._state_json: tuple[Any, str] | None = None
        self._foxglove: tuple[float, FoxgloveServer | None] = (0.0, None)

    # -- zenoh callbacks (zenoh threads)
    def on_sample(self, sample) -> None:
        try:
            key, payload = str(sample.key_expr), bytes(sample.payload)
        except Exception:  # a sample that cannot even be read is a drop
            with self.lock:
                self.snapshot.drops["sample"] += 1
            return
        with self.lock:
            self.snapshot.ingest(key, payload, time.monotonic())

    def on_liveliness(self, sample) -> None:
        parsed = self.keys.parse(str(sample.key_expr))
        if parsed is None or parsed.topic != "alive":
            return
        name = parsed.arg
        with self.lock:
            if sample.kind == zenoh.SampleKind.PUT:
                self.alive.add(name)
            else:
                self.alive.discard(name)

    # -- views
    @property
    def fatal(self) -> list[str]:
        if self.final_fatal is not None:
            return self.final_fatal
        died = self.launcher.died if self.launcher is not None else []
        return [d for d in died if not d.startswith("agent-")]

    def _died(self) -> list[str]:
        return list(self.launcher.died) if self.launcher is not None else []

    @property
    def live(self) -> bool:
        return self.status in LIVE and not self.stop_requested

    @property
    def latest_tick(self) -> int | None:
        t = self.snapshot.last_state
        return t if t >= 0 else None

    def info(self) -> MissionInfo:
        with self.lock:
            t = self.latest_tick
            return MissionInfo(
                id=self.id,
                scenario=self.sc.name,
                description=self.sc.description,
                status=self.status,
                paused=self.paused,
                pace=self.pace,
                created=self.created,
                ended=self.ended,
                n_agents=self.sc.n_agents,
                operators=self.sc.operators,
                dt=self.sc.dt,
                duration=self.sc.duration,
                n_ticks=self.sc.n_ticks,
                tick=t,
                time=None if t is None else round(t * self.sc.dt, 9),
                agents_per_process=self.apc,
                processes=len(self.expected),
                died=list(self.fatal) + [d for d in self._died() if d.startswith("agent-")],
                detail=self.detail,
                record=str(self.out),
                map=self.map,
            )

    def health(self) -> MissionHealth:
        with self.lock:
            alive = sorted(self.alive)
            ready = self.live and set(self.expected) <= self.alive and self.snapshot.tick is not None
            return MissionHealth(
                id=self.id,
                status=self.status,
                ready=bool(ready and not self.fatal),
                alive=alive,
                expected=list(self.expected),
                tick=self.latest_tick,
            )

    def foxglove_info(self) -> FoxgloveServer | None:
        """The live Foxglove server (URL, port, channels) the recorder reports, re-read at most every
        0.5 s; the same object while it is unchanged (the state cache keys on it). None without one."""
        if not self.req.foxglove or self.launcher is None or self.status not in LIVE:
            return None  # none asked for, or no longer served (the recorder ended with the mission)
        now = time.monotonic()
        if now - self._foxglove[0] < 0.5:
            return self._foxglove[1]
        info, old = self.launcher.foxglove(), self._foxglove[1]
        new = FoxgloveServer.model_validate(info) if info else old
        if old is not None and new is not None and new == old:
            new = old
        self._foxglove = (now, new)
        return new

    def state(self):
        """The snapshot's latest consistent state, with the live Foxglove server (under ``lock``)."""
        return self.snapshot.state(self.status, self.paused, dict(self.claims), self.foxglove_info())

    def state_json(self, st) -> str:
        """The JSON of a state object, cached: every SSE client of a tick shares one serialisation."""
        cached = self._state_json
        if cached is not None and cached[0] is st:
            return cached[1]
        text = st.model_dump_json()
        self._state_json = (st, text)
        return text

    def write_record(self) -> None:
        with contextlib.suppress(OSError):
            self.out.mkdir(parents=True, exist_ok=True)
            doc = {
                "mission": self.info().model_dump(mode="json"),
                "request": self.req.model_dump(mode="json"),
            }
            atomic_write_text(self.out / "mission.json", dumps_json(doc))


class MissionManager:
    """Every mission of one gateway, its zenoh session and its supervisor thread."""

    def __init__(self, config: GatewayConfig):
        self.config = config
        self.missions: dict[str, Mission] = {}
        self.lock = threading.RLock()
        self.session = None
        self._publishers: dict[str, Any] = {}
        self._jobs: Queue = Queue()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.router_reachable = False
        self._last_router_check = 0.0

    # ------------------------------------------------------------------ lifecycle
    def open(self) -> None:
        cfg = self.config
        cfg.data_dir.mkdir(parents=True, exist_ok=True)
        from pinswarm.services.bus import session_config

        client = cfg.zenoh_config or (
            str(DEPLOY / "client.json5") if (DEPLOY / "client.json5").exists() else None
        )
        identity = str(cfg.credentials.identity("gateway")) if cfg.credentials is not None else None
        zcfg = session_config("client", connect=[cfg.router], config_file=client, identity_file=identity)
        self.session = zenoh.open(zcfg)
        self._check_router(force=True)
        self._load_records()
        self._thread = threading.Thread(target=self._supervise, name="pinswarm-supervisor", daemon=True)
        self._thread.start()

    def close(self, grace: float = 2.0) -> None:
        """Stop every live mission (world first, so it saves its record), end children by PID, close."""
        with self.lock:
            missions = list(self.missions.values())
        for m in missions:
            if m.launcher is not None and m.status in LIVE:
                m.stop_requested = True
                m.launcher.stop_world()
        ending = [
            threading.Thread(target=self._finalize, args=(m, grace), daemon=True)
            for m in missions
            if m.launcher is not None and not m.historical and m.status in (*LIVE, "stopping")
        ]
        for t in ending:
            t.start()
        for t in ending:
            t.join(timeout=3 * grace + 5)
        deadline = time.monotonic() + 3 * grace + 5  # those the supervisor was already ending
        while time.monotonic() < deadline and any(m.finalizing and m.ended is None for m in missions):
            time.sleep(0.05)
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
        with contextlib.suppress(Exception):
            for m in missions:
                for s in m.subscribers:
                    s.undeclare()
            if self.session is not None:
                self.session.close()

    # ------------------------------------------------------------------ helpers
    def get(self, mid: str) -> Mission:
        with self.lock:
            m = self.missions.get(mid)
        if m is None:
            raise ApiError(404, f"mission {mid!r}: no such mission")
        return m

    def list(self) -> list[Mission]:
        with self.lock:
            return list(self.missions.values())

    def router_known_reachable(self) -> bool:
        """The router's reachability as last checked (the supervisor checks once a second), without
        waiting: False at once when the router process `serve` started has exited."""
        proc = self.config.router_proc
        if proc is not None and proc.poll() is not None:
            return False
        if self._thread is None or not self._thread.is_alive():  # no supervisor: check now (bounded 0.3 s)
            return self._check_router()
        return self.router_reachable

    def _check_router(self, force: bool = False) -> bool:
        now = time.monotonic()
        if not force and now - self._last_router_check < 1.0:
            return self.router_reachable
        self._last_router_check = now
        proc = self.config.router_proc
        if proc is not None and proc.poll() is not None:
            self.router_reachable = False
            return False
        try:
            host, port = _router_port(self.config.router)
            with socket.create_connection((host, port), timeout=0.3):
                self.router_reachable = True
        except (OSError, ValueError):
            self.router_reachable = False
        return self.router_reachable

    def publish(self, m: Mission, target: str, command: str, args: dict) -> None:
        """One control command of protocol v2 to ``control/<target>`` of the mission's run."""
        if self.session is None:
            raise ApiError(503, "gateway: no zenoh session")
        key = m.keys.control(target)
        payload = encode("control", m.id, max(0, m.latest_tick or 0), {"command": command, "args": args})
        with self.lock:
            pub = self._publishers.get(key)
            if pub is None:
                pub = self.session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK)
                self._publishers[key] = pub
        pub.put(payload)

    # ------------------------------------------------------------------ create / stop
    def create(self, req: MissionCreate, timeout: float = 30.0) -> Mission:
        cfg = self.config
        sc = build_scenario(req)
        if cfg.deployment is not None:
            req = self._deployed(req, sc)
        elif req.agents_per_process is None:
            req = req.model_copy(update={"agents_per_process": default_agents_per_process(sc.n_agents)})
        try:
            parse_pace(req.pace)
        except ValueError as exc:
            raise ApiError(422, str(exc)) from None
        procs = len(expected_services(sc, req.agents_per_process))
        if procs > cfg.max_processes:
            raise ApiError(
                422,
                f"agents_per_process: {sc.n_agents} agents at {req.agents_per_process} per process make "
                f"{procs} processes; this gateway allows {cfg.max_processes}",
            )
        if cfg.max_total_processes is not None:
            with self.lock:
                running = sum(
                    len(m.expected) for m in self.missions.values() if m.status in (*LIVE, "stopping")
                )
            if running + procs > cfg.max_total_processes:
                raise ApiError(
                    409,
                    f"processes: live missions run {running} service processes and this one needs {procs}; "
                    f"this machine allows {cfg.max_total_processes} in all (--max-total-processes)",
                )
        if not self._check_router(force=True):
            raise ApiError(503, "the zenoh router is not reachable")
        with self.lock:
            live = [m for m in self.missions.values() if m.status in LIVE]
            if len(live) >= cfg.max_missions:
                raise ApiError(
                    409,
                    f"missions: {len(live)} live missions, the limit is {cfg.max_missions}; stop one first",
                )
            mid = req.id or f"m-{uuid.uuid4().hex[:8]}"
            if mid in self.missions or (cfg.data_dir / mid).exists():
                raise ApiError(409, f"id: mission {mid!r} exists already")
            m = Mission(mid, sc, req, cfg.data_dir / mid)
            self.missions[mid] = m
        # Subscribe before the services start, so tick 0 and the initial assignment are seen.
        k = m.keys
        for expr in (k.state, k.assign, k.ref(k.ANY), k.cmd(k.ANY)):
            m.subscribers.append(self.session.declare_subscriber(expr, m.on_sample))
        m.subscribers.append(
            self.session.liveliness().declare_subscriber(k.alive(k.ANY), m.on_liveliness, history=True)
        )
        fut: Future = Future()
        self._jobs.put(("start", m, fut))
        try:
            fut.result(timeout=timeout)
        except Exception as exc:
            m.status = "failed"
            m.detail = f"services did not start: {exc}"
            m.ended = _now_iso()
            m.write_record()
            if m.launcher is not None:
                threading.Thread(target=self._finalize, args=(m,), daemon=True).start()
            raise ApiError(503, m.detail) from None
        m.write_record()
        return m

    def _deployed(self, req: MissionCreate, sc: Scenario) -> MissionCreate:
        """A mission across the deployment's hosts: its K is the file's, its shards the file's (else 422)."""
        from pinswarm.services.shard_host import deployment_shards

        dep = self.config.deployment
        k = dep.agents_per_process
        if req.agents_per_process is not None and req.agents_per_process != k:
            raise ApiError(422, f"agents_per_process: the deployment {dep.source} sets {k}; leave it out")
        n_shards, _ = deployment_shards(dep)
        if (sc.n_agents + k - 1) // k != n_shards:
            raise ApiError(
                422,
                f"scenario: {sc.n_agents} agents make {(sc.n_agents + k - 1) // k} shards of {k}; the "
                f"deployment's hosts run {n_shards} (agents {(n_shards - 1) * k + 1}..{n_shards * k})",
            )
        return req.model_copy(update={"agents_per_process": k})

    def _start(self, m: Mission) -> None:  # supervisor thread only
        from pinswarm.services.launcher import Launcher

        remote, start_timeout = frozenset(), None
        dep = self.config.deployment
        if dep is not None:  # the other hosts start their shards on this announcement (shard_host)
            from pinswarm.services.shard_host import announcement, deployment_shards, mission_key

            _, shards = deployment_shards(dep)
            remote = frozenset(f"agent-{s}" for h, ss in shards.items() if h != dep.world_host for s in ss)
            start_timeout = dep.start_timeout
            self.session.put(mission_key(m.id), announcement(m.id, m.sc.to_dict(), self.config.tick_timeout))
        launcher = Launcher(
            m.sc,
            m.out,
            agents_per_process=m.apc,
            pace_factor=m.pace_factor,
            router_endpoint=self.config.router,
            run_id=m.id,
            tick_timeout=self.config.tick_timeout,
            credentials=self.config.credentials,
            remote_services=remote,
            start_timeout=start_timeout,
            foxglove_port=0 if m.req.foxglove else None,  # a free port on 127.0.0.1, chosen by the server
        )
        m.launcher = launcher
        launcher.work.mkdir(parents=True, exist_ok=True)  # start_services writes there before any spawn
        launcher.start_routers()
        launcher.start_services()
        launcher.write_manifest()

    def stop(self, m: Mission) -> None:
        """Stop a mission on request: the world is sent protocol v2's ``stop`` command, so that its record
        says ``interrupted.by = "stop request"``; SIGTERM follows only if it is still running
        :data:`STOP_GRACE_S` later (or at once when the command could not be sent; see :meth:`_tend`)."""
        with m.lock:
            if m.status not in LIVE:
                return
            m.stop_requested = True
            m.stop_sent = None
            m.status = "stopping"
            m.snapshot.add_event(m.latest_tick or 0, "mission_stop", {})
        if m.launcher is not None:
            try:
                self.publish(m, "world", "stop", {})
                m.stop_sent = time.monotonic()
            except Exception:  # no session, a closed publisher: the signal will do
                m.launcher.stop_world()

    def _finalize(self, m: Mission, grace: float = 2.0) -> None:
        """The world exited (or must): end every child by PID, fold the exit reports, keep the record.

        Deaths are judged before the shutdown: a service that needs SIGKILL after the world stopped (the
        monitor and operators wait for a next state that will not come) did not fail the mission.
        """
        with m.lock:
            if m.finalizing:
                return
            m.finalizing = True
        launcher = m.launcher
        code = None
        fatal: list[str] = []
        if launcher is not None:
            world = launcher.child("world").proc
            if world.poll() is None:
                launcher.stop_world()
                with contextlib.suppress(Exception):
                    world.wait(timeout=grace)
            code = world.poll()
            with contextlib.suppress(Exception):
                launcher.check()
            fatal = list(m.fatal)
            launcher.shutdown(grace=grace)
            with contextlib.suppress(Exception):
                launcher.merge_exit_reports()
        with m.lock:
            m.snapshot.flush_all()
            m.final_fatal = fatal
            if fatal:
                m.status = "failed"
                m.detail = f"services died: {', '.join(fatal)} (logs in {m.out / '.pinswarm'})"
            elif m.stop_requested:
                m.status = "stopped"
            elif code == 0:
                m.status = "finished"
            elif _router_lost(m.out):
                m.status = "failed"
                m.detail = "the zenoh router died; the record ends before it"
            else:
                m.status = "failed"
                m.detail = (
                    m.detail or f"world exited with code {code} (log {m.out / '.pinswarm' / 'world.log'})"
                )
            m.ended = _now_iso()
            m.claims.clear()
        for s in m.subscribers:
            with contextlib.suppress(Exception):
                s.undeclare()
        m.subscribers = []
        with self.lock:
            for key in [k for k in self._publishers if k.startswith(m.keys.root + "/")]:
                with contextlib.suppress(Exception):
                    self._publishers.pop(key).undeclare()
        m.write_record()

    # ------------------------------------------------------------------ supervisor thread
    def _supervise(self) -> None:
        while not self._stop.is_set():
            try:
                kind, m, fut = self._jobs.get(timeout=0.05)
                try:
                    self._start(m)
                    fut.set_result(True)
                except Exception as exc:  # reported to the request that asked
                    fut.set_exception(exc)
            except Empty:
                pass
            self._check_router()
            for m in self.list():
                if m.historical or m.launcher is None or m.finalizing:
                    continue
                try:
                    self._tend(m)
                except Exception:  # the supervisor must survive anything one mission does
                    log.exception("supervising mission %s", m.id)

    def _tend(self, m: Mission) -> None:
        launcher = m.launcher
        if m.stop_requested and not launcher.stopping:
            # The world did not obey the stop command in time, or the stop came while it was spawning.
            sent = m.stop_sent
            if sent is None or time.monotonic() - sent > STOP_GRACE_S:
                launcher.stop_world()
        launcher.check()
        if m.fatal and m.status in LIVE:
            with m.lock:
                m.status = "stopping"
                m.detail = f"services died: {', '.join(m.fatal)}"
        if not launcher.running:
            threading.Thread(target=self._finalize, args=(m,), daemon=True).start()
            return
        with m.lock:
            if m.status == "starting" and m.snapshot.tick is not None:
                m.status = "running"
            if m.status != "running":
                return
            self._tend_claims(m)

    def _tend_claims(self, m: Mission) -> None:  # under m.lock
        snap = m.snapshot
        a = snap.latest_assignment()
        if a is None:
            return
        for gid, claim in list(m.claims.items()):
            g = a.group_by_id(gid)
            if g is None:
                self.publish(m, f"operator-{claim.operator}", "release", {})
                del m.claims[gid]
                snap.add_event(a.tick, "claim_lost", {"group": gid, "claimant": claim.claimant})
                continue
            if g.operator != claim.operator:  # not expected (the monitor keeps gid + operator together)
                self.publish(m, f"operator-{claim.operator}", "release", {})
                self.publish(m, f"operator-{g.operator}", "claim", {"claimant": claim.claimant})
                claim.operator = g.operator
                if claim.reference is not None:
                    self.publish(m, f"operator-{g.operator}", "reference", {"q_ref": list(claim.reference)})
            tracked = snap.tracked_point(gid) if claim.waypoints else None
            if tracked is not None and claim.advance(tracked, m.sc.acceptance_radius):
                claim.note(m.latest_tick)
                self.publish(m, f"operator-{claim.operator}", "reference", {"q_ref": list(claim.reference)})

    # ------------------------------------------------------------------ records of earlier runs
    def _load_records(self) -> None:
        for path in sorted(self.config.data_dir.glob("*/mission.json")):
            try:
                doc = json.loads(path.read_text())
                info = MissionInfo.model_validate(doc["mission"])
                req = MissionCreate.model_validate(doc["request"])
                sc_path = path.parent / ".pinswarm" / "scenario.json"
                sc = _parse_scenario(json.loads(sc_path.read_text()), str(sc_path))
            except Exception as exc:
                log.warning("skipping mission record %s: %s", path, exc)
                continue
            m = Mission(info.id, sc, req, path.parent)
            m.historical = True
            m.created, m.ended = info.created, info.ended or _now_iso()
            m.status = info.status if info.status not in (*LIVE, "stopping") else "stopped"
            m.detail = info.detail if info.status not in LIVE else "the gateway restarted during the mission"
            run_json = path.parent / "run.json"
            if run_json.exists():
                with contextlib.suppress(Exception):
                    for e in json.loads(run_json.read_text()).get("events", []):
                        m.snapshot._log(e, "record")
            self.missions[m.id] = m

    # ------------------------------------------------------------------ commands
    def require_live(self, m: Mission) -> None:
        """503 when the mission's services (or the router) are down or not up yet; 409 when it ended."""
        if m.status == "failed" or m.fatal:
            raise ApiError(503, f"mission {m.id}: services died ({', '.join(m.fatal) or m.detail})")
        if m.status not in LIVE or m.stop_requested:
            raise ApiError(409, f"mission {m.id} is {m.status}: it takes no more commands")
        if not self.router_reachable:
            raise ApiError(503, "the zenoh router is not reachable")
        if m.snapshot.tick is None:
            raise ApiError(503, f"mission {m.id} is starting: no state has arrived yet; retry shortly")

    def margin_ticks(self, m: Mission) -> int:
        nominal = (m.pace_factor / m.sc.dt) if m.pace_factor else 0.0
        rate = max(nominal, m.snapshot.tick_rate)
        if rate <= 0:
            rate = 1000.0
        return max(2, math.ceil(self.config.goal_latency_s * rate))

    def _promise(self, m: Mission, command: str, args: dict) -> tuple[int, int, int]:
        """Send a monitor input promised for ``effective_tick`` (module doc, "Goal timing"); under m.lock,
        after the request was checked. Returns (effective_tick, current_tick, margin_ticks)."""
        current = m.latest_tick
        margin = self.margin_ticks(m)
        at = current + margin
        self.publish(m, "monitor", command, {**args, "at": at})
        return at, current, margin

    def _require_groups(self, m: Mission, *gids: int) -> None:
        live = m.snapshot.group_ids()
        for gid in gids:
            if gid not in live:
                raise ApiError(404, f"group {gid}: no such group in mission {m.id} (now: {sorted(live)})")

    def set_goal(self, m: Mission, gid: int | None, x: float, y: float) -> tuple[int, int, int]:
        with m.lock:
            self.require_live(m)
            if gid is not None:
                self._require_groups(m, gid)
            check_point(m.sc, x, y)
            return self._promise(m, "goal", {"group": gid, "goal": [float(x), float(y)]})

    def request_merge(self, m: Mission, a: int, b: int) -> tuple[int, int, int]:
        """Promise a merge of groups ``a`` and ``b`` for ``effective_tick`` (timed like a goal)."""
        with m.lock:
            self.require_live(m)
            self._require_groups(m, a, b)
            return self._promise(m, "merge", {"groups": [int(a), int(b)]})

    def group_operator(self, m: Mission, gid: int) -> int:
        a = m.snapshot.latest_assignment()
        g = a.group_by_id(gid) if a is not None else None
        if g is None:
            raise ApiError(
                404, f"group {gid}: no such group in mission {m.id} (now: {sorted(m.snapshot.group_ids())})"
            )
        return g.operator

    def claim_info(self, m: Mission, gid: int, c: ClaimView) -> ClaimInfo:
        return ClaimInfo(
            mission=m.id,
            group=gid,
            operator=c.operator,
            claimant=c.claimant,
            since_tick=c.since_tick,
            waypoints=list(c.waypoints) if c.waypoints else None,
            reference=c.reference,
        )

    def claim(self, m: Mission, gid: int, claimant: str) -> tuple[ClaimInfo, bool]:
        with m.lock:
            self.require_live(m)
            op = self.group_operator(m, gid)
            held = m.claims.get(gid)
            if held is not None:
                if held.claimant != claimant:
                    raise ApiError(403, f"group {gid} is held by {held.claimant!r}: not yours to claim")
                return self.claim_info(m, gid, held), False
            self.publish(m, f"operator-{op}", "claim", {"claimant": claimant})
            tick = m.latest_tick
            c = m.claims[gid] = ClaimView(claimant=claimant, operator=op, since_tick=tick)
            m.snapshot.add_event(tick, "claim", {"group": gid, "operator": op, "claimant": claimant})
            return self.claim_info(m, gid, c), True

    def held_claim(self, m: Mission, gid: int, ident, *, admin_may: bool) -> ClaimView:
        """The claim on ``gid`` if ``ident`` may act on it (403 if someone else holds it; 409 if none)."""
        self.group_operator(m, gid)
        c = m.claims.get(gid)
        if c is None:
            if ident.is_admin or not admin_may:
                raise ApiError(409, f"group {gid} is not claimed: claim it first")
            raise ApiError(403, f"group {gid} is not yours: claim it first")
        if c.claimant != ident.name and not (admin_may and ident.is_admin):
            raise ApiError(403, f"group {gid} is held by {c.claimant!r}, not by {ident.name!r}")
        return c

    def release(self, m: Mission, gid: int, ident) -> ClaimInfo:
        with m.lock:
            self.require_live(m)
            c = self.held_claim(m, gid, ident, admin_may=True)
            self.publish(m, f"operator-{c.operator}", "release", {})
            del m.claims[gid]
            tick = m.latest_tick
            m.snapshot.add_event(
                tick,
                "release",
                {"group": gid, "operator": c.operator, "claimant": c.claimant, "by": ident.name},
            )
            return self.claim_info(m, gid, c)

    def reference(self, m: Mission, gid: int, ident, x: float, y: float) -> ClaimView:
        """One reference (q_ref) for the group ``ident`` holds; it replaces any queued waypoints."""
        with m.lock:
            self.require_live(m)
            c = self.held_claim(m, gid, ident, admin_may=False)
            check_point(m.sc, x, y, "reference")
            c.waypoints, c.index, c.reference = None, 0, (float(x), float(y))
            c.note(m.latest_tick)
            self.publish(m, f"operator-{c.operator}", "reference", {"q_ref": [float(x), float(y)]})
            return c

    def waypoints(self, m: Mission, gid: int, ident, points, radius: float | None) -> ClaimView:
        """Waypoints the gateway serves in order as references (advanced by the supervisor)."""
        with m.lock:
            self.require_live(m)
            c = self.held_claim(m, gid, ident, admin_may=False)
            pts = [(float(x), float(y)) for x, y in points]
            for i, (x, y) in enumerate(pts):
                check_point(m.sc, x, y, f"waypoints[{i}]")
            c.waypoints, c.index, c.reference, c.acceptance_radius = pts, 0, pts[0], radius
            c.note(m.latest_tick)
            self.publish(m, f"operator-{c.operator}", "reference", {"q_ref": list(pts[0])})
            return c

    def control_world(self, m: Mission, command: str, args: dict | None = None) -> None:
        with m.lock:
            self.require_live(m)
            if command == "step" and not m.paused:
                raise ApiError(409, f"mission {m.id} is not paused: pause it before stepping")
            self.publish(m, "world", command, args or {})
            if command == "pause":
                m.paused = True
            elif command == "resume":
                m.paused = False
            elif command == "pace":
                m.pace_factor = args.get("factor")
            m.snapshot.add_event(m.latest_tick or 0, command, dict(args or {}))
