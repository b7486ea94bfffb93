"""``pinswarm bench --only gateway``: goal latency and SSE rate of a real gateway (figures, not asserts).

Starts ``pinswarm serve`` (router + uvicorn on a free loopback port, records in a temporary folder) and a
real-time ``paper-navigation`` mission (10 agents, 5 per process), then measures:

* goal POST -> effect: for each of ``goals`` goals for group 0, the POST's response time and the time
  until ``state`` reaches the promised ``effective_tick``, beside the promised margin; and whether the
  monitor's ``goal`` event has the promised tick (the promise held);
* SSE: ``clients`` streams at once for ``seconds`` at each rate in ``rates``, the states each received
  per second (the world makes 50 ticks/s in real time; a period with no new tick sends nothing).

The gateway is ended by PID (SIGTERM, then SIGKILL), and so is any service process its mission's
manifest names that outlived it.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx

from pinswarm.bench.measure import stats

GOALS = ((5.0, 12.0), (4.0, 11.0), (6.0, 12.5), (3.0, 11.5), (5.5, 11.0))


def _wait(predicate, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with contextlib.suppress(Exception):
            value = predicate()
            if value:
                return value
        time.sleep(0.005)
    raise TimeoutError(f"{what} within {timeout} s")


def _sse_rates(url: str, token: str, rate: float, clients: int, seconds: float) -> list[float]:
    counts = [0] * clients

    def client(i: int) -> None:
        deadline = time.monotonic() + seconds
        with httpx.stream(
            "GET", url, params={"rate": rate}, headers={"Authorization": f"Bearer {token}"}, timeout=10
        ) as r:
            for line in r.iter_lines():
                if line.startswith("event: state"):
                    counts[i] += 1
                if time.monotonic() > deadline:
                    break

    threads = [threading.Thread(target=client, args=(i,), daemon=True) for i in range(clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=seconds + 10)
    return [c / seconds for c in counts]


def _stop(proc: subprocess.Popen, data: Path) -> list[int]:
    """End the gateway by PID, then any service process of its missions still alive (returned)."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5)
    left = []
    for manifest in data.glob("*/.pinswarm/processes.json"):
        for pid in json.loads(manifest.read_text())["pids"].values():
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.kill(pid, 0)
                stat = Path(f"/proc/{pid}/stat").read_text()
                if stat.split(") ")[1][0] != "Z":
                    os.kill(pid, signal.SIGKILL)
                    left.append(pid)
    return left


def gateway_latency(goals: int = 5, clients: int = 5, seconds: float = 4.0, rates=(20, 50)) -> dict:
    from pinswarm.client import PinswarmClient
    from pinswarm.services.launcher import free_port

    token = secrets.token_hex(16)
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    with tempfile.TemporaryDirectory(prefix="pinswarm-bench-gw-") as tmp:
        data = Path(tmp) / "data"
        env = {k: v for k, v in os.environ.items() if not k.startswith("PINSWARM_")}
        env["PINSWARM_ADMIN_TOKEN"] = token
        with open(Path(tmp) / "gateway.log", "wb") as log:
            proc = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "pinswarm.cli.serve_cmd",
                    "--port",
                    str(port),
                    "--data-dir",
                    str(data),
                ],
                stdout=log,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
                env=env,
            )
        try:
            _wait(lambda: httpx.get(url + "/healthz", timeout=1.0).status_code == 200, 60, "gateway ready")
            with PinswarmClient(url, token=token, timeout=30) as c:
                m = c.start_mission(
                    "paper-navigation", pace="realtime", duration=600, agents_per_process=5, wait=None
                )
                _wait(lambda: c.state(m.id), 90, "first state")
                posts, effects, margins, held = [], [], [], 0
                for x, y in (GOALS * (goals // len(GOALS) + 1))[:goals]:
                    t0 = time.monotonic()
                    acc = c.set_goal(m.id, x, y, group=0)
                    t1 = time.monotonic()
                    _wait(lambda acc=acc: c.state(m.id).tick >= acc.effective_tick, 20, "the promised tick")
                    t2 = time.monotonic()
                    posts.append(t1 - t0)
                    effects.append(t2 - t0)
                    margins.append(acc.margin_ticks * m.dt)
                    events = _wait(lambda: c.events(m.id, kind="goal").events, 10, "the goal event")
                    held += int(events[-1].tick == acc.effective_tick and events[-1].data["goal"] == acc.goal)
                stream = f"{url}/api/v1/missions/{m.id}/stream"
                sse = {str(rate): _sse_rates(stream, token, rate, clients, seconds) for rate in rates}
                c.stop_mission(m.id)
        finally:
            left = _stop(proc, data)
    return {
        "mission": "paper-navigation, realtime, 10 agents, 5 per process",
        "goals": goals,
        "goal_post_response_s": stats(posts),
        "goal_post_to_effect_in_state_s": stats(effects),
        "promised_margin_s": stats(margins),
        "promises_held": held,
        "sse_clients": clients,
        "sse_seconds": seconds,
        "sse_states_per_s": sse,
        "service_processes_left": left,
    }
