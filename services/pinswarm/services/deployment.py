"""The deployment file: which hosts a run spans, their zenoh routers, and what runs where (TOML).

```toml
run_id = "demo-1"            # every host uses it: it namespaces the run's keys
agents_per_process = 1       # K: agent shard s holds agents [s*K, (s+1)*K)
start_timeout = 60           # s: how long the hosts wait for each other before it is an error
certs = "certs"              # what `pinswarm deploy certs` writes (relative to this file; the default)

[hosts.control]
router = "tls/10.0.0.1:7447" # this host's router listens here; the others connect to it
services = ["world", "monitor", "operators", "recorder"]

[hosts.a]
router = "tls/10.0.0.2:7447"
shards = 5                   # a count: the next 5 shards not given by ranges, in host order

[hosts.b]
router = "tls/10.0.0.3:7447"
shard_ranges = ["5-9"]       # explicit shards (inclusive ranges)
```

Links between hosts are TLS with mutual authentication (``tls/`` endpoints, :mod:`pinswarm.services.certs`);
plaintext ``tcp/`` endpoints are accepted only on loopback addresses (several "hosts" on one machine).

:func:`load_deployment` validates the file alone (a :class:`DeploymentError` names the field);
:func:`assign_shards` maps the scenario's shards to hosts and checks every shard runs exactly once.
The world, the monitor and the operators run on one host, the *world host*: it coordinates the start and
reports the run. The routers form a star: every other host's router connects to the world host's.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from pinswarm.protocol import check_run_id

SERVICES = ("world", "monitor", "operators", "recorder")
CONTROL = ("world", "monitor", "operators")  # always together, on the world host
_ENDPOINT = re.compile(r"^(tcp|tls)/(\d{1,3}(?:\.\d{1,3}){3}|[A-Za-z0-9][A-Za-z0-9.-]*):(\d{1,5})$")
_HOST_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,62}$")
_RANGE = re.compile(r"^\s*(\d+)\s*(?:-\s*(\d+)\s*)?$")


class DeploymentError(ValueError):
    """A bad deployment file; ``field`` is the dotted path of what is wrong."""

    def __init__(self, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.field = field


@dataclass(frozen=True)
class Host:
    name: str
    router: str  # tls/ADDRESS:PORT (or tcp/ on loopback), where this host's router listens
    services: tuple[str, ...] = ()
    shard_count: int = 0
    shard_ranges: tuple[tuple[int, int], ...] = ()  # inclusive

    @property
    def protocol(self) -> str:
        return self.router.split("/", 1)[0]

    @property
    def address(self) -> str:
        return self.router.split("/", 1)[1].rsplit(":", 1)[0]

    @property
    def port(self) -> int:
        return int(self.router.rsplit(":", 1)[1])


@dataclass(frozen=True)
class Deployment:
    run_id: str
    hosts: dict[str, Host]
    agents_per_process: int = 1
    start_timeout: float = 60.0
    source: str = ""
    certs: Path | None = None  # the folder of `pinswarm deploy certs` (host h reads certs/h/)
    world_host: str = field(init=False, default="")

    def __post_init__(self):
        world = [h.name for h in self.hosts.values() if "world" in h.services]
        object.__setattr__(self, "world_host", world[0])

    def host(self, name: str) -> Host:
        if name not in self.hosts:
            raise DeploymentError(
                "--host", f"no host {name!r} in the deployment (hosts: {', '.join(self.hosts)})"
            )
        return self.hosts[name]


def _endpoint(value, where: str) -> str:
    if not isinstance(value, str) or not (m := _ENDPOINT.match(value)):
        raise DeploymentError(where, f"must be a zenoh endpoint tls/ADDRESS:PORT, got {value!r}")
    if not 0 < int(m.group(3)) < 65536:
        raise DeploymentError(where, f"port must be 1..65535, got {m.group(3)}")
    if m.group(1) == "tcp" and not is_loopback(m.group(2)):
        raise DeploymentError(
            where,
            f"links between hosts must be TLS: write tls/{m.group(2)}:{m.group(3)} (plaintext tcp/ only on "
            "loopback addresses), and make the certificates with `pinswarm deploy certs`",
        )
    return value


def is_loopback(address: str) -> bool:
    """True for 127.0.0.0/8, ::1 and localhost (a link that never leaves the machine)."""
    import ipaddress

    if address == "localhost":
        return True
    try:
        return ipaddress.ip_address(address).is_loopback
    except ValueError:
        return False


def _ranges(value, where: str) -> tuple[tuple[int, int], ...]:
    if not isinstance(value, list) or not value:
        raise DeploymentError(where, 'must be a non-empty list of shard ranges like ["0-4", "7"]')
    out = []
    for i, item in enumerate(value):
        m = _RANGE.match(item) if isinstance(item, str) else None
        if isinstance(item, int) and not isinstance(item, bool) and item >= 0:
            out.append((item, item))
            continue
        if not m:
            raise DeploymentError(f"{where}[{i}]", f'must be "FIRST-LAST" or a shard number, got {item!r}')
        lo, hi = int(m.group(1)), int(m.group(2) or m.group(1))
        if hi < lo:
            raise DeploymentError(f"{where}[{i}]", f"range ends before it starts: {item!r}")
        out.append((lo, hi))
    return tuple(out)


def _host(name: str, doc, where: str) -> Host:
    if not _HOST_NAME.match(name):
        raise DeploymentError(where, "a host name is letters, digits, '-' and '_' (at most 63)")
    if not isinstance(doc, dict):
        raise DeploymentError(where, "must be a table")
    unknown = sorted(set(doc) - {"router", "services", "shards", "shard_ranges"})
    if unknown:
        raise DeploymentError(
            f"{where}.{unknown[0]}", "unknown field (router, services, shards, shard_ranges)"
        )
    if "router" not in doc:
        raise DeploymentError(f"{where}.router", "missing: the endpoint this host's router listens on")
    router = _endpoint(doc["router"], f"{where}.router")
    services = doc.get("services", [])
    if not isinstance(services, list) or any(s not in SERVICES for s in services):
        raise DeploymentError(
            f"{where}.services", f"must be a list of {', '.join(SERVICES)}; got {services!r}"
        )
    if len(set(services)) != len(services):
        raise DeploymentError(f"{where}.services", f"repeats a service: {services!r}")
    count = doc.get("shards", 0)
    if isinstance(count, bool) or not isinstance(count, int) or count < 0:
        raise DeploymentError(f"{where}.shards", f"must be a count >= 0, got {count!r}")
    ranges = _ranges(doc["shard_ranges"], f"{where}.shard_ranges") if "shard_ranges" in doc else ()
    return Host(name, router, tuple(services), count, ranges)


def parse_deployment(doc: dict, source: str = "") -> Deployment:
    """A validated :class:`Deployment` from the parsed TOML document."""
    fields = {"run_id", "agents_per_process", "start_timeout", "certs", "hosts"}
    unknown = sorted(set(doc) - fields)
    if unknown:
        raise DeploymentError(unknown[0], f"unknown field ({', '.join(sorted(fields))})")
    if "run_id" not in doc:
        raise DeploymentError("run_id", "missing: every host of the run uses the same run id")
    try:
        run_id = check_run_id(doc["run_id"]) if isinstance(doc["run_id"], str) else None
    except ValueError as exc:
        raise DeploymentError("run_id", str(exc)) from None
    if run_id is None:
        raise DeploymentError("run_id", f"must be a string, got {doc['run_id']!r}")
    k = doc.get("agents_per_process", 1)
    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise DeploymentError("agents_per_process", f"must be an integer >= 1, got {k!r}")
    timeout = doc.get("start_timeout", 60.0)
    if isinstance(timeout, bool) or not isinstance(timeout, int | float) or not 0 < timeout <= 3600:
        raise DeploymentError("start_timeout", f"must be seconds in (0, 3600], got {timeout!r}")
    hosts_doc = doc.get("hosts")
    if not isinstance(hosts_doc, dict) or not hosts_doc:
        raise DeploymentError("hosts", "must be a table of at least one [hosts.NAME]")
    hosts = {name: _host(name, h, f"hosts.{name}") for name, h in hosts_doc.items()}
    routers: dict[str, str] = {}
    for h in hosts.values():
        if h.router in routers:
            raise DeploymentError(f"hosts.{h.name}.router", f"same endpoint as host {routers[h.router]}")
        routers[h.router] = h.name
    for service in SERVICES:
        where = [h.name for h in hosts.values() if service in h.services]
        if len(where) > 1:
            raise DeploymentError(f"hosts.{where[1]}.services", f"{service} already runs on host {where[0]}")
        if not where and service != "recorder":
            raise DeploymentError("hosts", f"no host runs the {service} (services = [...{service!r}...])")
    world = next(h for h in hosts.values() if "world" in h.services)
    for h in hosts.values():
        for service in CONTROL:
            if service in h.services and h is not world:
                raise DeploymentError(
                    f"hosts.{h.name}.services",
                    f"{service} must run with the world, on host {world.name} (the world host)",
                )
    certs = doc.get("certs")
    if certs is not None and (not isinstance(certs, str) or not certs.strip()):
        raise DeploymentError("certs", f"must be the path of a folder, got {certs!r}")
    protocols = {h.protocol for h in hosts.values()}
    if len(protocols) > 1:
        raise DeploymentError("hosts", "every router endpoint must use the same protocol (tls/ or tcp/)")
    base = Path(source).parent if source else Path.cwd()
    return Deployment(run_id, hosts, k, float(timeout), source, (base / (certs or "certs")).resolve())


def load_deployment(path: str | Path) -> Deployment:
    """Read and validate a deployment file (TOML)."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise DeploymentError("--deploy", f"cannot read {p}: {exc.strerror or exc}") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DeploymentError("--deploy", f"{p} is not valid TOML: {exc}") from None
    return parse_deployment(doc, str(p))


def assign_shards(dep: Deployment, n_shards: int) -> dict[str, list[int]]:
    """Host name -> its agent shards: explicit ranges first, then counts fill the rest in host order.

    Every shard ``0 .. n_shards-1`` must run on exactly one host.
    """
    owner: dict[int, str] = {}
    out: dict[str, list[int]] = {name: [] for name in dep.hosts}
    for h in dep.hosts.values():
        for i, (lo, hi) in enumerate(h.shard_ranges):
            where = f"hosts.{h.name}.shard_ranges[{i}]"
            if hi >= n_shards:
                raise DeploymentError(
                    where, f"shard {hi} does not exist (the scenario has {n_shards} shards)"
                )
            for s in range(lo, hi + 1):
                if s in owner:
                    raise DeploymentError(where, f"shard {s} is already on host {owner[s]}")
                owner[s] = h.name
                out[h.name].append(s)
    free = [s for s in range(n_shards) if s not in owner]
    for h in dep.hosts.values():
        if h.shard_count > len(free):
            raise DeploymentError(
                f"hosts.{h.name}.shards",
                f"{h.shard_count} shards asked, {len(free)} left (the scenario has {n_shards} shards)",
            )
        out[h.name] += free[: h.shard_count]
        free = free[h.shard_count :]
    if free:
        raise DeploymentError(
            "hosts", f"shards {free[0]}..{free[-1]} run nowhere (the scenario has {n_shards} shards)"
        )
    return {name: sorted(s) for name, s in out.items()}
