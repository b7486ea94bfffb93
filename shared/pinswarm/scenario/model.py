"""The scenario format declared once: one pydantic model per TOML table, each key with its type, default,
documented range and meaning.

Everything else reads these models: validation (:func:`pinswarm.scenario.schema.parse_scenario` runs
them first, then the checks that span tables), the JSON Schema for editors (:func:`json_schema`), the
ranges table of ``docs/scenario-format.md`` (:func:`ranges_table`), the template printed by
``pinswarm scenarios show`` and the gateway's OpenAPI.

Rules common to every key: numbers are finite (no NaN, no inf) and integers are accepted wherever a
number is; booleans are never numbers and numbers never booleans; strings are never numbers; every key
not declared here is an error ("did you mean ...?"). The method names of ``control.pin_selection`` and
``control.planner`` come from their registries (:mod:`pinswarm.registry`), so a plug-in's method is
accepted as soon as its module is imported (``plugins = [...]``); so do the tables of ``[obstacles]``, one
array of tables per registered shape (:mod:`pinswarm.shapes`, built by :func:`scenario_file`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field, Strict, create_model

from pinswarm.params import MODELS, Params

# ------------------------------------------------------------------------------------- documented limits
FORMAT_VERSION = 1
COORD_MAX = 1e6  # m: every coordinate lies in [-COORD_MAX, COORD_MAX]
MAX_AGENTS = 100_000
MAX_OBSTACLES = 10_000  # per kind
MAX_WAYPOINTS = 10_000
MAX_PLUGINS = 16
DEFAULT_DT = 0.02
DT_MIN = 1e-4  # s
DT_RECOMMENDED = 0.05
DT_MAX = 0.06  # s: explicit Euler on the alignment term is unstable above
DURATION_MAX = 86_400.0  # s (one day)
DELAY_MAX = 60.0  # s
DEBOUNCE_MAX = 3_600.0  # s
SPEED_MAX = 1_000.0  # m/s, initial velocities
RADIUS_MAX = 1_000.0  # m: acceptance radius
SPACING_MIN, SPACING_MAX = 0.01, 1_000.0  # m: waypoint spacing
ITERATIONS_MAX = 200_000
HORIZON_MAX = 1_000_000
RECORD_EVERY_MAX = 1_000_000
JITTER_MAX = 100.0
ATTEMPTS_MAX = 100_000
SEED_MAX = 2**63 - 1
NAME_PATTERN = r"^[A-Za-z0-9_][A-Za-z0-9_.,+=@-]{0,127}$"
NAME_CHARS = "letters, digits and _ . , + = @ - (not first: . , + = @ -), at most 128"
DESCRIPTION_MAX = 10_000
PLUGIN_PATTERN = r"^[A-Za-z0-9_./-]{1,256}$"

START_MODES = ("random-connected", "lattice")
PLAN_CLEARANCES = ("footprint", "r_prime")
WAYPOINT_ORIGINS = ("absolute", "centroid")
WAYPOINT_ADVANCES = ("auto", "pin", "centroid", "progress")
SPEED_MAX = 100.0  # m/s: a reference speed (eq 16's p_goal)


# ------------------------------------------------------------------------------------------------ types
def Num(*, gt=None, ge=None, lt=None, le=None, description: str = "", **extra) -> Any:
    """A finite number (an int is taken as a float), never a boolean or a string."""
    return Annotated[
        float,
        Strict(),
        Field(allow_inf_nan=False, gt=gt, ge=ge, lt=lt, le=le, description=description, **extra),
    ]


def Int(*, ge=None, le=None, description: str = "", **extra) -> Any:
    """An integer, never a boolean or a float (``2.0`` is refused: counts are whole by declaration)."""
    return Annotated[int, Strict(), Field(ge=ge, le=le, description=description, **extra)]


Bool = Annotated[bool, Strict()]
Str = Annotated[str, Strict()]
Coord = Num(ge=-COORD_MAX, le=COORD_MAX)


def _point_shape(value: Any) -> Any:
    if not isinstance(value, list) or len(value) != 2:
        raise ValueError(f"must be a point [x, y], got {_short(value)}")
    return value


Point = Annotated[list[Coord], BeforeValidator(_point_shape), Field(min_length=2, max_length=2)]


def _short(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _registered(registry_name: str):
    """An AfterValidator accepting the names of one registry (looked up at validation time)."""

    def check(value: str) -> str:
        from pinswarm.registry import registry

        names = registry(registry_name).names()
        if value not in names:
            import difflib

            close = difflib.get_close_matches(value, names, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ValueError(f"must be one of {', '.join(map(repr, names))}; got {_short(value)}{hint}")
        return value

    return AfterValidator(check)


def _enum_of(registry_name: str):
    def extra(schema: dict) -> None:
        from pinswarm.registry import registry

        names = list(registry(registry_name).names())
        if names:  # an empty enum would admit nothing (no plug-in registered yet)
            schema["enum"] = names

    return extra


class Table(BaseModel):
    """A TOML table: unknown keys are errors."""

    model_config = ConfigDict(extra="forbid", validate_default=False)


class Rect(Table):
    """A rectangle ``{xmin, xmax, ymin, ymax}`` with ``xmin < xmax`` and ``ymin < ymax`` (m)."""

    xmin: Coord
    xmax: Coord
    ymin: Coord
    ymax: Coord


# ------------------------------------------------------------------------------------------------ tables
class ScenarioMeta(Table):
    name: Annotated[str, Strict(), Field(pattern=NAME_PATTERN)] | None = Field(
        default=None,
        description=f"run name, also the default output folder runs/<name> ({NAME_CHARS}); "
        "default: the file name, made safe",
    )
    description: Annotated[str, Strict(), Field(max_length=DESCRIPTION_MAX)] = ""


class Agents(Table):
    count: Int(ge=1, le=MAX_AGENTS, description="number of agents")
    positions: Annotated[list[Point], Field(min_length=1, max_length=MAX_AGENTS)] | None = Field(
        default=None, description="explicit start, one point per agent (exclusive with region)"
    )
    region: Rect | None = Field(default=None, description="generated start inside this rectangle")
    start: Literal[START_MODES] = Field(default="random-connected", description="generated start mode")
    jitter: Num(ge=0.0, le=JITTER_MAX, description="lattice jitter (m)") = 0.1
    max_attempts: Int(ge=1, le=ATTEMPTS_MAX, description="draws before giving up") = 1000
    velocity: Any = Field(
        default=None,
        description="initial velocity [vx, vy] for all, or one per agent (m/s); default [0, 0]",
        json_schema_extra={"type": "array"},
    )


class Goal(Table):
    position: Point | None = Field(default=None, description="the swarm goal; default: the last waypoint")


def _dt_floor(dt: float) -> float:
    if dt < DT_MIN:
        raise ValueError(f"must be >= {DT_MIN:g} s, got {dt!r}")
    return dt


class World(Table):
    bounds: Rect = Field(description="the map")
    dt: Annotated[
        Num(
            gt=0.0,
            le=DT_MAX,
            description=f"time step (s); >= {DT_MIN:g}, <= {DT_RECOMMENDED} advised",
            json_schema_extra={"minimum": DT_MIN},
        ),
        AfterValidator(_dt_floor),
    ] = DEFAULT_DT
    duration: Num(gt=0.0, le=DURATION_MAX, description="simulated time (s)")
    comm_delay: (
        Num(ge=0.0, le=DELAY_MAX, description="per-link delay Δt of eq 14 (s), a multiple of dt") | None
    ) = Field(default=None, description="default: dt")
    record_every: Int(ge=1, le=RECORD_EVERY_MAX, description="record one tick in this many") = 1


class Control(Table):
    operators: Int(ge=1, le=MAX_AGENTS, description="operators (at most count)") = 1
    pin_selection: Annotated[
        str, Strict(), _registered("pin_selection"), Field(json_schema_extra=_enum_of("pin_selection"))
    ] = "gramian"
    gramian_horizon: (
        Int(ge=1, le=HORIZON_MAX, description="eq 12 horizon T; default: the group size") | None
    ) = None
    split: Bool = True
    split_debounce: Num(ge=0.0, le=DEBOUNCE_MAX, description="s") = 0.2
    acceptance_radius: Num(gt=0.0, le=RADIUS_MAX, description="a waypoint is reached within it (m)") = 0.5
    waypoint_spacing: Num(ge=SPACING_MIN, le=SPACING_MAX, description="planned paths resampled at it (m)") = (
        1.0
    )
    planner: Annotated[
        str, Strict(), _registered("planner"), Field(json_schema_extra=_enum_of("planner"))
    ] = "rrt"
    planner_max_iterations: Int(ge=1, le=ITERATIONS_MAX, description="samples per plan") = 20000
    planner_refine: Bool = False
    plan_clearance: Literal[PLAN_CLEARANCES] = "footprint"
    informed: Bool = False
    waypoint_advance: Literal[WAYPOINT_ADVANCES] = Field(
        default="auto",
        description="which point must reach a waypoint before the next is served: auto (progress under "
        "the safe model with a planned path, else pin), pin, centroid or progress",
    )
    reference_speed: Num(
        ge=0.0, le=SPEED_MAX, description="eq 16's p_goal along the path (m/s; 0 as in the paper)"
    ) = 0.0
    terms: Annotated[
        list[
            Annotated[
                str,
                Strict(),
                _registered("controller_term"),
                Field(json_schema_extra=_enum_of("controller_term")),
            ]
        ],
        Field(max_length=MAX_PLUGINS, description="extra controller terms added to eq 17 (plug-ins)"),
    ] = []


# Params (Table 1 and errata): the names, types and defaults are Params' own; the ranges are declared
# here (Params.__post_init__ adds the checks across parameters, e.g. r > d).
GAIN_MAX = 1_000.0
LENGTH_MAX = 100.0  # m
_PARAM_RANGES: dict[str, dict[str, float]] = {
    **{k: {"gt": 0.0, "le": GAIN_MAX} for k in "c1_alpha c2_alpha c1_beta c2_beta c1_gamma c2_gamma".split()},
    **{
        k: {"gt": 0.0, "le": GAIN_MAX}
        for k in ("c1_vn", "c2_vn", "a", "b", "connectivity_threshold", "u_max")
    },
    **{k: {"gt": 0.0, "le": LENGTH_MAX} for k in ("d", "r", "d_prime", "r_prime")},
    **{k: {"gt": 0.0, "lt": 1.0} for k in ("epsilon", "h")},
    **{k: {"ge": 0.0, "le": LENGTH_MAX} for k in ("d_safe", "clearance")},
    "brake_share": {"gt": 0.0, "le": 1.0},
}
_PARAM_CHOICES = {"gamma_form": ("eq16", "eq3"), "model": MODELS}


def _param_field(f: dataclasses.Field) -> tuple[Any, Any]:
    if f.name in _PARAM_CHOICES:
        return (Literal[_PARAM_CHOICES[f.name]], f.default)
    return (Num(**_PARAM_RANGES[f.name]), f.default)


ParamsTable = create_model(
    "ParamsTable",
    __base__=Table,
    __doc__="Any field of pinswarm.params.Params (Table 1 and errata).",
    **{f.name: _param_field(f) for f in dataclasses.fields(Params)},
)


class AgentFault(Table):
    id: Int(ge=0, le=MAX_AGENTS, description="agent id, 0..count-1")
    at: Num(ge=0.0, le=DURATION_MAX, description="the agent fails at tick round(at / dt) (s)")


class Faults(Table):
    agent: Annotated[list[AgentFault], Field(max_length=MAX_AGENTS)] = []


class Waypoints(Table):
    path: Annotated[list[Point], Field(min_length=1, max_length=MAX_WAYPOINTS)]
    origin: Literal[WAYPOINT_ORIGINS] = "absolute"


class Resolved(Table):
    """Derived values written by ``Scenario.to_dict``; checked against what the scenario resolves to."""

    n_agents: Int() | None = None
    n_ticks: Int() | None = None
    delay_ticks: Int() | None = None
    split_debounce_ticks: Int() | None = None
    n_min: Int() | None = None
    faults: (
        Annotated[
            list[Annotated[list[Int()], Field(min_length=2, max_length=2)]], Field(max_length=MAX_AGENTS)
        ]
        | None
    ) = None
    start: Str | None = None
    source: Str | None = None


class _ScenarioFileBase(Table):
    """A whole scenario file (format 1); ``obstacles`` is filled in from the shape registry by
    :func:`scenario_file`."""

    format: Int(ge=1, le=FORMAT_VERSION, description="schema version") = FORMAT_VERSION
    seed: Int(ge=0, le=SEED_MAX, description="every random draw derives from it") = 0
    plugins: Annotated[
        list[Annotated[str, Strict(), Field(pattern=PLUGIN_PATTERN)]], Field(max_length=MAX_PLUGINS)
    ] = Field(
        default=[],
        description="modules imported before validation (dotted names, or .py paths relative to the file)",
    )
    scenario: ScenarioMeta = ScenarioMeta()
    agents: Agents
    obstacles: Any = None  # replaced by scenario_file(): one array of tables per registered shape
    goal: Goal = Goal()
    world: World
    control: Control = Control()
    params: ParamsTable = ParamsTable()  # type: ignore[valid-type]
    faults: Faults = Faults()
    waypoints: Waypoints | None = None
    resolved: Resolved | None = None


_FILES: dict[type, type[Table]] = {}


def scenario_file() -> type[Table]:
    """The model of a whole scenario file (format 1), its ``[obstacles]`` table holding one array of tables
    per registered obstacle shape (:mod:`pinswarm.shapes`); rebuilt when a shape is registered.
    ``ScenarioFile`` (a module attribute) is the same."""
    from pinswarm.shapes import obstacles_table

    obstacles = obstacles_table()
    model = _FILES.get(obstacles)
    if model is None:
        model = _FILES[obstacles] = create_model(
            "ScenarioFile",
            __base__=_ScenarioFileBase,
            __doc__="A whole scenario file (format 1).",
            obstacles=(obstacles, obstacles()),
        )
    return model


def __getattr__(name: str) -> Any:
    if name == "ScenarioFile":
        return scenario_file()
    if name == "Obstacles":
        from pinswarm.shapes import obstacles_table

        return obstacles_table()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# ------------------------------------------------------------------------------------- derived artefacts
def json_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a scenario file, for editors (``pinswarm scenarios schema``)."""
    schema = scenario_file().model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "pinswarm scenario (format 1)"
    return schema


def inline_json_schema() -> dict[str, Any]:
    """:func:`json_schema` with every ``$ref`` replaced by its definition (no ``$defs``), so it can sit
    inside another schema, e.g. the gateway's OpenAPI (``MissionCreate.scenario``)."""
    schema = scenario_file().model_json_schema()
    defs = schema.pop("$defs", {})

    def resolve(node: Any) -> Any:
        if isinstance(node, dict):
            if "$ref" in node:
                return resolve(
                    {
                        **defs[node["$ref"].rsplit("/", 1)[-1]],
                        **{k: v for k, v in node.items() if k != "$ref"},
                    }
                )
            return {k: resolve(v) for k, v in node.items()}
        if isinstance(node, list):
            return [resolve(v) for v in node]
        return node

    return resolve(schema)


def tables() -> dict[str, type[Table]]:
    """Every table of the format by its dotted TOML name (arrays of tables end in ``[]``)."""
    out: dict[str, type[Table]] = {}

    def walk(model: type[Table], prefix: str) -> None:
        out[prefix] = model
        for name, info in model.model_fields.items():
            sub, is_list = _table_type(info.annotation)
            if sub is not None:
                walk(sub, f"{prefix}.{name}".lstrip(".") + ("[]" if is_list else ""))

    walk(scenario_file(), "")
    return out


def _table_type(annotation: Any) -> tuple[type[Table] | None, bool]:
    """The Table class inside an annotation (through Optional / list / Annotated), and whether in a list."""
    import typing

    if isinstance(annotation, type) and issubclass(annotation, Table):
        return annotation, False
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin is Annotated:
        return _table_type(args[0])
    if origin is list and args:
        sub, _ = _table_type(args[0])
        return sub, sub is not None
    for arg in args:
        sub, is_list = _table_type(arg)
        if sub is not None:
            return sub, is_list
    return None, False


def _constraints(info) -> dict[str, Any]:
    found: dict[str, Any] = {}
    stack = list(info.metadata)
    import typing

    ann = info.annotation
    while True:  # constraints may sit inside Optional[Annotated[...]]
        args = typing.get_args(ann)
        if typing.get_origin(ann) is Annotated:
            stack.extend(args[1:])
            ann = args[0]
        elif args and type(None) in args:
            ann = next(a for a in args if a is not type(None))
        else:
            break
    for meta in stack:
        for key in ("gt", "ge", "lt", "le", "min_length", "max_length", "pattern"):
            value = getattr(meta, key, None)
            if value is not None:
                found[key] = value
        if getattr(meta, "allow_inf_nan", None) is False:
            found["finite"] = True
        if getattr(meta, "metadata", None):
            for sub in meta.metadata:
                for key in ("gt", "ge", "lt", "le", "min_length", "max_length", "pattern"):
                    value = getattr(sub, key, None)
                    if value is not None:
                        found[key] = value
    return found


def _fmt(x: Any) -> str:
    if isinstance(x, float) and math.isfinite(x) and x == int(x) and abs(x) < 1e15:
        return f"{int(x):,}".replace(",", " ") if abs(x) >= 10_000 else f"{x:g}"
    if isinstance(x, int):
        return f"{x:,}".replace(",", " ") if abs(x) >= 10_000 else str(x)
    return f"{x:g}" if isinstance(x, float) else str(x)


def field_range(info) -> str:
    """The documented range of one key, e.g. ``(0, 0.06]`` or ``1 .. 100 000``."""
    c = _constraints(info)
    lo = ("(" + _fmt(c["gt"])) if "gt" in c else ("[" + _fmt(c["ge"])) if "ge" in c else None
    hi = (_fmt(c["lt"]) + ")") if "lt" in c else (_fmt(c["le"]) + "]") if "le" in c else None
    if lo or hi:
        return f"{lo or '(-inf'}, {hi or 'inf)'}"
    if "max_length" in c or "min_length" in c:
        return f"{c.get('min_length', 0)} .. {_fmt(c.get('max_length', 'any'))} items"
    if "pattern" in c:
        return f"pattern {c['pattern']}"
    import typing

    args = typing.get_args(info.annotation)
    if typing.get_origin(info.annotation) is Literal:
        return "one of " + ", ".join(map(str, args))
    extra = info.json_schema_extra
    if callable(extra):  # a registry's names
        schema: dict = {}
        extra(schema)
        return "one of " + ", ".join(schema.get("enum", ())) + " (registry)"
    if info.annotation is bool or bool in args:
        return "true / false"
    return ""


def ranges_table() -> str:
    """The Markdown table of every key's type, default and range (kept in ``docs/scenario-format.md``)."""
    from pydantic_core import PydanticUndefined

    rows = ["| key | default | range |", "|---|---|---|"]
    for prefix, model in tables().items():
        for name, info in model.model_fields.items():
            if _table_type(info.annotation)[0] is not None:
                continue
            key = f"{prefix}.{name}".lstrip(".")
            default = "required" if info.default is PydanticUndefined else repr(info.default)
            default = {"None": "absent", "True": "true", "False": "false"}.get(default, default)
            rng = field_range(info)
            extra = getattr(info, "json_schema_extra", None)
            if isinstance(extra, dict) and "minimum" in extra:
                rng = rng.replace("(0,", f"[{_fmt(extra['minimum'])},", 1)
            rows.append(f"| `{key}` | {default.replace('|', '/')} | {rng.replace('|', '/')} |")
    return "\n".join(rows) + "\n"
