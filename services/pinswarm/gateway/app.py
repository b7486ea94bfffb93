"""The FastAPI app of mission control: ``create_app(config)``.

Routes (prefix ``/api/v1``; W = needs a bearer token, A = admin only, H = admin or the group's holder):

==========  ==========================================  ================================================
method      path                                        what
==========  ==========================================  ================================================
GET         /scenarios                                  bundled scenarios
POST  A     /missions                                   start a mission -> 201 MissionInfo
POST  A     /scenarios/parse                            a scenario file's text -> its inline mapping
GET         /missions, /missions/{id}                   list, show
DELETE A    /missions/{id}                              stop it (the record is kept)
POST  A     /missions/{id}/pause | resume | step | pace  world controls -> 202
GET         /missions/{id}/state | metrics | events     the latest consistent tick; the event log
GET         /missions/{id}/stream?rate=&limit=          Server-Sent Events of state
GET         /missions/{id}/health                       the mission's services
POST  A     /missions/{id}/goal                         a goal for the whole swarm -> 202 effective_tick
POST  H     /missions/{id}/groups/{gid}/goal            a goal for one group -> 202 effective_tick
POST  H     /missions/{id}/merge                        merge two groups {"groups": [a, b]} -> 202 tick
GET         /missions/{id}/claims                       who holds which group
POST  W     /missions/{id}/groups/{gid}/claim           an external operator takes the group over
POST  H     /missions/{id}/groups/{gid}/release         hand it back to its RRT operator
POST  W     /missions/{id}/groups/{gid}/reference       (holder) one reference q_ref -> 202
POST  W     /missions/{id}/groups/{gid}/waypoints       (holder) waypoints the gateway serves -> 202
GET         /missions/{id}/history?since=               the sampled past (the page's plots)
GET         /missions/{id}/history/frame?tick=&trail=   one recorded frame and its trail (replay)
GET         /healthz                                    health of gateway, router, missions (no address)
GET         /                                           the web page; /docs, /redoc the API docs (offline)
==========  ==========================================  ================================================

Errors are ``ErrorModel`` bodies: 401 no or unknown token, 403 not yours, 404 unknown id, 409 a state
conflict (ended mission, held group, limits), 422 invalid input (bounds, obstacles, scenario, body),
503 services or router down / no state yet. Every handler is bounded: none waits on zenoh.
"""

import asyncio
import contextlib
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Annotated

from fastapi import Depends, FastAPI, Query, Request
from fastapi import Path as PathParam
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, JSONResponse, Response, StreamingResponse
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from fastapi.staticfiles import StaticFiles
from starlette.exceptions import HTTPException as StarletteHTTPException

from pinswarm.scenario import list_bundled

from .auth import Identity
from .body_shape import JsonShape
from .docs_pages import mount_docs
from .history_api import HistoryRecorder, add_history_routes, recording
from .limits import BodyLimit, StreamSlots, held_stream, stream_key
from .methods import allow_header
from .missions import ApiError, GatewayConfig, Mission, MissionManager
from .models import (
    API_PREFIX,
    MISSION_ID_PATTERN,
    ClaimInfo,
    ClaimList,
    ControlAccepted,
    ErrorModel,
    EventsPage,
    GoalAccepted,
    GoalRequest,
    Health,
    MergeAccepted,
    MergeRequest,
    Metrics,
    MissionCreate,
    MissionHealth,
    MissionInfo,
    MissionList,
    MissionState,
    PaceRequest,
    ReferenceAccepted,
    ReferenceRequest,
    ScenarioInfo,
    ScenarioList,
    StepRequest,
    WaypointsRequest,
    parse_pace,
)
from .scenario_upload import add_upload_route
from .sse import state_events
from .web_security import LOOPBACK_HOSTS, WebSecurityMiddleware

STATIC = Path(__file__).resolve().parent / "static"
_bearer = HTTPBearer(auto_error=False, description="admin or operator token (see docs/mission-control.md)")

_DESCRIPTIONS = {
    401: "no token, or an unknown one",
    403: "the token may not do this (not admin, or not the group's holder)",
    404: "no such mission or group",
    409: "conflict: the mission ended or is not paused, the group is not claimed, or a limit is reached",
    422: "invalid input: malformed body, a point outside the bounds or too close to an obstacle",
    503: "the mission's services or the router are down, or no state has arrived yet",
    413: "the request body is larger than the gateway's limit",
    429: "too many event streams open (in all, or for this token)",
}


def _errors(*codes: int) -> dict:
    return {c: {"model": ErrorModel, "description": _DESCRIPTIONS[c]} for c in codes}


def _json_errors(*codes: int) -> dict:
    """Error answers of a route whose success is not JSON (the stream): name the media type."""
    ref = {"$ref": "#/components/schemas/ErrorModel"}
    return {
        c: {"content": {"application/json": {"schema": ref}}, "description": _DESCRIPTIONS[c]} for c in codes
    }


SSE_EVENT_SCHEMA = {
    "type": "object",
    "description": "one Server-Sent Event: `state` (data: MissionState JSON, id: its tick) or `end` "
    '(data: {"status", "tick"}); a keepalive comment every 5 s without news',
    "properties": {
        "event": {"type": "string", "enum": ["state", "end"]},
        "id": {"type": "string"},
        "data": {"type": "string", "contentMediaType": "application/json"},
        "retry": {"type": "integer"},
    },
}


class EventStreamResponse(StreamingResponse):
    media_type = "text/event-stream"


MissionId = Annotated[str, PathParam(pattern=MISSION_ID_PATTERN, description="mission id")]
GroupId = Annotated[int, PathParam(ge=0, le=2**31, description="group id")]


def create_app(
    config: GatewayConfig, manager: MissionManager | None = None, allowed_hosts: Iterable[str] | None = None
) -> FastAPI:
    """The gateway's app; ``allowed_hosts``: the Host names it answers (default: loopback; see
    :mod:`.web_security`)."""
    mgr = manager or MissionManager(config)
    recorder = HistoryRecorder(mgr)

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI):
        await asyncio.to_thread(mgr.open)
        try:
            with recording(recorder):
                yield
        finally:
            await asyncio.to_thread(mgr.close)

    app = FastAPI(
        title="pinswarm mission control",
        version="1",
        description="Run swarm missions over REST: start them, watch them live, set goals for groups, "
        "take a group over from its RRT operator. Writes need `Authorization: Bearer <token>`.",
        lifespan=lifespan,
        docs_url=None,  # served from local assets by mount_docs (below)
        redoc_url=None,
    )
    app.state.manager = mgr
    # -- JSON bodies' nesting and keys checked before FastAPI parses them (body_shape.py; innermost)
    app.add_middleware(JsonShape)
    # -- web page hardening and the offline API docs (web_security.py, docs_pages.py)
    app.add_middleware(
        WebSecurityMiddleware, hosts=LOOPBACK_HOSTS if allowed_hosts is None else allowed_hosts
    )
    mount_docs(app)
    # -- bounded resources (pinswarm.gateway.limits): bodies before auth and parsing, event streams
    app.add_middleware(BodyLimit, max_bytes=config.max_body_bytes)
    streams = app.state.streams = StreamSlots(config.max_streams, config.max_streams_per_token)

    # ------------------------------------------------------------------ errors
    @app.exception_handler(ApiError)
    async def _api_error(request: Request, exc: ApiError):
        headers = {"WWW-Authenticate": "Bearer"} if exc.status == 401 else None
        return JSONResponse({"detail": exc.detail}, status_code=exc.status, headers=headers)

    @app.exception_handler(RequestValidationError)
    async def _validation_error(request: Request, exc: RequestValidationError):
        errors = [
            {
                "loc": [str(p) for p in e.get("loc", ())],
                "msg": str(e.get("msg", "")),
                "type": str(e.get("type", "")),
            }
            for e in exc.errors()
        ]
        first = errors[0] if errors else {"loc": [], "msg": "invalid request"}
        detail = f"{'.'.join(first['loc']) or 'request'}: {first['msg']}"
        return JSONResponse({"detail": detail, "errors": errors}, status_code=422)

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(request: Request, exc: StarletteHTTPException):
        if exc.status_code == 400:  # a body FastAPI could not even decode: a malformed body like any other
            return JSONResponse({"detail": f"body: {exc.detail} (expected UTF-8 JSON)"}, status_code=422)
        if exc.status_code == 405:  # every method of the path, and OPTIONS answered (methods.py)
            allow = allow_header(app.router.routes, request.url.path)
            if request.method == "OPTIONS" and allow:
                return Response(status_code=204, headers=allow)
            detail = f"method {request.method} not allowed here (allowed: {allow.get('Allow', 'none')})"
            return JSONResponse({"detail": detail}, status_code=405, headers=allow)
        return JSONResponse({"detail": str(exc.detail)}, status_code=exc.status_code, headers=exc.headers)

    # ------------------------------------------------------------------ dependencies
    def identity(creds: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]) -> Identity:
        if creds is None or creds.scheme.lower() != "bearer" or not creds.credentials:
            raise ApiError(401, "missing bearer token: send 'Authorization: Bearer <token>'")
        who = config.tokens.identify(creds.credentials)
        if who is None:
            raise ApiError(401, "unknown token")
        return who

    def admin(who: Annotated[Identity, Depends(identity)]) -> Identity:
        if not who.is_admin:
            raise ApiError(403, f"{who.name!r} is an operator token: this needs the admin token")
        return who

    def mission(mission_id: MissionId) -> Mission:
        return mgr.get(mission_id)

    Admin = Annotated[Identity, Depends(admin)]
    Who = Annotated[Identity, Depends(identity)]
    M = Annotated[Mission, Depends(mission)]

    def readable_state(m: Mission) -> MissionState:
        if m.status == "failed" or m.fatal:
            raise ApiError(503, f"mission {m.id}: services died ({', '.join(m.fatal) or m.detail})")
        if m.status in ("starting", "running") and not mgr.router_reachable:
            raise ApiError(503, "the zenoh router is not reachable")
        with m.lock:
            st = m.state()
        if st is None:
            if m.historical:
                raise ApiError(
                    503, f"mission {m.id} ended before this gateway started; its record is in {m.out}"
                )
            raise ApiError(503, f"mission {m.id} is {m.status}: no state has arrived yet; retry shortly")
        return st

    # ------------------------------------------------------------------ page
    @app.get("/", include_in_schema=False)
    async def index():
        return FileResponse(STATIC / "index.html", media_type="text/html")

    app.mount("/static", StaticFiles(directory=STATIC), name="static")

    @app.get("/healthz", response_model=Health, responses={503: {"model": Health, "description": "degraded"}})
    async def healthz():
        """On the event loop, no thread and no wait: the router's reachability is the supervisor's last
        check (once a second), or False at once when the router process has exited."""
        router_ok = mgr.router_known_reachable()
        missions = [m.health() for m in mgr.list() if m.status in ("starting", "running", "stopping")]
        ok = router_ok and mgr.session is not None
        body = Health(
            status="ok" if ok else "degraded",
            gateway="ok",
            router_reachable=router_ok,
            missions=missions,
        )
        return JSONResponse(body.model_dump(mode="json"), status_code=200 if ok else 503)

    # ------------------------------------------------------------------ missions
    api = API_PREFIX

    @app.get(f"{api}/scenarios", response_model=ScenarioList, tags=["missions"])
    def scenarios():
        return ScenarioList(scenarios=[ScenarioInfo(name=n, description=d) for n, d in list_bundled()])

    @app.post(
        f"{api}/missions",
        status_code=201,
        response_model=MissionInfo,
        responses=_errors(401, 403, 409, 422, 503),
        tags=["missions"],
    )
    async def create_mission(body: MissionCreate, who: Admin):
        m = await asyncio.to_thread(mgr.create, body)
        return m.info()

    @app.get(f"{api}/missions", response_model=MissionList, tags=["missions"])
    def list_missions():
        return MissionList(missions=[m.info() for m in mgr.list()])

    @app.get(
        f"{api}/missions/{{mission_id}}",
        response_model=MissionInfo,
        responses=_errors(404, 422),
        tags=["missions"],
    )
    def show_mission(m: M):
        return m.info()

    @app.delete(
        f"{api}/missions/{{mission_id}}",
        response_model=MissionInfo,
        responses=_errors(401, 403, 404, 422),
        tags=["missions"],
    )
    async def stop_mission(who: Admin, m: M):
        await asyncio.to_thread(mgr.stop, m)  # publishes the stop command: never on the event loop
        for _ in range(80):  # up to 4 s for the world to save its record and the services to end
            if m.status not in ("starting", "running", "stopping"):
                break
            await asyncio.sleep(0.05)
        return m.info()

    def _control(m: Mission, command: str, args: dict | None = None) -> ControlAccepted:
        mgr.control_world(m, command, args)
        return ControlAccepted(mission=m.id, command=command, tick=m.latest_tick, paused=m.paused)

    ctl = _errors(401, 403, 404, 409, 422, 503)

    def control_route(command: str):
        """POST .../missions/{id}/<command>: 202 with the tick it was sent at (tag "control")."""
        return app.post(
            f"{api}/missions/{{mission_id}}/{command}",
            status_code=202,
            response_model=ControlAccepted,
            responses=ctl,
            tags=["control"],
        )

    @control_route("pause")
    def pause(who: Admin, m: M):
        return _control(m, "pause")

    @control_route("resume")
    def resume(who: Admin, m: M):
        return _control(m, "resume")

    @control_route("step")
    def step(who: Admin, m: M, body: StepRequest | None = None):
        return _control(m, "step", {"ticks": (body or StepRequest()).ticks})

    @control_route("pace")
    def pace(who: Admin, m: M, body: PaceRequest):
        try:
            factor = parse_pace(body.pace)
        except ValueError as exc:
            raise ApiError(422, str(exc)) from None
        out = _control(m, "pace", {"factor": factor})
        m.pace = body.pace
        return out

    # ------------------------------------------------------------------ state
    @app.get(
        f"{api}/missions/{{mission_id}}/state",
        response_model=MissionState,
        responses=_errors(404, 422, 503),
        tags=["state"],
    )
    def state(m: M):
        return readable_state(m)

    @app.get(
        f"{api}/missions/{{mission_id}}/metrics",
        response_model=Metrics,
        responses=_errors(404, 422, 503),
        tags=["state"],
    )
    def metrics(m: M):
        readable_state(m)
        with m.lock:
            out = m.snapshot.metrics(time.monotonic())
        if out is None:
            raise ApiError(503, f"mission {m.id}: no state has arrived yet")
        return out

    @app.get(
        f"{api}/missions/{{mission_id}}/events",
        response_model=EventsPage,
        responses=_errors(404, 422),
        tags=["state"],
    )
    def events(
        m: M,
        since: Annotated[int, Query(ge=0, le=2**62, description="first seq to return")] = 0,
        limit: Annotated[int, Query(ge=1, le=5000)] = 1000,
        kind: Annotated[str | None, Query(max_length=64, description="only events of this kind")] = None,
    ):
        with m.lock:
            evs, nxt = m.snapshot.events_since(since, limit, kind)
        return EventsPage(events=evs, next=nxt)

    @app.get(
        f"{api}/missions/{{mission_id}}/stream",
        response_class=EventStreamResponse,
        responses={
            200: {"content": {"text/event-stream": {"schema": SSE_EVENT_SCHEMA}}, "description": "SSE"},
            **_json_errors(404, 422, 429, 503),
        },
        tags=["state"],
    )
    async def stream(
        request: Request,
        m: M,
        rate: Annotated[float, Query(gt=0, le=50, description="states per second, at most")] = 5.0,
        limit: Annotated[
            int | None, Query(ge=1, le=10**9, description="close after this many states")
        ] = None,
    ):
        readable_state(m)
        cache: dict = {}

        def get_state():
            try:
                st = readable_state(m)
            except ApiError:
                return None
            if cache.get("obj") is not st:
                cache["obj"], cache["json"] = st, m.state_json(st)
            return st.tick, cache["json"]

        key = stream_key(request.headers, request.query_params, config.tokens)
        if not streams.acquire(key):
            raise ApiError(429, streams.refusal())
        gen = held_stream(
            state_events(get_state, lambda: m.live, lambda: m.status, rate, limit, request.is_disconnected),
            lambda: streams.release(key),
        )
        return EventStreamResponse(gen, headers={"Cache-Control": "no-store", "X-Accel-Buffering": "no"})

    @app.get(
        f"{api}/missions/{{mission_id}}/health",
        response_model=MissionHealth,
        responses=_errors(404, 422),
        tags=["state"],
    )
    def mission_health(m: M):
        return m.health()

    # ------------------------------------------------------------------ goals
    goal_errs = _errors(401, 403, 404, 409, 422, 503)

    @app.post(
        f"{api}/missions/{{mission_id}}/goal",
        status_code=202,
        response_model=GoalAccepted,
        responses=goal_errs,
        tags=["goals"],
    )
    def swarm_goal(who: Admin, m: M, body: GoalRequest):
        at, current, margin = mgr.set_goal(m, None, body.x, body.y)
        return GoalAccepted(
            mission=m.id,
            group=None,
            goal=body.xy(),
            effective_tick=at,
            current_tick=current,
            margin_ticks=margin,
        )

    @app.post(
        f"{api}/missions/{{mission_id}}/groups/{{gid}}/goal",
        status_code=202,
        response_model=GoalAccepted,
        responses=goal_errs,
        tags=["goals"],
    )
    def group_goal(who: Who, m: M, gid: GroupId, body: GoalRequest):
        if not who.is_admin:
            with m.lock:
                mgr.require_live(m)
                mgr.held_claim(m, gid, who, admin_may=True)
        at, current, margin = mgr.set_goal(m, gid, body.x, body.y)
        return GoalAccepted(
            mission=m.id,
            group=gid,
            goal=body.xy(),
            effective_tick=at,
            current_tick=current,
            margin_ticks=margin,
        )

    @app.post(
        f"{api}/missions/{{mission_id}}/merge",
        status_code=202,
        response_model=MergeAccepted,
        responses=goal_errs,
        tags=["goals"],
    )
    def merge_groups(who: Who, m: M, body: MergeRequest):
        """Merge two groups (admin, or the holder of both); the monitor decides it with the tick before
        ``effective_tick`` and logs a ``merge`` event (or ``merge_refused`` if a group is gone by then)."""
        a, b = body.groups
        if not who.is_admin:
            with m.lock:
                mgr.require_live(m)
                for gid in (a, b):
                    mgr.held_claim(m, gid, who, admin_may=True)
        at, current, margin = mgr.request_merge(m, a, b)
        return MergeAccepted(
            mission=m.id, groups=[a, b], effective_tick=at, current_tick=current, margin_ticks=margin
        )

    # ------------------------------------------------------------------ operators
    @app.get(
        f"{api}/missions/{{mission_id}}/claims",
        response_model=ClaimList,
        responses=_errors(404, 422),
        tags=["operators"],
    )
    def claims(m: M):
        with m.lock:
            return ClaimList(claims=[mgr.claim_info(m, g, c) for g, c in sorted(m.claims.items())])

    @app.post(
        f"{api}/missions/{{mission_id}}/groups/{{gid}}/claim",
        response_model=ClaimInfo,
        responses=_errors(401, 403, 404, 409, 422, 503),
        tags=["operators"],
    )
    def claim(who: Who, m: M, gid: GroupId):
        info, _new = mgr.claim(m, gid, who.name)
        return info

    @app.post(
        f"{api}/missions/{{mission_id}}/groups/{{gid}}/release",
        response_model=ClaimInfo,
        responses=_errors(401, 403, 404, 409, 422, 503),
        tags=["operators"],
    )
    def release(who: Who, m: M, gid: GroupId):
        return mgr.release(m, gid, who)

    @app.post(
        f"{api}/missions/{{mission_id}}/groups/{{gid}}/reference",
        status_code=202,
        response_model=ReferenceAccepted,
        responses=_errors(401, 403, 404, 409, 422, 503),
        tags=["operators"],
    )
    def reference(who: Who, m: M, gid: GroupId, body: ReferenceRequest):
        c = mgr.reference(m, gid, who, body.x, body.y)
        return ReferenceAccepted(
            mission=m.id, group=gid, operator=c.operator, reference=c.reference, current_tick=m.latest_tick
        )

    @app.post(
        f"{api}/missions/{{mission_id}}/groups/{{gid}}/waypoints",
        status_code=202,
        response_model=ReferenceAccepted,
        responses=_errors(401, 403, 404, 409, 422, 503),
        tags=["operators"],
    )
    def waypoints(who: Who, m: M, gid: GroupId, body: WaypointsRequest):
        c = mgr.waypoints(m, gid, who, [w.xy() for w in body.waypoints], body.acceptance_radius)
        return ReferenceAccepted(
            mission=m.id,
            group=gid,
            operator=c.operator,
            reference=c.reference,
            current_tick=m.latest_tick,
            waypoints=len(c.waypoints or ()),
        )

    # ------------------------------------------------------------------ history, scenario files (own modules)
    add_history_routes(app, mgr, recorder, _errors)
    add_upload_route(app, Admin, _errors)
    return app
