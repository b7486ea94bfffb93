"""One host's share of a multi-host run (``pinswarm up SCENARIO --deploy FILE --host NAME``).

The host starts its router (listening on its endpoint from the deployment file; every host but the world
host connects it to the world host's router) and the services the file puts there. Then:

Security (docs/threat-model.md, "Several hosts"): the router's ``tls/`` endpoint, the only one that leaves
the host, is mutual TLS with the host's certificate from the bundle of ``pinswarm deploy certs``
(:mod:`pinswarm.services.certs`); the host's own services connect to a second, loopback-only ``tcp/``
listener of the same router. Every session authenticates (user/password): the services with identity files
drawn per run on this host, exactly as ``pinswarm up`` (:mod:`pinswarm.services.credentials`), the router
that dials the world host's with its password from the bundle. The router's ACL holds each local service
to its own keys and each linked router to the keys of the principals behind it (known by its
certificate's common name): host ``a``'s router may write only host ``a``'s agents' commands and tokens.

- the world host waits (at most ``start_timeout``) until every service of every host has declared its
  liveliness token, names the hosts whose services are missing if some never come, and otherwise
  supervises the run as ``pinswarm up`` does (a host that dies mid-run is shards the world fails over);
- any other host waits (at most ``start_timeout``) for the world's token, then supervises its own
  processes until they end (the agents stop when the world leaves).

Every wait is bounded; every child is ended by PID (see :class:`~pinswarm.services.launcher.Launcher`).
"""

from __future__ import annotations

import socket
import sys
import threading
import time
from dataclasses import dataclass, field

from pinswarm.protocol import Keys
from pinswarm.services.certs import HostBundle
from pinswarm.services.deployment import Deployment, assign_shards
from pinswarm.services.launcher import Launcher


def wait_endpoint(address: str, port: int, timeout: float = 15.0, alive=lambda: True) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and alive():
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            s.settimeout(0.2)
            if s.connect_ex((address, port)) == 0:
                return
        time.sleep(0.05)
    raise TimeoutError(
        f"router on {address}:{port} did not start within {timeout:g} s (or exited: see its log)"
    )


class AliveWatch:
    """The run's liveliness tokens seen through this host's router (service names, live set)."""

    def __init__(self, endpoint: str, run_id: str, identity_file=None):
        import zenoh

        from pinswarm.services.bus import session_config

        self.keys = Keys(run_id)
        self.alive: set[str] = set()
        self.lock = threading.Lock()
        self.session = zenoh.open(session_config("client", connect=[endpoint], identity_file=identity_file))
        self.sub = self.session.liveliness().declare_subscriber(
            self.keys.alive(Keys.ANY), self._on, history=True
        )

    def _on(self, sample) -> None:
        import zenoh

        name = str(sample.key_expr).rsplit("/", 1)[-1]
        with self.lock:
            if sample.kind == zenoh.SampleKind.PUT:
                self.alive.add(name)
            else:
                self.alive.discard(name)

    def wait_for(self, names: set[str], timeout: float, abort=lambda: False) -> set[str]:
        """Wait until every name is alive (at most ``timeout`` s); the names still missing."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not abort():
            with self.lock:
                missing = names - self.alive
            if not missing:
                return set()
            time.sleep(0.1)
        with self.lock:
            return names - self.alive

    def close(self) -> None:
        self.sub.undeclare()
        self.session.close()


@dataclass
class HostLauncher(Launcher):
    deployment: Deployment | None = None
    host_name: str = ""
    shards_by_host: dict[str, list[int]] = field(default_factory=dict)
    watch: AliveWatch | None = None
    bundle: HostBundle | None = None

    def __post_init__(self):
        dep = self.deployment
        self.host = dep.host(self.host_name)
        self.run_id = dep.run_id
        self.agents_per_process = dep.agents_per_process
        self.rerun = any("recorder" in h.services for h in dep.hosts.values())
        super().__post_init__()
        from pinswarm.services.common import shard_ids
        from pinswarm.services.host_router import HostRouter

        n_shards = len(shard_ids(self.scenario.n_agents, dep.agents_per_process))
        self.shards_by_host = assign_shards(dep, n_shards)
        self.is_world_host = self.host_name == dep.world_host
        self.router = HostRouter(dep, self.host_name, self.expected_by_host(), self.run_id)
        self.bundle = self.router.bundle

    @property
    def tls(self) -> bool:
        return self.router.tls

    # ------------------------------------------------------------------ processes
    def endpoint(self, which: int = 0) -> str:
        """Where this host's own processes connect: the router's loopback listener."""
        return self.router.endpoint

    def runs_here(self, name: str) -> bool:
        return name in self.expected_by_host()[self.host_name]

    def service_endpoint(self, name: str) -> str:
        return self.endpoint()

    def world_args(self) -> list[str]:
        # The launcher names the missing hosts first; the world's own bound is a backstop.
        return ["--start-timeout", str(self.deployment.start_timeout + 30)]

    def start_routers(self) -> None:
        argv = self.router.argv()
        self.credentials, self._own_credentials = self.router.credentials, True
        self.ports = [self.router.local_port or self.host.port]
        router = self._spawn("router-0", argv)
        self.routers.append(router)
        self.router.wait_listening(alive=lambda: router.proc.poll() is None)

    def open_watch(self) -> AliveWatch:
        self.watch = AliveWatch(self.endpoint(), self.run_id, self.credentials.identity("launcher"))
        return self.watch

    # ------------------------------------------------------------------ coordination
    def expected_by_host(self) -> dict[str, set[str]]:
        """Host -> the service names (liveliness tokens) it must bring up."""
        out: dict[str, set[str]] = {}
        for name, h in self.deployment.hosts.items():
            names = {f"agent-{s}" for s in self.shards_by_host[name]}
            if "world" in h.services:
                names.add("world")
            if "monitor" in h.services:
                names.add("monitor")
            if "operators" in h.services:
                names |= {f"operator-{op}" for op in range(self.scenario.operators)}
            if "recorder" in h.services:
                names.add("recorder")
            out[name] = names
        return out

    def wait_for_hosts(self, watch: AliveWatch) -> str | None:
        """Bounded wait for the other hosts; an error message naming the missing ones, or None."""
        expected = self.expected_by_host()
        error = self._wait_for_hosts(watch, expected)
        dead = [c.name for c in self.children + self.routers if c.proc.poll() not in (None, 0)]
        if error is not None and dead:
            return f"{error} (processes of this host that died while starting: {', '.join(dead)})"
        return error

    def _wait_for_hosts(self, watch: AliveWatch, expected: dict[str, set[str]]) -> str | None:
        if self.is_world_host:
            everything = set().union(*expected.values())
            # the world's token means it is ready; agents etc. declare theirs once subscribed
            missing = watch.wait_for(everything, self.deployment.start_timeout, self._own_child_died)
            if not missing:
                return None
            late = {h: sorted(n & missing) for h, n in expected.items() if n & missing}
            return (
                "; ".join(
                    f"host {h} ({self.deployment.hosts[h].router}): {', '.join(names)} not up"
                    for h, names in late.items()
                )
                + f" after {self.deployment.start_timeout:g} s"
            )
        missing = watch.wait_for({"world"}, self.deployment.start_timeout, self._own_child_died)
        if missing:
            world = self.deployment.world_host
            return (
                f"the world host {world} ({self.deployment.hosts[world].router}) did not come up within "
                f"{self.deployment.start_timeout:g} s"
            )
        return None

    def _own_child_died(self) -> bool:
        return any(c.proc.poll() is not None and c.proc.returncode != 0 for c in self.children + self.routers)

    def supervise_share(self, grace: float) -> list[str]:
        """A host without the world: wait until its services end (bounded: ``grace`` s once the world has
        gone); names of the children that died."""
        world_gone_at = None
        watch_deadline = None
        while any(c.proc.poll() is None for c in self.children):
            for c in self.children + self.routers:
                if not c.reported and c.proc.poll() is not None and c.proc.returncode != 0:
                    c.reported = True
                    self.died.append(c.name)
                    print(
                        f"pinswarm: process {c.name} (pid {c.proc.pid}) died with code {c.proc.returncode}; "
                        f"log {c.log_path}",
                        file=sys.stderr,
                    )
            if self.watch is not None and "world" not in self.watch.alive and world_gone_at is None:
                world_gone_at = time.monotonic()
                watch_deadline = world_gone_at + grace
            if self.stopping:  # SIGTERM / SIGINT: the shutdown ends the services
                break
            if watch_deadline is not None and time.monotonic() > watch_deadline:
                print(
                    f"pinswarm: services still up {grace:g} s after the world left; ending them",
                    file=sys.stderr,
                )
                break
            time.sleep(0.1)
        return list(self.died)
