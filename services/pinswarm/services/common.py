"""What every service process shares: arguments, scenario loading, logging, shutdown signals, shards."""

from __future__ import annotations

import argparse
import json
import logging
import os
import signal
import sys
from typing import TYPE_CHECKING

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

from pinswarm.protocol.shards import shard_ids  # noqa: E402  (the one shard map, re-exported)

if TYPE_CHECKING:  # the scenario (pydantic) loads in setup(): the router and barrier never read one
    from pinswarm.scenario import Scenario

__all__ = ["Stop", "base_parser", "run_service", "setup", "shard_ids", "write_exit_report"]


def base_parser(description: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--run", required=True, help="run id (namespaces every key)")
    p.add_argument("--connect", required=True, help="router endpoint, e.g. tcp/127.0.0.1:7447")
    p.add_argument("--scenario", required=True, help="resolved scenario JSON written by the launcher")
    p.add_argument("--zenoh-config", default=None, help="JSON5 zenoh config file (endpoints overridden)")
    p.add_argument("--zenoh-identity", default=None, help="0600 JSON file: this process's router credentials")
    p.add_argument("--agents-per-process", type=int, default=1)
    p.add_argument("--log-level", default="WARNING")
    p.add_argument("--status-dir", default=None, help="folder for this process's exit report (drop counts)")
    return p


def setup(args, service: str) -> Scenario:
    from pinswarm.scenario import parse_scenario

    logging.basicConfig(
        level=args.log_level, stream=sys.stderr, format=f"%(levelname)s {service}: %(message)s"
    )
    with open(args.scenario) as fh:
        return parse_scenario(json.load(fh), source=args.scenario)


class Stop:
    """Set by SIGTERM / SIGINT; services poll it between waits."""

    def __init__(self):
        self.requested = False
        signal.signal(signal.SIGTERM, self._set)
        signal.signal(signal.SIGINT, self._set)

    def _set(self, *_):
        self.requested = True


def write_exit_report(args, service: str, bus) -> None:
    """Leave ``<status-dir>/<service>.exit.json`` with the dropped-message counts, for the launcher."""
    if not getattr(args, "status_dir", None):
        return
    from pathlib import Path

    path = Path(args.status_dir) / f"{service}.exit.json"
    path.write_text(json.dumps({"service": service, "dropped": bus.dropped, "drops": dict(bus.drops)}))


def run_service(service_class, args, name: str) -> int:
    """Build and run a service; always leave its exit report (and trace) and close its zenoh session."""
    svc = service_class(args, setup(args, name))
    try:
        return svc.run()
    finally:
        write_exit_report(args, name, svc.bus)
        trace = getattr(svc, "trace", None)
        if trace is not None:
            trace.write()
        svc.bus.close()
