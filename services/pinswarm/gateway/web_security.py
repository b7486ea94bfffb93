"""HTTP hardening of the gateway: security headers on every answer and a Host allow-list.

:class:`WebSecurityMiddleware` is a plain ASGI middleware (it wraps ``send``, so streamed answers such as
the Server-Sent Events pass through unbuffered):

* **Host allow-list.** A request whose ``Host`` header names none of the allowed hosts is refused with
  400 before any route runs. This defeats DNS rebinding: a hostile page that points its own name at
  127.0.0.1 sends its name in ``Host``, not ours. Allowed: the loopback names (``localhost``,
  ``127.0.0.1``, ``::1``), the address the gateway is bound to (unless it is a wildcard such as
  ``0.0.0.0``), and every ``pinswarm serve --allowed-host NAME``; ``*`` allows any (not advised).
  The port in ``Host`` is not checked (a rebinding attacker cannot change the port anyway).
* **Headers.** ``Content-Security-Policy`` (:data:`PAGE_CSP`: scripts, styles, connections only from the
  gateway itself, no inline script or style, no framing), ``X-Content-Type-Options: nosniff``,
  ``X-Frame-Options: DENY``, ``Referrer-Policy: no-referrer``, ``Cross-Origin-Opener-Policy: same-origin``.
  The API documentation pages (``/docs``, ``/redoc``, served from local assets) get :data:`DOCS_CSP`,
  which also allows inline styles (both UIs set element styles at run time) and blob workers (ReDoc's
  search); their scripts are still only the gateway's own files.
"""

from __future__ import annotations

import ipaddress
import json
from collections.abc import Iterable

LOOPBACK_HOSTS = ("localhost", "127.0.0.1", "::1")
WILDCARD_BINDS = ("0.0.0.0", "::", "")
ANY_HOST = "*"

_COMMON_CSP = (
    "default-src 'self'; script-src 'self'; connect-src 'self'; img-src 'self' data:; font-src 'self'; "
    "object-src 'none'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'"
)
PAGE_CSP = _COMMON_CSP + "; style-src 'self'"
DOCS_CSP = _COMMON_CSP + "; style-src 'self' 'unsafe-inline'; worker-src 'self' blob:"
DOCS_PATHS = ("/docs", "/redoc")

SECURITY_HEADERS = {
    "x-content-type-options": "nosniff",
    "x-frame-options": "DENY",
    "referrer-policy": "no-referrer",
    "cross-origin-opener-policy": "same-origin",
}


def host_name(header: str) -> str:
    """The host part of a ``Host`` header, lower-case, without port or IPv6 brackets."""
    h = header.strip().lower()
    if h.startswith("["):
        return h[1 : h.find("]")] if "]" in h else h
    if h.count(":") == 1:
        h = h.split(":", 1)[0]
    return h.rstrip(".")


def allowed_hosts(bind_host: str | None = None, extra: Iterable[str] = ()) -> frozenset[str]:
    """The names a ``Host`` header may carry: loopback, the bound address, and ``extra``."""
    names = set(LOOPBACK_HOSTS)
    if bind_host is not None and bind_host.strip() not in WILDCARD_BINDS:
        names.add(host_name(bind_host if ":" not in bind_host else f"[{bind_host.strip('[]')}]"))
    for e in extra:
        e = e.strip()
        if e:
            names.add(ANY_HOST if e == ANY_HOST else host_name(e))
    return frozenset(names)


def check_host_name(name: str) -> str:
    """``name`` if it can be an ``--allowed-host``; ValueError otherwise."""
    n = name.strip()
    if n == ANY_HOST:
        return n
    if not n or any(c.isspace() or c in "/?#@" for c in n) or len(n) > 253:
        raise ValueError(f"--allowed-host: {name!r} is not a host name or address")
    h = host_name(n)
    try:
        ipaddress.ip_address(h)
    except ValueError:
        if not all(part and len(part) <= 63 and part.replace("-", "").isalnum() for part in h.split(".")):
            raise ValueError(f"--allowed-host: {name!r} is not a host name or address") from None
    return n


class WebSecurityMiddleware:
    """ASGI middleware: refuse foreign ``Host`` headers (400), add the security headers to every answer."""

    def __init__(self, app, hosts: Iterable[str] = LOOPBACK_HOSTS):
        self.app = app
        self.hosts = frozenset(host_name(h) if h != ANY_HOST else h for h in hosts)

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        host = ""
        for k, v in scope.get("headers", ()):
            if k == b"host":
                host = v.decode("latin-1")
                break
        path = scope.get("path", "")
        csp = DOCS_CSP if path in DOCS_PATHS else PAGE_CSP
        extra = [(b"content-security-policy", csp.encode())] + [
            (k.encode(), v.encode()) for k, v in SECURITY_HEADERS.items()
        ]
        if ANY_HOST not in self.hosts and host_name(host) not in self.hosts:
            shown = host if len(host) <= 80 else host[:80] + "..."
            body = json.dumps(
                {
                    "detail": f"Host {shown!r} is not allowed (allowed: {', '.join(sorted(self.hosts))}; "
                    "add one with pinswarm serve --allowed-host)"
                }
            ).encode()
            headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]
            await send({"type": "http.response.start", "status": 400, "headers": headers + extra})
            await send({"type": "http.response.body", "body": body})
            return

        async def send_with_headers(message):
            if message["type"] == "http.response.start":
                have = {k.lower() for k, _ in message.get("headers", ())}
                message = {
                    **message,
                    "headers": list(message.get("headers", ())) + [(k, v) for k, v in extra if k not in have],
                }
            await send(message)

        await self.app(scope, receive, send_with_headers)
