"""The page pinswarm serves in front of rerun's web viewer (no browser): CSP, no remote fonts, local
manifest, only its own Host, rerun children with analytics off."""

from __future__ import annotations

import json
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import httpx

from pinswarm.timeline import web_viewer as wv
from pinswarm.timeline.sinks import free_port

INDEX = b"""<html><head>
<link rel="preconnect" href="https://fonts.googleapis.com" />
<link rel="preconnect" href="https://fonts.gstatic.com" crossorigin />
<link
  href="https://fonts.googleapis.com/css2?family=Inter:wght@100;500&display=swap"
  rel="stylesheet"
/>
<title>Rerun Viewer</title></head><body><script src="re_viewer.js"></script></body></html>"""


class Upstream(BaseHTTPRequestHandler):
    def log_message(self, *args):
        pass

    def do_GET(self):  # noqa: N802
        body = INDEX if self.path == "/" else b"wasm-bytes" * 1000
        self.send_response(200)
        self.send_header("Content-Type", "text/html" if self.path == "/" else "application/wasm")
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)


def test_the_viewer_page_wraps_rerun_with_a_csp():
    up = ThreadingHTTPServer(("127.0.0.1", 0), Upstream)
    threading.Thread(target=up.serve_forever, daemon=True).start()
    grpc, port = 9876, free_port()
    page = wv.ViewerPage(port, up.server_address[1], grpc)
    try:
        base = f"http://127.0.0.1:{port}"
        r = httpx.get(base + "/?url=x")
        assert r.status_code == 200 and b"fonts.g" not in r.content and b"re_viewer.js" in r.content
        csp = r.headers["content-security-policy"]
        assert "default-src 'none'" in csp and f"connect-src 'self' http://127.0.0.1:{grpc}" in csp
        assert "https:" not in csp and "*" not in csp
        w = httpx.get(base + "/re_viewer_bg.wasm")
        assert w.content == b"wasm-bytes" * 1000 and w.headers["content-type"] == "application/wasm"
        assert w.headers["content-security-policy"] == csp
        assert httpx.get(base + wv.MANIFEST_PATH).json() == []
        assert httpx.get(base + "/", headers={"Host": "evil.example:80"}).status_code == 421  # DNS rebinding
        url = wv.viewer_url(port, grpc)
        assert url.startswith(
            f"{base}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc}%2Fproxy&hide_welcome_screen"
        )
        assert f"manifest_url=http%3A%2F%2F127.0.0.1%3A{port}" in url
    finally:
        page.stop()
        up.shutdown()
        up.server_close()


def test_rerun_children_get_rerun_s_analytics_opt_out():
    env = wv.rerun_env({"PATH": "/usr/bin"})
    cfg = json.loads((Path(env["XDG_CONFIG_HOME"]) / "rerun" / "analytics.json").read_text())
    assert cfg["analytics_enabled"] is False and env["RUST_LOG"] == "warn" and env["PATH"] == "/usr/bin"
    assert Path(env["XDG_CONFIG_HOME"]).stat().st_mode & 0o077 == 0
