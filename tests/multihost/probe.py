"""Zenoh probes run inside a test's network namespace (``ip netns exec NS python probe.py ...``).

``refuse``: which sessions the TLS endpoint of another host's router admits (JSON: name -> refusal or null).
``forge``: with a stolen identity, replay a real command of another shard (must be refused by the router)
and one of its own shard (the positive control), both with envelope ticks no run reaches.
``observe``: count the samples of the run's command keys with the given envelope ticks, until a stop file.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from pinswarm.protocol import Keys, decode, encode  # noqa: E402
from pinswarm.services.bus import session_config  # noqa: E402
from tests.multihost.tls_helpers import client_tls, refused, session, ticks_seen  # noqa: E402


def refuse(args) -> dict:
    folder = Path(args.bundle)
    ca, cert, key = folder / "ca.pem", folder / "router.pem", folder / "router.key"
    user, pw = args.user, args.password
    plain = args.endpoint.replace("tls/", "tcp/")
    out = {
        "no_certificate": refused(args.endpoint, client_tls(ca), user, pw),
        "foreign_ca": refused(
            args.endpoint, client_tls(ca, Path(args.impostor_cert), Path(args.impostor_key)), user, pw
        ),
        "plaintext_client": refused(plain, None, user, pw),
        "valid": refused(args.endpoint, client_tls(ca, cert, key), user, pw),
    }
    try:  # a plaintext peer, as a stranger on the LAN would join
        import zenoh

        cfg = zenoh.Config.from_json5(
            json.dumps(
                {
                    "mode": "peer",
                    "connect": {"endpoints": [plain], "timeout_ms": 3000, "exit_on_failure": True},
                    "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
                }
            )
        )
        peer = zenoh.open(cfg)
        time.sleep(1.0)
        joined = bool(list(peer.info.routers_zid()) + list(peer.info.peers_zid()))
        peer.close()
        out["plaintext_peer"] = None if joined else "opened alone: no router or peer"
    except Exception as exc:
        out["plaintext_peer"] = str(exc)
    return out


def forge(args) -> dict:
    keys = Keys(args.run)
    s = session_config("client", connect=[args.connect], identity_file=args.identity)
    import zenoh

    sess = zenoh.open(s)
    captured: dict[int, bytes] = {}
    subs = [
        sess.declare_subscriber(keys.cmd(sh), lambda smp, sh=sh: captured.setdefault(sh, bytes(smp.payload)))
        for sh in (args.own, args.other)
    ]
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(captured) < 2:
        time.sleep(0.05)
    published = []
    for shard, tick in ((args.other, args.forged), (args.own, args.allowed)):
        if shard in captured:
            msg = decode(captured[shard])
            for _ in range(3):
                sess.put(keys.cmd(shard), encode("cmd", args.run, tick, msg["body"]))
            published.append(shard)
    time.sleep(1.0)
    for sub in subs:
        sub.undeclare()
    sess.close()
    return {"captured": sorted(captured), "published": published}


def observe(args) -> dict:
    keys = Keys(args.run)
    sess = session(args.connect) if args.identity is None else None
    if sess is None:
        import zenoh

        sess = zenoh.open(session_config("client", connect=[args.connect], identity_file=args.identity))
    seen: dict[int, int] = {}
    ticks = tuple(int(t) for t in args.ticks.split(","))
    sub = sess.declare_subscriber(keys.cmd("*"), ticks_seen(seen, ticks))
    Path(args.ready).write_text("ready")
    deadline = time.monotonic() + args.seconds
    while time.monotonic() < deadline and not Path(args.stop).exists():
        time.sleep(0.1)
    sub.undeclare()
    sess.close()
    return {str(t): seen.get(t, 0) for t in ticks}


def main() -> int:
    p = argparse.ArgumentParser()
    sub = p.add_subparsers(dest="what", required=True)
    r = sub.add_parser("refuse")
    for flag in ("--endpoint", "--bundle", "--user", "--password", "--impostor-cert", "--impostor-key"):
        r.add_argument(flag, required=True)
    f = sub.add_parser("forge")
    for flag in ("--identity", "--connect", "--run"):
        f.add_argument(flag, required=True)
    for flag in ("--own", "--other", "--allowed", "--forged"):
        f.add_argument(flag, type=int, required=True)
    o = sub.add_parser("observe")
    for flag in ("--connect", "--run", "--ticks", "--ready", "--stop"):
        o.add_argument(flag, required=True)
    o.add_argument("--identity", default=None)
    o.add_argument("--seconds", type=float, default=300)
    args = p.parse_args()
    print(json.dumps({"refuse": refuse, "forge": forge, "observe": observe}[args.what](args)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
