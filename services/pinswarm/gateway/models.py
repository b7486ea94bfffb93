"""Typed request and response bodies of the mission-control API (v1).

These pydantic models are the API's contract: the gateway validates every request and serialises every
response with them, the OpenAPI schema at ``/openapi.json`` is generated from them, and the Python client
(``pinswarm.client``) parses responses into them. This module imports only pydantic (no FastAPI, no
zenoh), so a client can use it without the server's dependencies.

Units: metres, seconds, ticks. A point in a response is ``[x, y]``; a point in a request body is
``{"x": .., "y": ..}``. No response ever holds NaN: a value that does not exist is ``null``.

Every number of a request is strict (:data:`Number`, :data:`Integer`): a JSON number, never a boolean
(pydantic's lax mode took ``true`` as 1) nor a string; an integer field takes no fraction (``2.0``
neither). The scenario model (``pinswarm.scenario.model``) is strict in the same way.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, WithJsonSchema, model_validator

from pinswarm.protocol.keys import RUN_ID_PATTERN
from pinswarm.scenario.model import inline_json_schema
from pinswarm.services.pacing import parse_pace  # noqa: F401  (re-exported for the gateway and client)

API_PREFIX = "/api/v1"
MISSION_ID_PATTERN = RUN_ID_PATTERN  # a mission id is its run id: 1-64 of [A-Za-z0-9_.-], no leading "-"
PACE_PATTERN = r"^(fast|realtime(:[0-9]{0,6}(\.[0-9]{0,6})?)?)$"
MissionStatus = Literal["starting", "running", "stopping", "finished", "stopped", "failed"]

# [x, y] and [i, j] as fixed-length arrays (items + min/maxItems rather than tuples' prefixItems, which
# some OpenAPI tools do not read).
Point = Annotated[list[float], Field(min_length=2, max_length=2)]
Edge = Annotated[list[int], Field(min_length=2, max_length=2)]


# Strict numbers of the request bodies: true/false and "1" are refused (422), not read as 1.
Number = Annotated[float, Field(strict=True, allow_inf_nan=False)]
Integer = Annotated[int, Field(strict=True)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


# ----------------------------------------------------------------------------- errors
class ErrorModel(BaseModel):
    """Every 4xx/5xx answer: ``detail`` says what is wrong, naming the field."""

    detail: str
    errors: list[dict[str, Any]] | None = None


# ----------------------------------------------------------------------------- requests
class PointIn(_Model):
    """A position in metres, in the map's frame."""

    x: Number
    y: Number

    def xy(self) -> tuple[float, float]:
        return (float(self.x), float(self.y))


class GoalRequest(PointIn):
    """A goal for one group or for the whole swarm."""


class MergeRequest(_Model):
    """Two groups an operator asks to merge into one (the lower id keeps its id and operator)."""

    groups: list[Integer] = Field(min_length=2, max_length=2, description="[a, b], two different group ids")

    @model_validator(mode="after")
    def _different(self):
        a, b = self.groups
        if a == b or a < 0 or b < 0:
            raise ValueError("groups: two different group ids >= 0")
        return self


class ReferenceRequest(PointIn):
    """An external operator's navigation reference (q_ref of eq 16) for the group it holds."""


class WaypointsRequest(_Model):
    """Waypoints an external operator hands to the gateway; it serves them in order as references,
    advancing once the group's tracked point (the pin, or the centre of a minimal group) is within
    ``acceptance_radius`` (default: the scenario's) of the current one, or already closer to the next
    one (``pinswarm.planning.WaypointFollower``: a group pushed past a waypoint is not steered back)."""

    waypoints: list[PointIn] = Field(min_length=1, max_length=1000)
    acceptance_radius: Number | None = Field(default=None, gt=0, le=100)


class StepRequest(_Model):
    ticks: Integer = Field(default=1, ge=1, le=100_000)


class PaceRequest(_Model):
    pace: str = Field(pattern=PACE_PATTERN, description="fast | realtime | realtime:FACTOR (FACTOR > 0)")


class MissionCreate(_Model):
    """Start a mission: a bundled scenario by name, or an inline scenario (the TOML schema as JSON)."""

    scenario: str | Annotated[dict[str, Any], WithJsonSchema(inline_json_schema())] = Field(
        description="a bundled scenario name (GET /api/v1/scenarios) or an inline scenario mapping "
        "(the scenario format, docs/scenario-format.md; validated with every error at once, 422)"
    )
    overrides: dict[str, Any] = Field(
        default_factory=dict, description='dotted-key overrides, e.g. {"world.duration": 30}'
    )
    seed: Integer | None = Field(default=None, ge=0, le=2**63 - 1)
    duration: Number | None = Field(default=None, gt=0, le=86_400)
    pace: str = Field(
        default="realtime", pattern=PACE_PATTERN, description="fast | realtime | realtime:FACTOR"
    )
    agents_per_process: Integer | None = Field(
        default=None,
        ge=1,
        le=10_000,
        description="agents per agent process (default: one agent process per core, K = ceil(N / cores), "
        "or a deployment's K); every K gives the same run",
    )
    id: str | None = Field(
        default=None, pattern=MISSION_ID_PATTERN, description="mission id (default: m-<random>)"
    )
    foxglove: bool = Field(
        default=False,
        description="also serve the mission live on a Foxglove WebSocket server on 127.0.0.1 (its URL, port "
        "and channels appear in the mission's state as `foxglove`; docs/foxglove.md)",
    )


# ----------------------------------------------------------------------------- missions
class Bounds(BaseModel):
    xmin: float
    xmax: float
    ymin: float
    ymax: float


class CircleObstacle(BaseModel):
    center: Point
    radius: float


class WallObstacle(BaseModel):
    start: Point
    end: Point


class MapInfo(BaseModel):
    """What the page draws under the swarm, and the distances that matter to a goal."""

    bounds: Bounds
    circles: list[CircleObstacle]
    walls: list[WallObstacle]
    areas: list[list[Point]] = Field(
        default=[], description="filled outlines (solid polygons, rectangles); their edges are among walls"
    )
    goal: Point
    r: float = Field(description="interaction range r (m): agents closer than r are linked")
    r_prime: float = Field(description="obstacle safe distance r' (m): goals must keep it")
    acceptance_radius: float


class MissionInfo(BaseModel):
    id: str
    scenario: str
    description: str
    status: MissionStatus
    paused: bool
    pace: str
    created: str
    ended: str | None = None
    n_agents: int
    operators: int
    dt: float
    duration: float
    n_ticks: int
    tick: int | None = Field(default=None, description="latest tick seen from the world")
    time: float | None = None
    agents_per_process: int
    processes: int
    died: list[str] = Field(default_factory=list, description="service processes that died")
    detail: str | None = None
    record: str = Field(description="folder holding the mission's record (run.npz, run.json, mission.json)")
    map: MapInfo


class MissionList(BaseModel):
    missions: list[MissionInfo]


class ScenarioInfo(BaseModel):
    name: str
    description: str


class ScenarioList(BaseModel):
    scenarios: list[ScenarioInfo]


# ----------------------------------------------------------------------------- state
class AgentState(BaseModel):
    id: int
    q: Point
    p: Point
    group: int = Field(description="group id, -1 for a failed agent")
    pin: bool
    minimal: bool
    failed: bool


class GroupState(BaseModel):
    id: int
    members: list[int]
    pin: int = Field(description="the pin's agent id, -1 when the group has none")
    minimal: bool
    operator: int
    goal: Point
    centroid: Point | None
    path: list[Point] = Field(description="the operator's planned waypoints (or the claimant's)")
    waypoint: Point | None = Field(description="the reference in force (current waypoint)")
    waypoint_index: int | None
    status: str | None = Field(description="ok | arrived | no_path | idle | external")
    claimed_by: str | None = None


class FoxgloveChannel(BaseModel):
    topic: str
    type: str = Field(
        description="ROS 2 message type, e.g. geometry_msgs/msg/PoseArray (ros2msg schema, cdr)"
    )


class FoxgloveServer(BaseModel):
    """The mission's live Foxglove WebSocket server (subprotocol foxglove.sdk.v1), on 127.0.0.1 only."""

    url: str
    port: int
    channels: list[FoxgloveChannel] = Field(description="the channels advertised so far (groups add theirs)")


class MissionState(BaseModel):
    """One consistent tick: the world's state with the assignment and references in force at it."""

    mission: str
    status: MissionStatus
    paused: bool
    tick: int
    time: float
    agents: list[AgentState]
    groups: list[GroupState]
    edges: list[Edge] = Field(description="network links: agents within r, minus the edges splits broke")
    broken: list[Edge]
    foxglove: FoxgloveServer | None = Field(
        default=None, description="the live Foxglove server, when the mission was started with foxglove"
    )


class EventModel(BaseModel):
    seq: int = Field(description="position in the mission's event log (for ?since=)")
    tick: int = Field(description="the tick the event takes effect")
    kind: str
    source: str = Field(description="monitor | operator-<i> | gateway")
    data: dict[str, Any]


class EventsPage(BaseModel):
    events: list[EventModel]
    next: int = Field(description="pass as ?since= to get only newer events")


class ConnectivityMetric(BaseModel):
    max: float | None = Field(description="largest m_i of eq 11 over linked agents")
    mean: float | None
    threshold: float


class GroupMetrics(BaseModel):
    id: int
    size: int
    connectivity_max: float | None
    tracking_error: float | None = Field(description="|centroid - current waypoint| (m)")
    pin_effort: float | None = Field(description="|u| of the pin (m/s^2)")


class SafetyMetrics(BaseModel):
    """Run-wide safety figures over every tick the gateway has seen (pinswarm.engine.safety_figures)."""

    d_safe: float = Field(description="the minimum separation the safety layer keeps (m)")
    min_separation: float | None = Field(description="closest approach of two agents so far (m)")
    min_separation_tick: int | None
    min_separation_pair: list[int] | None
    min_clearance: float | None = Field(description="lowest signed obstacle clearance so far (m)")
    min_clearance_tick: int | None
    min_clearance_agent: int | None
    min_clearance_obstacle: str | None
    agent_ticks_below_d_safe: int
    obstacle_penetrations: int = Field(description="agent-ticks inside an obstacle")
    max_penetration_depth: float


class Metrics(BaseModel):
    mission: str
    tick: int
    time: float
    group_count: int
    connectivity: ConnectivityMetric
    tracking_error: float | None = Field(description="of the lead group (the one holding the lowest-id pin)")
    pin_effort: float | None = Field(description="of the lead pin")
    groups: list[GroupMetrics]
    tick_rate: float = Field(description="ticks per second seen over the last two seconds")
    dropped_messages: int
    safety: SafetyMetrics


# ----------------------------------------------------------------------------- commands
class MergeAccepted(BaseModel):
    mission: str
    groups: list[int]
    effective_tick: int = Field(description="the monitor decides the merge with its decision on tick - 1")
    current_tick: int
    margin_ticks: int


class GoalAccepted(BaseModel):
    mission: str
    group: int | None = Field(description="null: the whole swarm")
    goal: Point
    effective_tick: int = Field(description="the tick from which the goal is in force")
    current_tick: int
    margin_ticks: int


class ControlAccepted(BaseModel):
    mission: str
    command: str
    tick: int | None
    paused: bool


class ClaimInfo(BaseModel):
    mission: str
    group: int
    operator: int
    claimant: str
    since_tick: int
    waypoints: list[Point] | None = None
    reference: Point | None = None


class ClaimList(BaseModel):
    claims: list[ClaimInfo]


class ReferenceAccepted(BaseModel):
    mission: str
    group: int
    operator: int
    reference: Point
    current_tick: int
    waypoints: int = Field(default=0, description="number of queued waypoints (0: a single reference)")


# ----------------------------------------------------------------------------- health
class MissionHealth(BaseModel):
    id: str
    status: MissionStatus
    ready: bool = Field(description="every service is alive and state is flowing")
    alive: list[str]
    expected: list[str]
    tick: int | None


class Health(BaseModel):
    status: Literal["ok", "degraded"]
    gateway: Literal["ok"]
    router_reachable: bool
    missions: list[MissionHealth]


__all__ = [
    "API_PREFIX",
    "AgentState",
    "Bounds",
    "CircleObstacle",
    "ClaimInfo",
    "FoxgloveChannel",
    "FoxgloveServer",
    "ClaimList",
    "ConnectivityMetric",
    "ControlAccepted",
    "ErrorModel",
    "EventModel",
    "EventsPage",
    "GoalAccepted",
    "GoalRequest",
    "GroupMetrics",
    "GroupState",
    "Health",
    "Integer",
    "MapInfo",
    "MergeAccepted",
    "MergeRequest",
    "Metrics",
    "SafetyMetrics",
    "MissionCreate",
    "MissionHealth",
    "MissionInfo",
    "MissionList",
    "MissionState",
    "MissionStatus",
    "Number",
    "PaceRequest",
    "PointIn",
    "ReferenceAccepted",
    "ReferenceRequest",
    "ScenarioInfo",
    "ScenarioList",
    "StepRequest",
    "WallObstacle",
    "WaypointsRequest",
    "parse_pace",
]
