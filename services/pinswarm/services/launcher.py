"""Launcher: starts the router(s) and every service as its own OS process, supervises them, shuts down.

Processes (``single`` topology): router, world, monitor, one operator per available operator, one agent
shard per ``K`` agents. ``two-hosts`` adds a second router linked to the first: the agents connect to
router A, the world, monitor and operators to router B.

Routers accept only authenticated sessions: the launcher draws the run's credentials
(``pinswarm.services.credentials``), gives each router the user dictionary and the ACL, and each service
its own 0600 identity file (its path on the command line, never the secret itself, and never in the
environment, from which the launcher also strips the gateway's tokens).

Every child gets PR_SET_PDEATHSIG (SIGTERM) so that none outlives the launcher, and the launcher ends
them all by PID on exit. A child that dies is reported by name; if it is not an agent shard, the world is
asked to stop, so the record is kept up to the last completed tick.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import signal
import socket
import subprocess
import sys
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from pinswarm.record import atomic_write_text, dumps_json
from pinswarm.scenario import Scenario
from pinswarm.services.common import shard_ids
from pinswarm.services.credentials import ZenohCredentials, run_principals

DEPLOY = Path(__file__).resolve().parents[3] / "deploy" / "zenoh"
PR_SET_PDEATHSIG = 1
SECRET_ENV = ("PINSWARM_ADMIN_TOKEN", "PINSWARM_OPERATOR_TOKENS", "PINSWARM_TOKEN")


def child_env(extra: dict | None = None) -> dict:
    """The environment of a child process: ours without the gateway's tokens, one BLAS thread."""
    env = {k: v for k, v in os.environ.items() if k not in SECRET_ENV}
    return {**env, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", **(extra or {})}


def _die_with_parent() -> None:  # runs in the child before exec
    with contextlib.suppress(Exception):
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


def start_router_process(argv: list[str], log_path: Path) -> subprocess.Popen:
    """``python -m pinswarm.services.router ...`` (``argv`` after ``-m``) outside a launcher (the gateway's,
    a shard host's): its output to ``log_path``, dying with its parent."""
    with open(log_path, "wb") as fh:
        return subprocess.Popen(
            [sys.executable, "-m", *argv],
            stdout=fh,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            env=child_env(),
            preexec_fn=_die_with_parent,
        )


def end_process(proc: subprocess.Popen, grace: float = 5.0) -> None:
    """SIGTERM, then SIGKILL after ``grace`` seconds; by PID, waited for."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5)


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_port(port: int, timeout: float = 15.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            s.settimeout(0.2)
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.05)
    raise TimeoutError(f"router on 127.0.0.1:{port} did not start within {timeout} s")


@dataclass
class Child:
    name: str
    proc: subprocess.Popen
    log_path: Path
    reported: bool = False


@dataclass
class Launcher:
    scenario: Scenario
    out: Path
    agents_per_process: int = 1
    pace_factor: float | None = None
    port: int | None = None
    topology: str = "single"
    run_id: str | None = None
    tick_timeout: float = 10.0
    extra_env: dict = field(default_factory=dict)
    children: list[Child] = field(default_factory=list)
    routers: list[Child] = field(default_factory=list)
    router_endpoint: str | None = None  # an existing router (the gateway's): no router is started
    died: list[str] = field(default_factory=list)
    stopping: bool = False
    rerun: bool = False  # start the recorder service (OUT/run.rrd)
    foxglove_port: int | None = None  # the recorder's live Foxglove server on 127.0.0.1 (0: a free port)
    # The router's principals and passwords: the gateway's (shared by its missions), or drawn for this run
    # when the launcher starts its own routers (None with an existing router: no authentication).
    credentials: ZenohCredentials | None = None
    # Services another host runs (a mission of `pinswarm serve --deploy`): not started here.
    remote_services: frozenset = frozenset()
    start_timeout: float | None = None  # the world's bound on waiting for every service (--start-timeout)
    # Fork the services from one warm parent (pinswarm.services.zygote) instead of exec'ing each.
    zygote: bool = False

    def __post_init__(self):
        self.out = Path(self.out)
        self.run_id = self.run_id or f"{self.scenario.name}-{uuid.uuid4().hex[:8]}"
        self.work = self.out / ".pinswarm"
        self.ports: list[int] = []
        self._own_credentials = False

    @property
    def recorder(self) -> bool:
        """Whether the run has a recorder service (a rerun timeline or a live Foxglove server)."""
        return self.rerun or self.foxglove_port is not None

    def foxglove(self) -> dict | None:
        """The live Foxglove server's URL, port and channels, as the recorder last wrote them (None before
        it started, or without one)."""
        if self.foxglove_port is None:
            return None
        try:
            return json.loads((self.work / "foxglove.json").read_text())
        except (OSError, ValueError):
            return None

    # ------------------------------------------------------------------ processes
    def _spawn(self, name: str, argv: list[str]) -> Child:
        self.work.mkdir(parents=True, exist_ok=True)
        log_path = self.work / f"{name}.log"
        env = child_env(self.extra_env)
        if self.zygote:
            from pinswarm.services.zygote import ForkedService

            module = argv[0].removeprefix("pinswarm.services.")
            return Child(name, ForkedService(module, argv[1:], log_path, env), log_path)  # type: ignore[arg-type]
        fh = open(log_path, "wb")  # noqa: SIM115 - the child owns it until exit
        proc = subprocess.Popen(
            [sys.executable, "-m", *argv],
            stdout=fh,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            env=env,
            preexec_fn=_die_with_parent,
        )
        fh.close()
        return Child(name, proc, log_path)

    def endpoint(self, which: int = 0) -> str:
        if self.router_endpoint is not None:
            return self.router_endpoint
        return f"tcp/127.0.0.1:{self.ports[which]}"

    def start_routers(self) -> None:
        if self.router_endpoint is not None:
            self.ports = [int(self.router_endpoint.rsplit(":", 1)[1])]
            return
        n = 2 if self.topology == "two-hosts" else 1
        if self.credentials is None:
            n_shards = len(shard_ids(self.scenario.n_agents, self.agents_per_process))
            principals = run_principals(self.scenario.operators, n_shards, recorder=self.recorder)
            self.credentials = ZenohCredentials(principals, run=self.run_id)
            self._own_credentials = True
        self.ports = [self.port or free_port()] + [free_port() for _ in range(n - 1)]
        for i, port in enumerate(self.ports):
            argv = [
                "pinswarm.services.router",
                "--listen",
                f"tcp/127.0.0.1:{port}",
                "--zenoh-config",
                str(DEPLOY / "router.json5"),
                "--zenoh-identity",
                str(self.credentials.router_identity(i, dials=(0,) if i > 0 else ())),
            ]
            if i > 0:
                argv += ["--connect", self.endpoint(0)]
            self.routers.append(self._spawn(f"router-{i}", argv))
            wait_port(port)

    # One builder of service command lines, for `pinswarm up` and for a host of `pinswarm up --deploy`
    # (pinswarm.services.host_launch): which services run here and where they connect are the hooks.
    def planned_services(self) -> list[tuple[str, str, list[str]]]:
        """Every service process of the run, in start order: (name, module, its own arguments)."""
        world = ["--out", str(self.out), "--tick-timeout", str(self.tick_timeout), *self.world_args()]
        if self.pace_factor:
            world += ["--pace-factor", str(self.pace_factor)]
        plan = []
        if self.recorder:
            world += ["--publish-rows"]
            rec = ["--out", str(self.out)] + ["--rrd"] * self.rerun
            if self.foxglove_port is not None:
                rec += ["--foxglove-port", str(int(self.foxglove_port))]
            plan.append(("recorder", "recorder", rec))
        plan += [("world", "world", world), ("monitor", "monitor", [])]
        plan += [(f"operator-{op}", "operator", ["--op", str(op)]) for op in range(self.scenario.operators)]
        for s in shard_ids(self.scenario.n_agents, self.agents_per_process):
            plan.append((f"agent-{s}", "agent", ["--shard", str(s)]))
        return plan

    def world_args(self) -> list[str]:
        return [] if self.start_timeout is None else ["--start-timeout", str(self.start_timeout)]

    def runs_here(self, name: str) -> bool:
        return name not in self.remote_services

    def service_endpoint(self, name: str) -> str:
        """World, monitor, operators, recorder: router B with two routers; agents: router A."""
        return self.endpoint(0) if name.startswith("agent-") else self.endpoint(len(self.ports) - 1)

    def service_argv(self, name: str, module: str, extra: list[str], sc_path: Path) -> list[str]:
        """The command line (after ``python -m``) of service ``name``, with its identity file."""
        argv = [f"pinswarm.services.{module}", "--connect", self.service_endpoint(name)]
        argv += ["--run", self.run_id, "--scenario", str(sc_path)]
        argv += ["--agents-per-process", str(self.agents_per_process), "--status-dir", str(self.work)]
        if (DEPLOY / "client.json5").exists():
            argv += ["--zenoh-config", str(DEPLOY / "client.json5")]
        if self.credentials is not None:
            argv += ["--zenoh-identity", str(self.credentials.identity(name))]
        return [*argv, *extra]

    def start_services(self) -> None:
        self.work.mkdir(parents=True, exist_ok=True)
        sc_path = self.work / "scenario.json"
        sc_path.write_text(dumps_json(self.scenario.to_dict()))
        for name, module, extra in self.planned_services():
            if self.runs_here(name):
                self.children.append(self._spawn(name, self.service_argv(name, module, extra, sc_path)))

    def child(self, name: str) -> Child:
        return next(c for c in self.children + self.routers if c.name == name)

    # ------------------------------------------------------------------ supervision
    def check(self) -> list[str]:
        """One non-blocking look at the children: names of those that newly died (reported by name).

        A dead world, monitor, operator or router makes the world save its record and stop.
        """
        world = self.child("world")
        died = []
        for c in self.children + self.routers:
            if c is world or c.reported or c.proc.poll() is None:
                continue
            if c.proc.returncode != 0 or c.name.startswith("router"):
                c.reported = True
                died.append(c.name)
                self.died.append(c.name)
                print(
                    f"pinswarm: process {c.name} (pid {c.proc.pid}) died with code {c.proc.returncode}; "
                    f"log {c.log_path}",
                    file=sys.stderr,
                )
                if not c.name.startswith("agent-") and not self.stopping:
                    self.stop_world()
        return died

    @property
    def running(self) -> bool:
        return self.child("world").proc.poll() is None

    def progress(self) -> int | None:
        """The ticks the world has completed, as it last noted them (None before its first note)."""
        try:
            return int((self.work / "world.progress").read_text())
        except (OSError, ValueError):
            return None

    def supervise(self, timeout: float | None = None, on_progress=None) -> tuple[int, list[str]]:
        """Wait for the world to finish; returns (world exit code, names of children that died).
        ``on_progress(ticks)`` is called with the world's completed ticks as they advance."""
        world = self.child("world")
        deadline = None if timeout is None else time.monotonic() + timeout
        while world.proc.poll() is None:
            self.check()
            if on_progress is not None and (done := self.progress()) is not None:
                on_progress(done)
            if deadline is not None and time.monotonic() > deadline:
                self.stop_world()
                deadline = None
            time.sleep(0.05)
        self.check()
        return world.proc.returncode, list(self.died)

    def stop_world(self) -> None:
        """Ask the world to save the record so far and exit (SIGTERM is its clean stop)."""
        self.stopping = True
        with contextlib.suppress(ProcessLookupError, StopIteration):  # StopIteration: not started yet
            self.child("world").proc.send_signal(signal.SIGTERM)

    def shutdown(self, grace: float = 5.0, recorder_wait: float = 120.0) -> None:
        """End every child by PID: services first, routers last; SIGKILL after ``grace`` seconds.

        After a run that ended by itself the recorder is first given ``recorder_wait`` seconds to end on
        its own (it ends once the world's ``done`` status and the rows queued before it are logged, and
        then writes the recording's footer): on a loaded machine that takes longer than ``grace``, and
        a recorder killed before it is done leaves a run.rrd without its footer."""
        recorder = next((c for c in self.children if c.name == "recorder"), None)
        world = next((c for c in self.children if c.name == "world"), None)
        if recorder is not None and world is not None and world.proc.poll() == 0 and not self.stopping:
            with contextlib.suppress(subprocess.TimeoutExpired):
                recorder.proc.wait(timeout=recorder_wait)
        for group in (self.children, self.routers):
            for c in group:
                if c.proc.poll() is None:
                    with contextlib.suppress(ProcessLookupError):
                        c.proc.send_signal(signal.SIGTERM)
            deadline = time.monotonic() + grace
            for c in group:
                left = max(0.0, deadline - time.monotonic())
                try:
                    c.proc.wait(timeout=left)
                except subprocess.TimeoutExpired:
                    with contextlib.suppress(ProcessLookupError):
                        c.proc.kill()
                    c.proc.wait(timeout=5)
        if self._own_credentials and self.credentials is not None:
            self.credentials.remove()

    @property
    def router_died(self) -> list[str]:
        """The routers among the processes that died (a run without its router is a failed run)."""
        return [d for d in self.died if d.startswith("router")]

    def pids(self) -> dict[str, int]:
        return {c.name: c.proc.pid for c in self.routers + self.children}

    def merge_exit_reports(self) -> dict[str, int]:
        """Fold every process's dropped-message count into OUT/run.json (``runtime.dropped_messages``)."""
        drops = {}
        for path in sorted(self.work.glob("*.exit.json")):
            report = json.loads(path.read_text())
            drops[report["service"]] = int(report["dropped"])
        run_json = self.out / "run.json"
        if run_json.exists():
            doc = json.loads(run_json.read_text())
            if doc.get("run_id", self.run_id) == self.run_id:  # not an earlier run's record (--force)
                doc.setdefault("runtime", {})["dropped_messages"] = drops
                atomic_write_text(run_json, dumps_json(doc))
        return drops

    def write_manifest(self) -> None:
        self.work.mkdir(parents=True, exist_ok=True)
        (self.work / "processes.json").write_text(
            json.dumps(
                {
                    "run": self.run_id,
                    "endpoints": [self.endpoint(i) for i in range(len(self.ports))],
                    "pids": self.pids(),
                },
                indent=1,
            )
        )
