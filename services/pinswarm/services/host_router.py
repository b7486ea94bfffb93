"""A deployment host's zenoh router: mutual TLS to the other hosts, a loopback listener for its own
services, user/password authentication and an ACL spanning the hosts (docs/threat-model.md).

Used for one run by ``pinswarm up --deploy`` (:class:`~pinswarm.services.host_launch.HostLauncher`; the
principals are the run's services, the ACL's run segment its run id) and for every mission of
``pinswarm serve --deploy`` (:mod:`pinswarm.services.shard_host`; one principal per service a mission
may have, run segment ``*``).

The router listens on the host's endpoint (``tls/`` between hosts, or ``tcp/`` on loopback) and, with
TLS, on ``tcp/127.0.0.1:<free port>`` for the host's own services; every host but the world host dials
the world host's router. Its ACL holds each local principal to its keys and each linked router (by its
certificate's common name, or on loopback by user name / ZID) to the keys of the principals behind it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from pinswarm.services.certs import BundleError, HostBundle, load_host_bundle
from pinswarm.services.credentials import ZenohCredentials, peer_router
from pinswarm.services.deployment import Deployment, DeploymentError, is_loopback
from pinswarm.services.launcher import DEPLOY, free_port


@dataclass
class HostRouter:
    deployment: Deployment
    host_name: str
    principals_by_host: dict[str, set[str]]  # host -> the principals whose sessions its router admits
    run: str  # the ACL's run segment: a run id, or "*" for a gateway's router
    bundle: HostBundle = field(init=False)
    credentials: ZenohCredentials | None = field(init=False, default=None)
    local_port: int | None = field(init=False, default=None)

    def __post_init__(self):
        self.host = self.deployment.host(self.host_name)
        self.is_world_host = self.host_name == self.deployment.world_host
        try:
            self.bundle = load_host_bundle(self.deployment.certs, self.host_name)
        except BundleError as exc:
            raise DeploymentError("certs", str(exc)) from None
        if not self.tls and not is_loopback(self.host.address):  # deployment.py refuses it; a backstop
            raise DeploymentError(f"hosts.{self.host_name}.router", "plaintext between hosts")

    @property
    def tls(self) -> bool:
        """True when the links between hosts are TLS (``tls/`` endpoints; ``tcp/`` only on loopback)."""
        return self.host.protocol == "tls"

    @property
    def endpoint(self) -> str:
        """Where this host's own processes connect: the loopback listener (or, on loopback, the endpoint)."""
        return f"tcp/127.0.0.1:{self.local_port}" if self.local_port else self.host.router

    def peers(self) -> list[dict]:
        """The linked routers this router trusts, each with the keys it may write: on the world host,
        every other host's router (its host's principals); elsewhere, the world host's router (the
        principals of every other host, whose traffic it forwards)."""
        dep, hub = self.deployment, self.deployment.world_host
        out = []
        for h in [h for h in dep.hosts if h != hub] if self.is_world_host else [hub]:
            if self.is_world_host:
                behind = self.principals_by_host[h]
            else:
                behind = set().union(*(n for o, n in self.principals_by_host.items() if o != self.host_name))
            if self.tls:
                subject = {"cert_common_names": [f"router-{h}"]}
            elif self.is_world_host:  # plaintext on loopback: the dialler by its user name
                subject = {"usernames": [f"router-{h}"]}
            else:  # ... and the world host's router, dialled on loopback, by its ZID
                subject = {"zids": [self.bundle.world_router_id]}
            out.append(peer_router(f"router-{h}", sorted(behind), self.run, **subject))
        return out

    def argv(self) -> list[str]:
        """Draw this host's credentials, write the router's identity file; its command (``python -m``)."""
        self.local_port = free_port() if self.tls else None
        mine = sorted(self.principals_by_host[self.host_name]) + ["launcher"]
        self.credentials = ZenohCredentials(mine, run=self.run, passwords=dict(self.bundle.dialled_by))
        identity = self.credentials.host_router_identity(
            self.bundle.user,
            self.bundle.password,
            self.peers(),
            tls=self.bundle.tls if self.tls else None,
            zid=self.bundle.zid,
        )
        argv = ["pinswarm.services.router", "--listen", self.host.router]
        if self.local_port:
            argv += ["--listen", self.endpoint]
        argv += ["--zenoh-config", str(DEPLOY / "router.json5"), "--zenoh-identity", str(identity)]
        if not self.is_world_host:
            argv += ["--connect", self.deployment.hosts[self.deployment.world_host].router]
        return argv

    def wait_listening(self, alive) -> None:
        """Until both listeners accept (bounded by ``start_timeout``, 15..60 s); TimeoutError otherwise."""
        from pinswarm.services.host_launch import wait_endpoint

        bound = max(15.0, min(60.0, self.deployment.start_timeout))
        wait_endpoint(self.host.address, self.host.port, bound, alive)
        if self.local_port:
            wait_endpoint("127.0.0.1", self.local_port, bound, alive)
