"""`pinswarm view --serve`: the rerun web viewer in real Chromium makes no request to any host but 127.0.0.1.

Chromium (Debian's, driven by Python playwright, no download) loads the printed URL with every request
intercepted: those to 127.0.0.1 go through, any other is recorded and aborted. The viewer must load, stream
the recording over gRPC-web, and run on for a while (its analytics and version check fire at start-up and
after some seconds) without one off-host request. The rerun server child runs with rerun's analytics off.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from urllib.parse import urlsplit

import pytest

from pinswarm.engine import Engine
from pinswarm.record import write_run
from pinswarm.scenario import load_scenario
from pinswarm.timeline import sinks

CHROMIUM = "/usr/bin/chromium"
pytestmark = pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian's chromium is not installed")


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        out += [int(c) for c in (task / "children").read_text().split()]
    return out


def test_the_web_viewer_makes_no_request_off_the_host(tmp_path):
    sync_api = pytest.importorskip("playwright.sync_api")
    sc = load_scenario("paper-navigation", overrides={"world.duration": 1.0})
    run_dir = tmp_path / "run"
    result = Engine(sc).run()
    write_run(run_dir, result.arrays, result.document())
    port = sinks.free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "pinswarm.cli.main", "view", str(run_dir), "--serve", str(port)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={k: v for k, v in os.environ.items() if k != "XDG_CONFIG_HOME"},
    )
    try:
        url, lines = None, []
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            line = proc.stdout.readline()
            lines.append(line)
            if "web viewer:" in line:
                url = line.split("web viewer:", 1)[1].strip()
            if "Ctrl-C to stop" in line:
                break
        assert proc.poll() is None and url, "".join(lines)
        assert urlsplit(url).hostname == "127.0.0.1"

        # The rerun server child reads rerun's analytics opt-out from pinswarm's config folder.
        [child] = _children(proc.pid)
        env = dict(
            kv.split("=", 1) for kv in Path(f"/proc/{child}/environ").read_text().split("\0") if "=" in kv
        )
        cfg = json.loads((Path(env["XDG_CONFIG_HOME"]) / "rerun" / "analytics.json").read_text())
        assert cfg["analytics_enabled"] is False

        seen, off_host = [], []
        with sync_api.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--disable-gpu"])
            try:
                ctx = browser.new_context()

                def route(r):
                    seen.append(r.request.url)
                    if urlsplit(r.request.url).hostname == "127.0.0.1":
                        r.continue_()
                    else:
                        off_host.append(r.request.url)
                        r.abort()

                ctx.route("**/*", route)
                ctx.on(
                    "request",
                    lambda r: None if urlsplit(r.url).hostname == "127.0.0.1" else off_host.append(r.url),
                )
                page = ctx.new_page()
                page.on(
                    "websocket", lambda ws: off_host.append(ws.url) if "127.0.0.1" not in ws.url else None
                )
                page.goto(url)
                start = time.monotonic()
                while time.monotonic() - start < 150 and not any("ReadMessages" in u for u in seen):
                    page.wait_for_timeout(500)
                assert any("ReadMessages" in u for u in seen), (
                    f"the viewer never streamed the recording: {seen}"
                )
                page.wait_for_timeout(20_000)  # analytics and the version check fire during the first seconds
            finally:
                browser.close()
        assert any(u.endswith("re_viewer_bg.wasm") for u in seen)
        assert off_host == [], f"requests off the host: {off_host}"
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=10)
        proc.stdout.close()
