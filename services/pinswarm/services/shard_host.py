"""Missions across hosts (``pinswarm serve --deploy FILE``): the gateway on the world host, shard hosts.

- On the world host, ``pinswarm serve --deploy FILE`` starts the host's router (:class:`HostRouter`:
  mutual TLS to the other hosts, a loopback listener, one ACL for every mission to come, run segment
  ``*``) and the gateway. For each mission it announces the mission on ``pinswarm/<mission>/mission``
  (only the gateway may write it) and starts the world, monitor, operators (and the world host's shards);
  the world waits at most ``start_timeout`` for the other hosts' shards, as ``pinswarm up --deploy``.
- On every other host, ``pinswarm serve --deploy FILE --host NAME`` runs a :class:`ShardHost`: its router
  dials the world host's; it listens for announcements and starts that host's agent shards of each
  mission; they end when the mission's world leaves. Runs until SIGTERM / SIGINT.

A deployment's shards are fixed by the file (counts plus ranges), so a mission must have that many
shards at the file's ``agents_per_process`` (the gateway answers 422 otherwise); the shard map, and with
it the routers' ACLs, are known before any mission exists.
"""

from __future__ import annotations

import contextlib
import json
import queue
from pathlib import Path

from pinswarm.services.deployment import Deployment, DeploymentError, assign_shards

OPERATOR_BOUND = 64  # the gateway's bound on one mission's processes (pinswarm.gateway.limits)


def mission_key(run: str) -> str:
    return f"pinswarm/{run}/mission"


def deployment_shards(dep: Deployment) -> tuple[int, dict[str, list[int]]]:
    """The number of shards a deployment holds (counts plus ranges) and host -> its shards."""
    n = sum(h.shard_count for h in dep.hosts.values())
    n += len({s for h in dep.hosts.values() for lo, hi in h.shard_ranges for s in range(lo, hi + 1)})
    if n == 0:
        raise DeploymentError("hosts", "no host runs agent shards (shards = N or shard_ranges)")
    return n, assign_shards(dep, n)


def serve_principals(dep: Deployment) -> dict[str, set[str]]:
    """Host -> the principals of every mission its router admits (``serve --deploy``)."""
    _, shards = deployment_shards(dep)
    out = {h: {f"agent-{s}" for s in shards[h]} for h in dep.hosts}
    out[dep.world_host] |= {"world", "monitor", "recorder", "gateway"}
    out[dep.world_host] |= {f"operator-{o}" for o in range(OPERATOR_BOUND)}
    return out


def announcement(run: str, scenario: dict, tick_timeout: float) -> bytes:
    from pinswarm.record import dumps_json

    return dumps_json({"run": run, "scenario": scenario, "tick_timeout": tick_timeout}).encode()


class ShardHost:
    """One non-world host of ``serve --deploy``: its router, and its shards of every announced mission."""

    def __init__(self, dep: Deployment, host_name: str, data_dir: Path):
        from pinswarm.services.host_router import HostRouter

        if host_name == dep.world_host:
            raise DeploymentError("--host", f"{host_name} is the world host: it runs the gateway")
        self.dep, self.host_name, self.data_dir = dep, host_name, Path(data_dir)
        self.n_shards, shards = deployment_shards(dep)
        self.mine = {f"agent-{s}" for s in shards[host_name]}
        self.router = HostRouter(dep, host_name, serve_principals(dep), "*")
        self.inbox: queue.Queue = queue.Queue()
        self.missions: dict = {}  # run -> Launcher of this host's shards
        self.dropped = 0

    def start_mission(self, payload: bytes) -> str:
        """Start this host's shards of an announced mission; a line saying what was done."""
        from pinswarm.protocol import check_run_id
        from pinswarm.scenario import parse_scenario
        from pinswarm.services.common import shard_ids
        from pinswarm.services.launcher import Launcher

        doc = json.loads(payload)
        run = check_run_id(doc["run"])
        if run in self.missions:
            return f"mission {run}: already running here"
        sc = parse_scenario(doc["scenario"], source=f"mission {run}")
        n = len(shard_ids(sc.n_agents, self.dep.agents_per_process))
        if n != self.n_shards:
            raise ValueError(f"mission {run}: {n} shards, the deployment holds {self.n_shards}")
        launcher = Launcher(
            sc,
            self.data_dir / run,
            agents_per_process=self.dep.agents_per_process,
            router_endpoint=self.router.endpoint,
            run_id=run,
            tick_timeout=float(doc.get("tick_timeout", 10.0)),
            credentials=self.router.credentials,
        )
        launcher.remote_services = frozenset(
            n for n, _, _ in launcher.planned_services() if n not in self.mine
        )
        launcher.start_routers()
        launcher.start_services()
        self.missions[run] = launcher
        return f"mission {run}: started {', '.join(sorted(self.mine))}"

    def reap(self) -> None:
        for run, launcher in list(self.missions.items()):
            if all(c.proc.poll() is not None for c in launcher.children):
                launcher.shutdown()
                died = [c.name for c in launcher.children if c.proc.returncode not in (0, None)]
                print(
                    f"mission {run}: shards ended" + (f" (died: {', '.join(died)})" if died else ""),
                    flush=True,
                )
                del self.missions[run]

    def serve(self, stop) -> int:
        """Until ``stop.requested`` (or the router dies): 0, or 1 if the router could not start or died."""
        import zenoh

        from pinswarm.services.bus import session_config
        from pinswarm.services.launcher import end_process, start_router_process

        self.data_dir.mkdir(parents=True, exist_ok=True)
        router = start_router_process(self.router.argv(), self.data_dir / "router.log")
        session = sub = None
        code = 0
        try:
            self.router.wait_listening(alive=lambda: router.poll() is None)
            identity = self.router.credentials.identity("launcher")
            session = zenoh.open(
                session_config("client", connect=[self.router.endpoint], identity_file=identity)
            )
            inbox = self.inbox
            sub = session.declare_subscriber(mission_key("*"), lambda s: inbox.put(bytes(s.payload)))
            print(
                f"pinswarm serve: host {self.host_name} of {self.dep.source}: router {self.host.router}, "
                f"shards {sorted(self.mine)} of every mission (links between hosts: "
                f"{'mutual TLS' if self.router.tls else 'loopback tcp, no TLS'})",
                flush=True,
            )
            while not stop.requested:
                if router.poll() is not None:
                    print(f"pinswarm serve: host {self.host_name}: the router died; see its log", flush=True)
                    code = 1
                    break
                try:
                    payload = self.inbox.get(timeout=0.2)
                except queue.Empty:
                    payload = None
                if payload is not None:
                    try:
                        print(self.start_mission(payload), flush=True)
                    except Exception as exc:  # a bad announcement is logged and counted, never fatal
                        self.dropped += 1
                        print(f"pinswarm serve: dropped a mission announcement: {exc}", flush=True)
                self.reap()
        except TimeoutError as exc:
            print(f"pinswarm serve: host {self.host_name}: {exc}", flush=True)
            code = 1
        finally:
            for launcher in self.missions.values():
                launcher.shutdown()
            with contextlib.suppress(Exception):
                if sub is not None:
                    sub.undeclare()
                if session is not None:
                    session.close()
            end_process(router)
            if self.router.credentials is not None:
                self.router.credentials.remove()
        return code

    @property
    def host(self):
        return self.dep.hosts[self.host_name]
