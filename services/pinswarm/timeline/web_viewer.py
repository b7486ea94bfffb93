"""The rerun web viewer, kept on the host: rerun's own switches, and a wrapping page with a strict CSP.

Served as is (``rerun --serve-web``), the viewer makes requests off the host: its page loads Google Fonts,
the wasm app reports analytics to tel.rerun.io and asks the GitHub releases API for a newer version, the
welcome screen fetches an examples manifest from app.rerun.io, and the ``rerun`` server reports serving
the wasm to tel.rerun.io. What stops each:

* the ``rerun`` processes pinswarm starts (servers and native viewers) read their analytics config from a
  pinswarm folder (``XDG_CONFIG_HOME``) that says ``analytics_enabled: false`` -- rerun's own opt-out
  (``rerun analytics disable``), scoped to those processes, so the user's own config is never changed;
* the viewer URL asks for no welcome screen (``hide_welcome_screen``) and points ``manifest_url`` at an
  empty list served here -- the web viewer's own options;
* the web viewer has no switch for its analytics or its version check, so the page is served by
  :class:`ViewerPage`, a loopback HTTP server in front of rerun's (which listens on a private loopback
  port): it drops the Google Fonts links from rerun's index.html and sends every response with a Content
  Security Policy that lets the page reach only its own origin and the recording's gRPC server on
  127.0.0.1. Chromium blocks anything else before a request is made.

``tests/timeline/test_viewer_stays_on_host.py`` loads the page in Chromium with request interception and
finds no request to any host but 127.0.0.1.
"""

from __future__ import annotations

import http.client
import json
import os
import re
import stat
import tempfile
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import quote

LOOPBACK = "127.0.0.1"
MANIFEST_PATH = "/pinswarm-examples-manifest.json"
_FONT_LINK = re.compile(r"<link[^>]*fonts\.(googleapis|gstatic)\.com[^>]*/?>\s*", re.IGNORECASE | re.DOTALL)
_PASS_HEADERS = ("content-type", "content-length", "content-encoding", "rerun-final-length", "cache-control")


def rerun_config_home() -> Path:
    """A folder to use as ``XDG_CONFIG_HOME`` for rerun children: its ``rerun/analytics.json`` disables
    rerun's analytics (the file ``rerun analytics disable`` writes), for those processes only."""
    uid = os.getuid() if hasattr(os, "getuid") else None
    base = Path(tempfile.gettempdir()) / f"pinswarm-rerun-{uid if uid is not None else 'user'}"
    try:
        base.mkdir(mode=0o700, exist_ok=True)
        st = os.lstat(base)
        if not stat.S_ISDIR(st.st_mode) or (uid is not None and st.st_uid != uid) or st.st_mode & 0o077:
            base = Path(tempfile.mkdtemp(prefix="pinswarm-rerun-"))  # not ours alone: a private one
    except OSError:
        base = Path(tempfile.mkdtemp(prefix="pinswarm-rerun-"))
    cfg = base / "rerun" / "analytics.json"
    doc = {
        "analytics_enabled": False,
        "analytics_id": "pinswarm-disabled",
        "metadata": {},
        "config_file_path": str(cfg),
        "data_dir_path": str(base / "analytics-data"),
    }
    text = json.dumps(doc)
    try:
        if not cfg.exists() or cfg.read_text() != text:
            cfg.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
            tmp = cfg.with_name(f".analytics.json.{os.getpid()}")
            tmp.write_text(text)
            os.replace(tmp, cfg)
    except OSError:
        pass  # a read-only temp folder: rerun then runs with its own config
    return base


def rerun_env(base: dict[str, str] | None = None) -> dict[str, str]:
    """The environment of a rerun child: quiet logs, analytics off (:func:`rerun_config_home`)."""
    env = dict(os.environ if base is None else base)
    env.setdefault("RUST_LOG", "warn")
    env["XDG_CONFIG_HOME"] = str(rerun_config_home())
    return env


def content_security_policy(grpc_port: int | None) -> str:
    """Only this origin, plus (for the viewer's gRPC-web stream) the recording's server on 127.0.0.1."""
    connect = "'self'" + (f" http://{LOOPBACK}:{int(grpc_port)}" if grpc_port else "")
    return "; ".join(
        [
            "default-src 'none'",
            "script-src 'self' 'unsafe-inline' 'wasm-unsafe-eval'",  # rerun's page has inline loaders
            "style-src 'self' 'unsafe-inline'",
            "img-src 'self' data: blob:",
            "font-src 'self' data:",
            "media-src 'self' blob:",
            "worker-src 'self' blob:",
            f"connect-src {connect}",
            "base-uri 'none'",
            "form-action 'none'",
            "frame-ancestors 'self'",
        ]
    )


def viewer_url(web_port: int, grpc_port: int) -> str:
    """The page's URL: the recording's gRPC proxy, no welcome screen, an empty local examples manifest."""
    rec = quote(f"rerun+http://{LOOPBACK}:{int(grpc_port)}/proxy", safe="")
    manifest = quote(f"http://{LOOPBACK}:{int(web_port)}{MANIFEST_PATH}", safe="")
    return f"http://{LOOPBACK}:{int(web_port)}/?url={rec}&hide_welcome_screen&manifest_url={manifest}"


class ViewerPage:
    """A loopback HTTP server on ``port`` in front of rerun's web-viewer server on ``upstream_port``
    (both 127.0.0.1), in a daemon thread of this process; ``stop()`` ends it."""

    def __init__(self, port: int, upstream_port: int, grpc_port: int | None):
        self.port = int(port)
        self.upstream_port = int(upstream_port)
        self.csp = content_security_policy(grpc_port)
        self.hosts = {f"{LOOPBACK}:{self.port}", f"localhost:{self.port}"}
        page = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, *args) -> None:  # no access log on the terminal
                pass

            def do_GET(self) -> None:  # noqa: N802 - http.server's name
                page.handle(self, head=False)

            def do_HEAD(self) -> None:  # noqa: N802
                page.handle(self, head=True)

        self.server = ThreadingHTTPServer((LOOPBACK, self.port), Handler)
        self.server.daemon_threads = True
        self.thread = threading.Thread(
            target=self.server.serve_forever, name="pinswarm-viewer-page", daemon=True
        )
        self.thread.start()

    def _headers(self, h: BaseHTTPRequestHandler, status: int, headers: dict[str, str]) -> None:
        h.send_response(status)
        for k, v in headers.items():
            h.send_header(k, v)
        h.send_header("Content-Security-Policy", self.csp)
        h.send_header("X-Content-Type-Options", "nosniff")
        h.send_header("Referrer-Policy", "no-referrer")
        h.end_headers()

    def _send(self, h, status: int, body: bytes, ctype: str, head: bool) -> None:
        self._headers(h, status, {"Content-Type": ctype, "Content-Length": str(len(body))})
        if not head:
            h.wfile.write(body)

    def handle(self, h: BaseHTTPRequestHandler, head: bool) -> None:
        if h.headers.get("Host", "") not in self.hosts:  # DNS rebinding: only our own origin
            self._send(h, 421, b"misdirected request\n", "text/plain", head)
            return
        path = h.path.split("?", 1)[0]
        if path == MANIFEST_PATH:
            self._send(h, 200, b"[]", "application/json", head)
            return
        conn = http.client.HTTPConnection(LOOPBACK, self.upstream_port, timeout=30)
        try:
            conn.request("GET", h.path if path not in ("/", "/index.html") else "/")
            resp = conn.getresponse()
            if path in ("/", "/index.html"):
                html = _FONT_LINK.sub("", resp.read().decode("utf-8", errors="replace")).encode()
                self._send(h, resp.status, html, "text/html; charset=utf-8", head)
                return
            headers = {k: v for k, v in resp.getheaders() if k.lower() in _PASS_HEADERS}
            if not any(k.lower() == "content-length" for k in headers):
                headers["Connection"] = "close"  # the body ends with the connection
                h.close_connection = True
            self._headers(h, resp.status, headers)
            while not head:
                block = resp.read(1 << 16)
                if not block:
                    break
                h.wfile.write(block)
        except (OSError, http.client.HTTPException):
            h.close_connection = True
        finally:
            conn.close()

    def stop(self) -> None:
        self.server.shutdown()
        self.server.server_close()
        self.thread.join(timeout=5)
