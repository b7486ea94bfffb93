"""Which methods a path takes: the ``Allow`` header of a 405 answer and the answer to ``OPTIONS``.

Starlette answers a method a path does not take with 405 and the methods of the *first* route that
matched the path only (``/api/v1/missions`` has a GET and a POST route: it said ``Allow: POST``), and
``OPTIONS`` with that 405. Here every route whose path matches counts: a 405 names all their methods, and
``OPTIONS`` on a path that exists is answered ``204 No Content`` with ``Allow`` (an unknown path stays
404). No CORS header is sent, so a cross-origin preflight still fails: this tells a client what it may
send, it grants a foreign web page nothing (docs/security-web.md).
"""

from __future__ import annotations

from collections.abc import Iterable

from starlette.routing import Mount, Route

STATIC_METHODS = ("GET", "HEAD")  # StaticFiles answers these only


def allowed_methods(routes: Iterable, path: str) -> list[str]:
    """The methods the routes take at ``path`` (sorted, with OPTIONS), or [] if no route matches it."""
    methods: set[str] = set()
    for route in routes:
        if isinstance(route, Route) and route.methods and route.path_regex.match(path):
            methods |= set(route.methods)
        elif isinstance(route, Mount) and route.path_regex.match(path):
            methods |= set(STATIC_METHODS)
    return sorted(methods | {"OPTIONS"}) if methods else []


def allow_header(routes: Iterable, path: str) -> dict[str, str]:
    methods = allowed_methods(routes, path)
    return {"Allow": ", ".join(methods)} if methods else {}
