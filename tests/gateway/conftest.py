"""Fixtures of the gateway tests: a real ``pinswarm serve`` (router + uvicorn) on loopback, real missions.

Every process a test starts is ended by PID: the gateway (SIGTERM, then SIGKILL), and afterwards any
service process its missions' manifests name that is still alive.

Scopes: each test module gets its own gateway (``gateway``, on a free port with its own data folder), and
the long real-time ``mission`` "main" runs only while the module that asked for it runs, so no mission
runs through unrelated tests and modules can run in parallel workers (pytest-xdist, ``--dist loadfile``).

Waits are bounds for a starved machine, not speed checks: :func:`wait_for` returns as soon as what it
waits for is true, and gives up only after ``WAIT_SCALE`` times the nominal time it is given.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from pinswarm.client import ApiError, PinswarmClient

CHROMIUM = "/usr/bin/chromium"
ADMIN = "admin-token-0001"
ALICE = "alice-token-0001"
BOB = "bob-token-0000001"
TOKENS = {"admin": ADMIN, "operators": {"alice": ALICE, "bob": BOB}}
#: How many times its nominal time a wait may take before it fails (a loaded 2-core machine runs real
#: missions several times slower than a quiet one; nothing here asserts speed).
WAIT_SCALE = 6


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(") ")[1][0] != "Z"
    except (FileNotFoundError, IndexError):
        return False


class Gateway:
    """One ``python -m pinswarm.cli.serve_cmd`` subprocess with its own router and data folder."""

    def __init__(
        self,
        root: Path,
        *,
        max_missions: int = 4,
        env: dict | None = None,
        tokens: bool = True,
        data: Path | None = None,
        args: list[str] | None = None,
        extra: tuple[str, ...] = (),
        preexec_fn=None,
    ):
        self.root = root
        self.data = data or root / "data"
        self.foreign = set(self.child_pids())  # processes of another gateway sharing the data folder
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        argv = [
            sys.executable,
            "-m",
            "pinswarm.cli.serve_cmd",
            "--port",
            str(self.port),
            "--data-dir",
            str(self.data),
            "--max-missions",
            str(max_missions),
            *(args or []),
            *extra,
        ]
        if tokens:
            tok = root / "tokens.json"
            tok.write_text(json.dumps(TOKENS))
            argv += ["--tokens", str(tok)]
        clean = {k: v for k, v in os.environ.items() if not k.startswith("PINSWARM_")}
        self.log = open(root / "gateway.log", "wb")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(
            argv,
            stdout=self.log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            env={**clean, **(env or {})},
            preexec_fn=preexec_fn,
        )

    def wait_ready(self, timeout: float = 40.0 * WAIT_SCALE) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"gateway exited with {self.proc.returncode}: {self.log_text()[-2000:]}")
            try:
                if httpx.get(self.url + "/healthz", timeout=1.0).status_code == 200:
                    return
            except httpx.HTTPError:
                pass
            time.sleep(0.1)
        raise TimeoutError(f"gateway not ready in {timeout} s: {self.log_text()[-2000:]}")

    def log_text(self) -> str:
        self.log.flush()
        return (self.root / "gateway.log").read_text(errors="replace")

    def client(self, token: str | None = ADMIN, timeout: float = 30.0 * WAIT_SCALE) -> PinswarmClient:
        return PinswarmClient(self.url, token=token, timeout=timeout)

    def child_pids(self) -> list[int]:
        pids = []
        for manifest in self.data.glob("*/.pinswarm/processes.json"):
            pids += list(json.loads(manifest.read_text())["pids"].values())
        return pids

    def stop(self) -> list[int]:
        """End the gateway by PID, then any service process still alive; returns those leftovers."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)
        time.sleep(0.3)
        left = [p for p in self.child_pids() if p not in self.foreign and pid_alive(p)]
        for p in left:
            os.kill(p, signal.SIGKILL)
        self.log.close()
        return left


def wait_for(predicate, timeout: float, what: str, interval: float = 0.05):
    """Poll ``predicate`` until it returns a truthy value (returned); TimeoutError naming ``what`` after
    ``WAIT_SCALE`` x ``timeout`` seconds (``timeout`` is the nominal time on a quiet machine)."""
    timeout = timeout * WAIT_SCALE
    deadline = time.monotonic() + timeout
    last_exc = None
    while time.monotonic() < deadline:
        try:
            value = predicate()
            if value:
                return value
        except ApiError as exc:
            last_exc = exc
        time.sleep(interval)
    raise TimeoutError(f"{what} within {timeout} s (last error: {last_exc})")


def start_mission(gw: Gateway, **kw):
    c = gw.client()
    kw.setdefault("agents_per_process", 5)
    m = c.start_mission(kw.pop("scenario", "paper-navigation"), wait=None, **kw)
    wait_for(lambda: c.state(m.id), 90, f"first state of mission {m.id}", interval=0.2)
    return m


@pytest.fixture(scope="module")
def gateway(tmp_path_factory):
    """A gateway for the tests of one module (ended, with every service process, when they are done)."""
    gw = Gateway(tmp_path_factory.mktemp("gateway"))
    try:
        gw.wait_ready()
        yield gw
    finally:
        left = gw.stop()
        assert left == [], f"service processes outlived the gateway: {left}"


@pytest.fixture(scope="module")
def mission(gateway):
    """A long real-time mission of the paper's navigation scenario (10 agents in 2 shards), id "main",
    running for the tests of the module that asks for it and stopped when they are done."""
    m = start_mission(gateway, duration=600, pace="realtime", id="main")
    yield m
    with gateway.client() as c:
        try:
            c.stop_mission(m.id)
        except ApiError:
            pass


@pytest.fixture
def admin(gateway):
    with gateway.client(ADMIN) as c:
        yield c


@pytest.fixture
def alice(gateway):
    with gateway.client(ALICE) as c:
        yield c


@pytest.fixture
def bob(gateway):
    with gateway.client(BOB) as c:
        yield c


@pytest.fixture(scope="module")
def browser():
    """Debian's Chromium driven by Python playwright (no browser download). Per module: playwright's sync
    API keeps an event loop running in this thread while it is open, which other tests' asyncio.run
    would trip on."""
    if not Path(CHROMIUM).exists():
        pytest.skip("Debian's chromium is not installed")
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--disable-gpu"])
        try:
            yield b
        finally:
            b.close()


ALLOWED_HOST = "pinswarm.test"


@pytest.fixture(scope="session")
def logged_gateway(tmp_path_factory):
    """A second gateway with uvicorn's access log on and one extra allowed Host name (``pinswarm.test``)."""
    gw = Gateway(
        tmp_path_factory.mktemp("logged-gateway"),
        max_missions=2,
        args=["--log-level", "info", "--allowed-host", ALLOWED_HOST],
    )
    try:
        gw.wait_ready()
        yield gw
    finally:
        left = gw.stop()
        assert left == [], f"service processes outlived the gateway: {left}"
