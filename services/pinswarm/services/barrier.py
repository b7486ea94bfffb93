"""The bare zenoh barrier, the yardstick of the distributed tick (issue 7): a driver publishes a tick
and N replier processes answer it; the driver waits for all N before the next tick. Same transport
settings as the runtime (client sessions through one router, CongestionControl.BLOCK, one inbox queue).

``python -m pinswarm.services.barrier driver|replier --connect tcp/127.0.0.1:P --run R ...``
"""

from __future__ import annotations

import argparse
import json
import queue
import sys
import time

import zenoh

from pinswarm.services.bus import zenoh_config


def _session(connect: str):
    return zenoh.open(zenoh_config("client", connect=[connect]))


def replier(args) -> int:
    s = _session(args.connect)
    pub = s.declare_publisher(
        f"barrier/{args.run}/reply/{args.index}", congestion_control=zenoh.CongestionControl.BLOCK
    )
    inbox: queue.Queue = queue.Queue()
    sub = s.declare_subscriber(f"barrier/{args.run}/tick", lambda smp: inbox.put(bytes(smp.payload)))
    token = s.liveliness().declare_token(f"barrier/{args.run}/alive/{args.index}")
    try:
        while True:
            try:
                m = inbox.get(timeout=60)
            except queue.Empty:
                return 1
            if m == b"stop":
                return 0
            pub.put(m)
    finally:
        del sub, token
        s.close()


def driver(args) -> int:
    s = _session(args.connect)
    inbox: queue.Queue = queue.Queue()
    alive: queue.Queue = queue.Queue()
    sub = s.declare_subscriber(f"barrier/{args.run}/reply/*", lambda smp: inbox.put(bytes(smp.payload)))
    lsub = s.liveliness().declare_subscriber(
        f"barrier/{args.run}/alive/*", lambda smp: alive.put(1), history=True
    )
    pub = s.declare_publisher(f"barrier/{args.run}/tick", congestion_control=zenoh.CongestionControl.BLOCK)
    seen = 0
    deadline = time.monotonic() + 60
    while seen < args.n:
        alive.get(timeout=max(0.1, deadline - time.monotonic()))
        seen += 1
    time.sleep(0.3)
    lat = []
    for k in range(args.ticks):
        t0 = time.perf_counter()
        payload = k.to_bytes(4, "little")
        pub.put(payload)
        got = 0
        while got < args.n:
            got += inbox.get(timeout=10) == payload
        lat.append(time.perf_counter() - t0)
    pub.put(b"stop")
    time.sleep(0.2)
    lat.sort()
    print(
        json.dumps(
            {
                "n": args.n,
                "ticks": args.ticks,
                "ticks_per_s": len(lat) / sum(lat),
                "median_tick_s": lat[len(lat) // 2],
            }
        )
    )
    del sub, lsub
    s.close()
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="bare zenoh barrier (benchmark yardstick)")
    p.add_argument("role", choices=("driver", "replier"))
    p.add_argument("--connect", required=True)
    p.add_argument("--run", required=True)
    p.add_argument("--n", type=int, default=1, help="driver: number of repliers")
    p.add_argument("--index", type=int, default=0, help="replier: its index")
    p.add_argument("--ticks", type=int, default=1000)
    args = p.parse_args(argv)
    return driver(args) if args.role == "driver" else replier(args)


if __name__ == "__main__":
    sys.exit(main())
