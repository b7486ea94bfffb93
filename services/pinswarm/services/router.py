"""Router service: a zenoh session in router mode on explicit endpoints (loopback by default).

``python -m pinswarm.services.router --listen tcp/127.0.0.1:7447 [--connect tcp/127.0.0.1:7448]``
A second router given ``--connect`` links two "hosts" (docs/model.md §1). Runs until SIGTERM / SIGINT.
With ``--zenoh-identity`` it accepts only sessions that authenticate, and enforces the ACL of that file.
"""

from __future__ import annotations

import argparse
import sys
import time

import zenoh

from pinswarm.services.bus import session_config
from pinswarm.services.common import Stop


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="pinswarm zenoh router")
    p.add_argument("--listen", action="append", required=True, help="endpoint to listen on (repeatable)")
    p.add_argument("--connect", action="append", default=[], help="another router to link to (repeatable)")
    p.add_argument("--zenoh-config", default=None, help="JSON5 zenoh config (endpoints overridden)")
    p.add_argument(
        "--zenoh-identity",
        default=None,
        help="0600 JSON file: the user/password dictionary and the ACL to enforce",
    )
    args = p.parse_args(argv)
    stop = Stop()
    cfg = session_config(
        "router",
        listen=args.listen,
        connect=args.connect,
        config_file=args.zenoh_config,
        identity_file=args.zenoh_identity,
    )
    session = zenoh.open(cfg)
    print(f"router listening on {', '.join(args.listen)}", flush=True)
    try:
        while not stop.requested:
            time.sleep(0.1)
    finally:
        session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
