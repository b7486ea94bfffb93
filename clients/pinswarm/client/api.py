"""``PinswarmClient``: a typed httpx client of the mission-control REST API (v1).

>>> from pinswarm.client import PinswarmClient
>>> c = PinswarmClient("http://127.0.0.1:8000", token="...")
>>> m = c.start_mission("paper-navigation", duration=60)
>>> c.state(m.id).tick
>>> c.set_goal(m.id, 12.0, 3.0, group=0).effective_tick
>>> for st in c.stream(m.id, rate=5, limit=10): ...

Every call returns a pydantic model of :mod:`pinswarm.gateway.models` (re-exported by
:mod:`pinswarm.client.models`), or raises :class:`ApiError` with the HTTP status and the server's detail.
Every request has a timeout (default 10 s); the stream has a read timeout between events.
"""

from __future__ import annotations

import json
import re
import time
from collections.abc import Iterator
from typing import Any

import httpx

from .models import (
    ClaimInfo,
    ClaimList,
    ControlAccepted,
    EventsPage,
    GoalAccepted,
    Health,
    MergeAccepted,
    Metrics,
    MissionCreate,
    MissionHealth,
    MissionInfo,
    MissionList,
    MissionState,
    ReferenceAccepted,
    ScenarioList,
)

API = "/api/v1"


class ApiError(Exception):
    """A non-2xx answer: ``status`` and the server's ``detail`` (and, for a 422, its ``errors``: one
    ``{"loc": [...], "msg": ..., "type": ...}`` per invalid field). ``status`` 0: no answer at all (the
    gateway could not be reached; ``detail`` says why)."""

    def __init__(self, status: int, detail: str, errors: list[dict] | None = None):
        super().__init__(f"HTTP {status}: {detail}" if status else detail)
        self.status = status
        self.detail = detail
        self.errors = list(errors or [])

    @property
    def fields(self) -> list[str]:
        """The dotted names of the invalid fields of a 422 (``body.scenario``, ``body.x``)."""
        return [".".join(str(p) for p in e.get("loc", ())) for e in self.errors if e.get("loc")]


def _unreachable(base_url: str, exc: httpx.HTTPError) -> ApiError:
    """``cannot reach the gateway at URL: connection refused`` (status 0)."""
    if isinstance(exc, httpx.TimeoutException):
        reason = "no answer in time (timeout)"
    else:
        reason = re.sub(r"^\[Errno -?\d+\]\s*", "", str(exc)).strip() or type(exc).__name__
        reason = reason[:1].lower() + reason[1:]
    return ApiError(0, f"cannot reach the gateway at {base_url}: {reason}")


class PinswarmClient:
    def __init__(
        self,
        base_url: str = "http://127.0.0.1:8000",
        token: str | None = None,
        timeout: float = 10.0,
        transport: httpx.BaseTransport | None = None,
    ):
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        self.base_url = base_url.rstrip("/")
        self.timeout = timeout
        self.http = httpx.Client(
            base_url=self.base_url, headers=headers, timeout=timeout, transport=transport
        )

    def close(self) -> None:
        self.http.close()

    def __enter__(self) -> PinswarmClient:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ plumbing
    def _call(self, method: str, path: str, model=None, json_body: Any = None, params: dict | None = None):
        try:
            r = self.http.request(
                method, API + path if path.startswith("/") else path, json=json_body, params=params
            )
        except httpx.HTTPError as exc:
            raise _unreachable(self.base_url, exc) from None
        return self._answer(r, model)

    @staticmethod
    def _answer(r: httpx.Response, model):
        if r.status_code >= 400:
            errors = None
            try:
                body = r.json()
                detail = body.get("detail", r.text)
                errors = body.get("errors") if isinstance(body.get("errors"), list) else None
            except (ValueError, AttributeError):
                detail = r.text
            raise ApiError(r.status_code, str(detail), errors)
        return model.model_validate(r.json()) if model is not None else r.json()

    # ------------------------------------------------------------------ missions
    def health(self) -> Health:
        try:
            r = self.http.get("/healthz")
        except httpx.HTTPError as exc:
            raise _unreachable(self.base_url, exc) from None
        if r.status_code in (200, 503):
            return Health.model_validate(r.json())
        return self._answer(r, Health)

    def scenarios(self) -> ScenarioList:
        return self._call("GET", "/scenarios", ScenarioList)

    def start_mission(
        self,
        scenario: str | dict,
        *,
        pace: str = "realtime",
        duration: float | None = None,
        seed: int | None = None,
        agents_per_process: int | None = None,
        overrides: dict | None = None,
        id: str | None = None,
        wait: float | None = 60.0,
        foxglove: bool = False,
    ) -> MissionInfo:
        """Start a mission; with ``wait`` (s), return once its first state is in (``wait_ready``).
        ``agents_per_process``: None leaves it to the gateway (one agent process per core of its host, or a
        deployment's K)."""
        k = {} if agents_per_process is None else {"agents_per_process": agents_per_process}
        body = MissionCreate(
            scenario=scenario, pace=pace, duration=duration, seed=seed, overrides=overrides or {}, id=id, **k
        )
        doc = body.model_dump(exclude_none=True)
        if not foxglove:
            doc.pop("foxglove", None)  # a gateway older than the field accepts the request too
        else:
            doc["foxglove"] = True
        if agents_per_process is None:
            doc.pop("agents_per_process", None)
        info = self._call("POST", "/missions", MissionInfo, doc)
        return self.wait_ready(info.id, wait) if wait else info

    def wait_ready(self, mission_id: str, timeout: float = 60.0) -> MissionInfo:
        """Poll until the mission has a state (it is running), at most ``timeout`` s (ApiError 503 then)."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                self.state(mission_id)
                return self.mission(mission_id)
            except ApiError as exc:
                if exc.status != 503 or time.monotonic() > deadline:
                    raise
                if self.mission(mission_id).status not in ("starting", "running"):
                    raise
            time.sleep(0.2)

    def missions(self) -> list[MissionInfo]:
        return self._call("GET", "/missions", MissionList).missions

    def mission(self, mission_id: str) -> MissionInfo:
        return self._call("GET", f"/missions/{mission_id}", MissionInfo)

    def stop_mission(self, mission_id: str) -> MissionInfo:
        return self._call("DELETE", f"/missions/{mission_id}", MissionInfo)

    def pause(self, mission_id: str) -> ControlAccepted:
        return self._call("POST", f"/missions/{mission_id}/pause", ControlAccepted)

    def resume(self, mission_id: str) -> ControlAccepted:
        return self._call("POST", f"/missions/{mission_id}/resume", ControlAccepted)

    def step(self, mission_id: str, ticks: int = 1) -> ControlAccepted:
        return self._call("POST", f"/missions/{mission_id}/step", ControlAccepted, {"ticks": ticks})

    def set_pace(self, mission_id: str, pace: str) -> ControlAccepted:
        return self._call("POST", f"/missions/{mission_id}/pace", ControlAccepted, {"pace": pace})

    # ------------------------------------------------------------------ state
    def state(self, mission_id: str) -> MissionState:
        return self._call("GET", f"/missions/{mission_id}/state", MissionState)

    def metrics(self, mission_id: str) -> Metrics:
        return self._call("GET", f"/missions/{mission_id}/metrics", Metrics)

    def events(
        self, mission_id: str, since: int = 0, limit: int = 1000, kind: str | None = None
    ) -> EventsPage:
        params: dict = {"since": since, "limit": limit}
        if kind:
            params["kind"] = kind
        return self._call("GET", f"/missions/{mission_id}/events", EventsPage, params=params)

    def mission_health(self, mission_id: str) -> MissionHealth:
        return self._call("GET", f"/missions/{mission_id}/health", MissionHealth)

    def stream(self, mission_id: str, rate: float = 5.0, limit: int | None = None) -> Iterator[MissionState]:
        """States from the SSE stream, as they come, until the mission ends or ``limit`` states."""
        params: dict = {"rate": rate}
        if limit is not None:
            params["limit"] = limit
        timeout = httpx.Timeout(self.timeout, read=max(self.timeout, 15.0))
        with self.http.stream(
            "GET", f"{API}/missions/{mission_id}/stream", params=params, timeout=timeout
        ) as r:
            if r.status_code >= 400:
                r.read()
                self._answer(r, None)
            event, data = None, []
            for line in r.iter_lines():
                if line == "":
                    if event == "state" and data:
                        yield MissionState.model_validate(json.loads("\n".join(data)))
                    elif event == "end":
                        return
                    event, data = None, []
                elif line.startswith("event:"):
                    event = line[6:].strip()
                elif line.startswith("data:"):
                    data.append(line[5:].lstrip())

    # ------------------------------------------------------------------ goals and operators
    def set_goal(self, mission_id: str, x: float, y: float, group: int | None = None) -> GoalAccepted:
        path = (
            f"/missions/{mission_id}/goal" if group is None else f"/missions/{mission_id}/groups/{group}/goal"
        )
        return self._call("POST", path, GoalAccepted, {"x": x, "y": y})

    def merge(self, mission_id: str, a: int, b: int) -> MergeAccepted:
        """Ask the monitor to merge groups ``a`` and ``b`` (admin, or the holder of both)."""
        return self._call("POST", f"/missions/{mission_id}/merge", MergeAccepted, {"groups": [a, b]})

    def claims(self, mission_id: str) -> ClaimList:
        return self._call("GET", f"/missions/{mission_id}/claims", ClaimList)

    def claim(self, mission_id: str, group: int) -> ClaimInfo:
        return self._call("POST", f"/missions/{mission_id}/groups/{group}/claim", ClaimInfo)

    def release(self, mission_id: str, group: int) -> ClaimInfo:
        return self._call("POST", f"/missions/{mission_id}/groups/{group}/release", ClaimInfo)

    def reference(self, mission_id: str, group: int, x: float, y: float) -> ReferenceAccepted:
        return self._call(
            "POST", f"/missions/{mission_id}/groups/{group}/reference", ReferenceAccepted, {"x": x, "y": y}
        )

    def waypoints(
        self, mission_id: str, group: int, points, acceptance_radius: float | None = None
    ) -> ReferenceAccepted:
        body: dict = {"waypoints": [{"x": float(x), "y": float(y)} for x, y in points]}
        if acceptance_radius is not None:
            body["acceptance_radius"] = acceptance_radius
        return self._call("POST", f"/missions/{mission_id}/groups/{group}/waypoints", ReferenceAccepted, body)
