"""A slow-client attack on a gateway on loopback, as the red team ran it (issue 31), for the hardening tests.

``python tests/gateway/slow_attack.py PORT CONNECTIONS SECONDS OUT.json`` holds CONNECTIONS raw sockets to
127.0.0.1:PORT for SECONDS, every one reopened as soon as the server closes it, in one thread (a
selector; no thread per connection). A third trickle request headers, a third trickle a body after
complete headers (``Content-Length: 100000``), a third trickle the headers of ``GET /healthz``; each
sends one more byte a second. It stops by itself and writes what it saw to OUT.json: connections
opened, how the server ended them (408, 503, closed without a word), the most held at once.

It runs as its own process so that its CPU and its interpreter lock are not the prober's.
"""

from __future__ import annotations

import errno
import json
import resource
import selectors
import socket
import sys
import time

KINDS = (
    (b"POST /api/v1/scenarios/parse HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ", b"a"),
    (
        b"POST /api/v1/scenarios/parse HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
        b"Content-Length: 100000\r\n\r\n{",
        b" ",
    ),
    (b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ", b"a"),
)
TRICKLE_S = 1.0


class Attack:
    def __init__(self, port: int, n: int):
        self.port = port
        self.n = n
        self.sel = selectors.DefaultSelector()
        self.stats = {
            "opened": 0,
            "connect_failed": 0,
            "answered_408": 0,
            "answered_503": 0,
            "closed_silent": 0,
        }
        self.stats["answered_other"] = 0
        self.max_open = 0
        self.open = 0

    def connect(self, slot: int, now: float) -> None:
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.setblocking(False)
        err = s.connect_ex(("127.0.0.1", self.port))
        if err not in (0, errno.EINPROGRESS):
            s.close()
            self.stats["connect_failed"] += 1
            return
        state = {"slot": slot, "sent": False, "next": now + TRICKLE_S, "got": b""}
        self.sel.register(s, selectors.EVENT_READ | selectors.EVENT_WRITE, state)
        self.stats["opened"] += 1
        self.open += 1
        self.max_open = max(self.max_open, self.open)

    def ended(self, s: socket.socket, state: dict) -> None:
        got = state["got"]
        if got.startswith(b"HTTP/1.1 408"):
            self.stats["answered_408"] += 1
        elif got.startswith(b"HTTP/1.1 503"):
            self.stats["answered_503"] += 1
        elif got:
            self.stats["answered_other"] += 1
        else:
            self.stats["closed_silent"] += 1
        self.sel.unregister(s)
        s.close()
        self.open -= 1

    def run(self, seconds: float) -> dict:
        start = time.monotonic()
        end = start + seconds
        for slot in range(self.n):
            self.connect(slot, start)
        missing = []
        sweep = start
        while (now := time.monotonic()) < end:
            for key, events in self.sel.select(timeout=0.05):
                s, state = key.fileobj, key.data
                if events & selectors.EVENT_WRITE and not state["sent"]:
                    head, _ = KINDS[state["slot"] % len(KINDS)]
                    try:
                        s.send(head)
                        state["sent"] = True
                        self.sel.modify(s, selectors.EVENT_READ, state)
                    except OSError:
                        self.ended(s, state)
                        missing.append(state["slot"])
                        continue
                if events & selectors.EVENT_READ:
                    try:
                        chunk = s.recv(4096)
                    except OSError:
                        chunk = b""
                    if chunk:
                        state["got"] += chunk[:64]
                        continue
                    self.ended(s, state)
                    missing.append(state["slot"])
            for slot in missing:  # reopened as fast as they close
                self.connect(slot, now)
            missing = []
            if now < sweep:
                continue
            sweep = now + 0.1  # the trickle, ten sweeps a second at most
            for key in list(self.sel.get_map().values()):
                state = key.data
                if state["sent"] and now >= state["next"]:
                    state["next"] = now + TRICKLE_S
                    try:
                        key.fileobj.send(KINDS[state["slot"] % len(KINDS)][1])
                    except OSError:
                        pass
        for key in list(self.sel.get_map().values()):
            key.fileobj.close()
        return {**self.stats, "max_open": self.max_open, "seconds": time.monotonic() - start}


def main(argv: list[str]) -> int:
    port, n, seconds, out = int(argv[0]), int(argv[1]), float(argv[2]), argv[3]
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    need = n + 256
    if soft < need:
        if hard != resource.RLIM_INFINITY and hard < need:
            print(f"RLIMIT_NOFILE hard limit {hard} < {need}", file=sys.stderr)
            return 3
        resource.setrlimit(resource.RLIMIT_NOFILE, (need, hard))
    stats = Attack(port, n).run(seconds)
    with open(out, "w") as fh:
        json.dump(stats, fh)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
