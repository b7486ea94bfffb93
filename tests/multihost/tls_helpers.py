"""Zenoh client sessions over TLS, with or without a certificate, for the multi-host security tests."""

from __future__ import annotations

import json
from pathlib import Path

import msgpack
import zenoh

from pinswarm.services.bus import zenoh_config
from pinswarm.services.certs import issue, make_ca, write_pair


def session(endpoint: str, tls: dict | None = None, user: str | None = None, password: str | None = None):
    """A client session on ``endpoint`` (TLS material ``tls`` as zenoh's ``transport.link.tls``)."""
    cfg = zenoh_config("client", connect=[endpoint])
    if tls is not None:
        cfg.insert_json5("transport/link/tls", json.dumps(tls))
    if user is not None:
        cfg.insert_json5("transport/auth/usrpwd", json.dumps({"user": user, "password": password}))
    return zenoh.open(cfg)


def refused(endpoint: str, tls: dict | None = None, user=None, password=None) -> str | None:
    """None if a session opened (it is closed again), else zenoh's refusal."""
    try:
        s = session(endpoint, tls, user, password)
    except Exception as exc:  # zenoh.ZError
        return str(exc)
    s.close()
    return None


def client_tls(ca_pem: Path, cert: Path | None = None, key: Path | None = None) -> dict:
    tls = {"root_ca_certificate": str(ca_pem), "verify_name_on_connect": True}
    if cert is not None:
        tls |= {"connect_certificate": str(cert), "connect_private_key": str(key), "enable_mtls": True}
    return tls


def foreign_identity(folder: Path, address: str) -> tuple[Path, Path]:
    """A certificate and key for CN router-a from a CA that is not the deployment's (an impostor's)."""
    ca, ca_key = make_ca("not the deployment's CA")
    cert, key = issue(ca, ca_key, "router-a", [address])
    return write_pair(folder, "impostor", cert, key)


def ticks_seen(seen: dict, ticks: tuple[int, ...]):
    """A subscriber callback counting the samples whose envelope's tick is one of ``ticks``."""

    def observe(sample) -> None:
        try:
            tick = msgpack.unpackb(bytes(sample.payload), raw=False, strict_map_key=False).get("tick")
        except Exception:
            return
        if tick in ticks:
            seen[tick] = seen.get(tick, 0) + 1

    return observe
