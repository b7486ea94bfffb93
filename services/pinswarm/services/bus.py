"""Zenoh transport shared by every service process: a client session, blocking publishers, one inbox.

* Sessions are zenoh clients of a router on a configured endpoint (loopback by default); multicast
  scouting is off, so nothing leaves the configured links.
* Every publisher the barrier depends on uses ``CongestionControl.BLOCK`` (DROP lost 2-5 % of bursts).
* Incoming samples land in one thread-safe queue; ``pump`` decodes and validates them and hands them to
  the service's handler for their kind. A malformed, foreign or wrong-schema message is dropped, logged
  and counted (``drops``); it never raises out of ``pump``.
"""

from __future__ import annotations

import json
import logging
import queue
import time
from collections import Counter
from collections.abc import Callable

import zenoh

from pinswarm.protocol import Keys, ProtocolError, decode, encode

log = logging.getLogger("pinswarm.bus")
LIVELINESS = "<liveliness>"


def zenoh_config(mode: str, *, listen: list[str] = (), connect: list[str] = ()) -> zenoh.Config:
    """A zenoh config with scouting off and explicit endpoints only."""
    cfg: dict = {
        "mode": mode,
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
    }
    if listen:
        cfg["listen"] = {"endpoints": list(listen)}
    if connect:
        cfg["connect"] = {"endpoints": list(connect)}
    return zenoh.Config.from_json5(json.dumps(cfg))


def config_from_file(path: str, **endpoints) -> zenoh.Config:
    """Load a JSON5 zenoh config (see ``deploy/zenoh``) and override its endpoints."""
    cfg = zenoh.Config.from_file(path)
    if endpoints.get("listen"):
        cfg.insert_json5("listen/endpoints", json.dumps(list(endpoints["listen"])))
    if endpoints.get("connect"):
        cfg.insert_json5("connect/endpoints", json.dumps(list(endpoints["connect"])))
    return cfg


def session_config(
    mode: str,
    *,
    listen: list[str] = (),
    connect: list[str] = (),
    config_file: str | None = None,
    identity_file: str | None = None,
) -> zenoh.Config:
    """The config of a process's session: a template file or the built-in one, endpoints, and the
    credentials (and, for a router, the ACL) of its identity file (``pinswarm.services.credentials``)."""
    cfg = (
        config_from_file(config_file, listen=list(listen), connect=list(connect))
        if config_file
        else zenoh_config(mode, listen=listen, connect=connect)
    )
    if identity_file:
        from pinswarm.services.credentials import apply_identity

        apply_identity(cfg, identity_file)
    return cfg


class Bus:
    """One service's zenoh session with its publishers, subscriptions and validated inbox."""

    def __init__(
        self,
        service: str,
        run: str,
        connect: str,
        *,
        config_file: str | None = None,
        identity_file: str | None = None,
    ):
        self.service = service
        self.keys = Keys(run)
        self.run = run
        cfg = session_config(
            "client", connect=[connect], config_file=config_file, identity_file=identity_file
        )
        self.session = zenoh.open(cfg)
        self.inbox: queue.Queue = queue.Queue()
        self.drops: Counter = Counter()
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._subscribers: list = []
        self._handlers: dict[str, Callable[[dict, str], None]] = {}
        self._token = None

    @classmethod
    def for_service(cls, service: str, args) -> Bus:
        """The bus of a service process from its arguments (``pinswarm.services.common.base_parser``)."""
        return cls(
            service, args.run, args.connect, config_file=args.zenoh_config, identity_file=args.zenoh_identity
        )

    # -- publishing
    def publisher(self, key: str) -> zenoh.Publisher:
        pub = self._publishers.get(key)
        if pub is None:
            pub = self.session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK)
            self._publishers[key] = pub
        return pub

    def send(self, key: str, kind: str, tick: int, body: dict) -> None:
        self.publisher(key).put(encode(kind, self.run, tick, body))

    # -- receiving
    def on(self, kind: str, handler: Callable[[dict, str], None]) -> None:
        self._handlers[kind] = handler

    def subscribe(self, key_expr: str) -> None:
        inbox = self.inbox

        def callback(sample: zenoh.Sample) -> None:
            inbox.put((str(sample.key_expr), bytes(sample.payload)))

        self._subscribers.append(self.session.declare_subscriber(key_expr, callback))

    def watch_liveliness(self, key_expr: str, handler: Callable[[str, bool], None]) -> None:
        """Call ``handler(key, alive)`` (from ``pump``) when a liveliness token appears or goes."""
        inbox = self.inbox
        self._liveliness_handler = handler

        def callback(sample: zenoh.Sample) -> None:
            inbox.put((LIVELINESS, (str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT)))

        self._subscribers.append(
            self.session.liveliness().declare_subscriber(key_expr, callback, history=True)
        )

    def announce(self) -> None:
        """Declare this process's liveliness token (after its subscriptions: it is then ready)."""
        self._token = self.session.liveliness().declare_token(self.keys.alive(self.service))

    def pump(self, timeout: float) -> bool:
        """Handle one inbox message (waiting at most ``timeout`` s); False when none came."""
        try:
            key, payload = self.inbox.get(timeout=max(0.0, timeout))
        except queue.Empty:
            return False
        self.dispatch(key, payload)
        return True

    def pump_until_stop(self, timeout: float, stop) -> bool:
        """``pump`` for at most ``timeout`` s in 0.2 s slices, so that a stop (SIGTERM) is seen promptly."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.pump(0.2):
                return True
            if stop.requested:
                return False
        return False

    def dispatch(self, key: str, payload) -> None:
        if key == LIVELINESS:
            self._liveliness_handler(*payload)
            return
        try:
            msg = decode(payload, run=self.run, kinds=set(self._handlers))
            self._handlers[msg["kind"]](msg, key)
        except ProtocolError as exc:
            self.drops[str(exc).split(":")[0]] += 1
            log.warning("%s dropped a message on %s: %s", self.service, key, exc)

    def wait_until(
        self, done: Callable[[], bool], timeout: float, what: str, stopped: Callable[[], bool] = lambda: False
    ) -> bool:
        """Pump messages until ``done()`` (True) or ``stopped()`` (False); TimeoutError naming ``what``."""
        deadline = time.monotonic() + timeout
        while not done():
            if stopped():
                return False
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"{self.service}: timed out after {timeout:.1f} s waiting for {what}")
            self.pump(min(left, 0.2))
        return True

    @property
    def connected(self) -> bool:
        """True while the session has a router (a client whose router died has none)."""
        try:
            return bool(list(self.session.info.routers_zid()))
        except Exception:  # a closed session
            return False

    @property
    def dropped(self) -> int:
        return sum(self.drops.values())

    def close(self) -> None:
        try:
            if self._token is not None:
                self._token.undeclare()
            self.session.close()
        except Exception:  # closing a session whose router is gone must not mask the real outcome
            pass
