"""JSON request bodies checked for nesting and key length before they are parsed (ASGI middleware).

``POST /api/v1/missions`` takes an inline scenario inside its JSON body, which FastAPI parses before any
handler runs; so this middleware reads the body first (at most ``--max-body-bytes``: :class:`BodyLimit`
wraps it), scans it in one linear pass (:func:`pinswarm.scenario.text_limits.check_json_text`) and
answers 422, naming the limit, if it nests deeper than a scenario may within a body (the scenario's
:data:`~pinswarm.scenario.mapping.MAX_DEPTH` plus the body's own level) or holds a key longer than
:data:`~pinswarm.scenario.text_limits.MAX_KEY_CHARS`. Every other body is passed on unchanged.
"""

from __future__ import annotations

import json

from pinswarm.scenario import ScenarioError
from pinswarm.scenario.mapping import MAX_DEPTH
from pinswarm.scenario.text_limits import check_json_text

BODY_METHODS = {"POST", "PUT", "PATCH"}


def _is_json(scope) -> bool:
    for name, value in scope.get("headers", ()):
        if name == b"content-type":
            return b"json" in value.lower()
    return False


class JsonShape:
    """Pure ASGI middleware: 422 for a JSON body nested too deeply or with an over-long key."""

    def __init__(self, app):
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http" or scope["method"] not in BODY_METHODS or not _is_json(scope):
            return await self.app(scope, receive, send)
        parts = []
        while True:
            message = await receive()
            if message["type"] != "http.request":  # the client left: nothing to answer
                return
            parts.append(message.get("body", b""))
            if not message.get("more_body", False):
                break
        body = b"".join(parts)
        try:
            check_json_text(body.decode("utf-8", errors="replace"), "body", extra_levels=1)
        except ScenarioError as exc:
            detail = f"body: {exc.message} (a scenario may nest {MAX_DEPTH} levels within the body)"
            return await _answer(send, 422, detail)
        replayed = False

        async def replay():
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)


async def _answer(send, status: int, detail: str) -> None:
    payload = json.dumps({"detail": detail}).encode()
    headers = [(b"content-type", b"application/json"), (b"content-length", str(len(payload)).encode())]
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": payload})
