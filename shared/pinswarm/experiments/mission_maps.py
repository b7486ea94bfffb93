"""Seeded generator of mission maps nobody tuned (issue 11): obstacle maps in families, a start, a goal.

:func:`generate` ``(family, n_agents, operators, start, seed)`` returns a :class:`Mission`: a scenario
mapping that :func:`pinswarm.scenario.parse_scenario` accepts, and what the generator drew (the route
the project's planner found, the duration, how many draws it took). Pure: everything comes from
``child_rng(seed, "mission-map", draw)``; nothing is read from or written to disk.

Layout (drawn in a canonical frame, travel along +x, then mapped by one of the 8 symmetries of the
square, so the start may lie on any side and the lattice rows meet the travel direction at 0 or 90°):

* swarm scale ``rho = 0.6·d·√N``; arrival radius ``R = max(2 m, rho + 0.5 m)`` (:func:`arrival_radius`);
* start region: a square on the left, side ``1.2·d·√N + 1 m`` for a lattice, ``√(N / density)`` with a
  density of 1.0-1.5 agents/m² for a random connected start; its height on the map is drawn;
* start: ``"lattice"`` is the scenario format's jittered triangular lattice (spacing d, jitter 0.1 m);
  ``"random-connected"`` is drawn here and written as explicit positions: uniform in the region, each
  point redrawn while it lies closer than ``d_safe`` to an earlier one (a hard core, so that no run
  starts in a collision), the whole draw repeated until the proximity graph (range r) is connected;
* arena: the obstacle zone after the start region, 8-16 m long (mixed maps: 1.4 times that); map
  height 12 m or more (at least twice the start side + 6 m and 2R + 4 m) plus 0-10 m;
* goal: beyond the arena, at a drawn height.

Every obstacle keeps ``r`` (the sensing range, 1.3 m) away from the start region and ``R + 0.3 m``
from the goal, so the start is clear and the arrival disc is free; an obstacle that does not is drawn
again. Walls that cross the map (gaps, corridor closures, slalom walls) run 2 m past the map's edge.

Families (all sizes, positions, orientations and widths drawn; ``rp = r'``):

* ``circles`` — circles of radius 0.4-2.5 m over the arena until they cover 5-20 % of it (overlaps
  allowed);
* ``corridor`` — a corridor of wall segments (1-3 legs, slopes up to 1) of width ``2rp + 0.4`` to
  ``max(2rp + 1, 2rho + 1)`` m, its entrance closed off by walls to both map edges;
* ``gap`` — 1 or 2 walls across the map, tilted up to 35° from the cross direction, each with a gap of
  ``2rp + 0.3`` to ``2rho + 2`` m at a drawn place;
* ``trap`` — a U (inner width ``(1-2)·2rho + 1`` m, depth 0.6-1.4 times that) whose mouth faces the
  start: its back wall centred near the straight line from the start to the goal, its axis along that
  line turned by up to 25°;
* ``slalom`` — 2-5 walls alternately from the two map edges, each reaching 45-80 % across, tilted up to
  15°;
* ``mixed`` — the arena cut into 2 or 3 zones, each holding an element of a different other family.

Route check: the map is kept only when the scenario parses (the start can be drawn) and the project's
planner (the scenario's, Algorithm 1 RRT with the inflation the operators use, r') finds a route from
the start centroid to the goal within its iteration budget; otherwise the whole map is drawn again (at
most ``MAX_DRAWS`` times). A map the planner misses although a route exists is dropped too: the
missions are, if anything, biased towards maps with routes the planner finds.

Duration: the route length at ``SPEED`` (0.3 m/s) plus ``SLACK`` (20 s), rounded up to a multiple of
``DURATION_STEP`` (20 s, so that missions share batches), between ``DURATION_MIN`` (40 s) and
``DURATION_CAP`` (180 s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pinswarm.arrival import arrival_radius as summary_arrival_radius
from pinswarm.experiments.defaults import FAMILIES

__all__ = [
    "DURATION_CAP",
    "FAMILIES",
    "MAX_OPERATORS",
    "SIZES",
    "START_KINDS",
    "Mission",
    "MissionSpec",
    "arrival_radius",
    "duration_for",
    "generate",
    "hard_core_start",
    "start_clearance",
    "swarm_radius",
]

SIZES = (10, 20, 40, 60)
START_KINDS = ("lattice", "random-connected")
MAX_OPERATORS = 4

SPEED = 0.3  # m/s: nominal speed along the planned route (the duration's yardstick)
SLACK = 20.0  # s added to the route time
DURATION_STEP = 20.0  # s: durations are multiples of it (missions with equal durations share batches)
DURATION_MIN = 40.0
DURATION_CAP = 180.0
DT = 0.02
RECORD_EVERY = 5  # ticks between recorded rows (0.1 s)
ACCEPTANCE_RADIUS = 1.0  # m, as in paper-navigation
MAX_DRAWS = 60  # whole-map draws before giving up
ELEMENT_TRIES = 30  # redraws of one element (or one circle) that violates the start/goal clearance
WALL_OVERHANG = 2.0  # m: walls across the map run this far past its edges
ARENA = (8.0, 16.0)  # m: length of the obstacle zone along the travel direction
MIXED_STRETCH = 1.4
DENSITY = (1.0, 1.5)  # agents per m² of a random connected start
START_ATTEMPTS = 2000  # random connected draws before the map is drawn again
POINT_TRIES = 200  # redraws of one start point closer than d_safe to an earlier one
GOAL_MARGIN = 0.3  # m beyond the arrival radius kept free around the goal
EDGE = 1.0  # m between the start region / goal disc and the map edge


def swarm_radius(n_agents: int, d: float = 1.0) -> float:
    """The swarm's scale ``0.6·d·√N`` (m): about the radius of a lattice of N agents at spacing d."""
    return 0.6 * d * math.sqrt(n_agents)


def arrival_radius(n_agents: int, d: float = 1.0) -> float:
    """The issue's arrival radius ``max(2 m, 0.6·d·√N + 0.5 m)``: the run summary's own
    (:func:`pinswarm.arrival.arrival_radius`), so the study and the summary judge arrival alike."""
    return summary_arrival_radius(n_agents, d)


def duration_for(route_length: float) -> float:
    """Route time at ``SPEED`` plus ``SLACK``, rounded up to ``DURATION_STEP``, in [MIN, CAP] (s)."""
    raw = route_length / SPEED + SLACK
    stepped = math.ceil(raw / DURATION_STEP - 1e-9) * DURATION_STEP
    return float(min(DURATION_CAP, max(DURATION_MIN, stepped)))


@dataclass(frozen=True)
class MissionSpec:
    """What a mission is drawn from."""

    family: str
    n_agents: int
    operators: int
    start: str
    seed: int

    def __post_init__(self) -> None:
        if self.family not in FAMILIES:
            raise ValueError(f"family must be one of {FAMILIES}, got {self.family!r}")
        if self.start not in START_KINDS:
            raise ValueError(f"start must be one of {START_KINDS}, got {self.start!r}")
        if not (isinstance(self.n_agents, int) and self.n_agents >= 2):
            raise ValueError(f"n_agents must be an int >= 2, got {self.n_agents!r}")
        if not (isinstance(self.operators, int) and 1 <= self.operators <= self.n_agents):
            raise ValueError(f"operators must lie in 1..n_agents, got {self.operators!r}")
        if not (isinstance(self.seed, int) and self.seed >= 0):
            raise ValueError(f"seed must be an int >= 0, got {self.seed!r}")


@dataclass(frozen=True)
class Mission:
    """A generated mission. ``scenario`` is a plain mapping (JSON types) for ``parse_scenario``."""

    spec: MissionSpec
    scenario: dict
    route: list  # the planner's waypoints from the start centroid to the goal
    route_length: float
    duration: float
    arrival_radius: float
    draws: int
    start_region: dict  # {xmin, xmax, ymin, ymax}
    info: dict = field(default_factory=dict)  # what was drawn (family parameters, symmetry)


# ------------------------------------------------------------------------------------------ geometry


def _rect_point_distance(rect, p) -> float:
    x0, x1, y0, y1 = rect
    dx = max(x0 - p[0], 0.0, p[0] - x1)
    dy = max(y0 - p[1], 0.0, p[1] - y1)
    return math.hypot(dx, dy)


def _seg_point_distance(a, b, p) -> float:
    ax, ay = a
    bx, by = b
    vx, vy = bx - ax, by - ay
    L2 = vx * vx + vy * vy
    t = 0.0 if L2 == 0 else max(0.0, min(1.0, ((p[0] - ax) * vx + (p[1] - ay) * vy) / L2))
    return math.hypot(p[0] - (ax + t * vx), p[1] - (ay + t * vy))


def _segments_cross(a, b, c, e) -> bool:
    def orient(p, q, r):
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    d1, d2 = orient(c, e, a), orient(c, e, b)
    d3, d4 = orient(a, b, c), orient(a, b, e)
    return (d1 > 0) != (d2 > 0) and (d3 > 0) != (d4 > 0)


def _rect_segment_distance(rect, a, b) -> float:
    x0, x1, y0, y1 = rect
    if _rect_point_distance(rect, a) == 0.0 or _rect_point_distance(rect, b) == 0.0:
        return 0.0
    corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
    for k in range(4):
        if _segments_cross(a, b, corners[k], corners[(k + 1) % 4]):
            return 0.0
    return min(
        _rect_point_distance(rect, a),
        _rect_point_distance(rect, b),
        *(_seg_point_distance(a, b, c) for c in corners),
    )


def start_clearance(rect, circles: list[dict], walls: list[dict]) -> float:
    """Smallest distance (m) from the rectangle ``(xmin, xmax, ymin, ymax)`` to an obstacle surface
    (0 when one touches or overlaps it; inf without obstacles)."""
    best = math.inf
    for c in circles:
        best = min(best, max(0.0, _rect_point_distance(rect, c["center"]) - c["radius"]))
    for w in walls:
        best = min(best, _rect_segment_distance(rect, w["start"], w["end"]))
    return best


def _point_clearance(p, circles: list[dict], walls: list[dict]) -> float:
    best = math.inf
    for c in circles:
        best = min(best, math.dist(p, c["center"]) - c["radius"])
    for w in walls:
        best = min(best, _seg_point_distance(w["start"], w["end"], p))
    return best


def _wall(a, b) -> dict:
    return {"start": [float(a[0]), float(a[1])], "end": [float(b[0]), float(b[1])]}


def _circle(c, radius) -> dict:
    return {"center": [float(c[0]), float(c[1])], "radius": float(radius)}


# -------------------------------------------------------------------------------------------- layout


@dataclass
class _Frame:
    """The canonical frame of one draw: travel along +x."""

    length: float
    height: float
    start_rect: tuple[float, float, float, float]
    start_centre: tuple[float, float]
    goal: tuple[float, float]
    arena: tuple[float, float]
    rho: float
    r: float
    r_prime: float
    radius: float  # arrival radius

    def line_y(self, x: float) -> float:
        """y of the straight line from the start centre to the goal at ``x``."""
        (sx, sy), (gx, gy) = self.start_centre, self.goal
        return sy + (gy - sy) * (x - sx) / (gx - sx)

    def clear(self, circles: list[dict], walls: list[dict]) -> bool:
        """The start region ``r`` clear, the arrival disc (plus margin) free."""
        if start_clearance(self.start_rect, circles, walls) < self.r:
            return False
        return _point_clearance(self.goal, circles, walls) >= self.radius + GOAL_MARGIN


def _frame(rng: np.random.Generator, n: int, start: str, d: float, r: float, r_prime: float, family: str):
    rho = swarm_radius(n, d)
    radius = arrival_radius(n, d)
    if start == "lattice":
        side = 1.2 * d * math.sqrt(n) + 1.0
    else:
        side = math.sqrt(n / float(rng.uniform(*DENSITY)))
    arena = float(rng.uniform(*ARENA)) * (MIXED_STRETCH if family == "mixed" else 1.0)
    h_min = max(12.0, 2.0 * side + 6.0, 2.0 * radius + 4.0)
    height = float(rng.uniform(h_min, h_min + 10.0))
    cy = float(rng.uniform(side / 2 + EDGE, height - side / 2 - EDGE))
    start_rect = (EDGE, EDGE + side, cy - side / 2, cy + side / 2)
    xa0 = EDGE + side + r + 0.3
    xa1 = xa0 + arena
    gx = xa1 + radius + GOAL_MARGIN + 0.5
    gy = float(rng.uniform(radius + EDGE, height - radius - EDGE))
    return _Frame(
        length=gx + radius + EDGE,
        height=height,
        start_rect=start_rect,
        start_centre=(EDGE + side / 2, cy),
        goal=(gx, gy),
        arena=(xa0, xa1),
        rho=rho,
        r=r,
        r_prime=r_prime,
        radius=radius,
    )


# ------------------------------------------------------------------------------------------ elements


def _cross_wall(x_mid: float, tilt: float, height: float) -> tuple[tuple, tuple, float, float]:
    """A line across the map through ``(x_mid, height/2)`` tilted by ``tilt`` from the y axis:
    its unit direction, the point, and the parameters where it leaves the map by ``WALL_OVERHANG``."""
    u = (math.sin(tilt), math.cos(tilt))
    p0 = (x_mid, height / 2)
    t_lo = (-WALL_OVERHANG - height / 2) / u[1]
    t_hi = (height + WALL_OVERHANG - height / 2) / u[1]
    return u, p0, t_lo, t_hi


def _at(p0, u, t):
    return (p0[0] + t * u[0], p0[1] + t * u[1])


def _el_circles(rng, fr: _Frame, zone) -> tuple[list, list, dict]:
    x0, x1 = zone
    area = (x1 - x0) * fr.height
    cover = float(rng.uniform(0.05, 0.20))
    circles: list[dict] = []
    total = 0.0
    while total < cover * area:
        for _ in range(ELEMENT_TRIES):
            c = (float(rng.uniform(x0, x1)), float(rng.uniform(0.0, fr.height)))
            rad = float(rng.uniform(0.4, 2.5))
            cand = [_circle(c, rad)]
            if fr.clear(cand, []):
                circles += cand
                total += math.pi * rad * rad
                break
        else:
            break
    return circles, [], {"coverage": cover, "circles": len(circles)}


def _el_corridor(rng, fr: _Frame, zone) -> tuple[list, list, dict]:
    x0, x1 = zone
    width = float(rng.uniform(2 * fr.r_prime + 0.4, max(2 * fr.r_prime + 1.0, 2 * fr.rho + 1.0)))
    legs = int(rng.integers(1, 4))
    xs = np.linspace(x0, x1, legs + 1)
    if legs > 1:
        inner = np.diff(xs)[0]
        xs[1:-1] += rng.uniform(-0.25, 0.25, legs - 1) * inner
    lo, hi = width / 2 + EDGE, fr.height - width / 2 - EDGE
    ys = [float(rng.uniform(lo, hi))]
    for k in range(legs):
        span = xs[k + 1] - xs[k]
        ys.append(float(np.clip(ys[-1] + rng.uniform(-1.0, 1.0) * span, lo, hi)))
    pts = np.stack([xs, ys], axis=1)
    upper, lower = _offset(pts, width / 2), _offset(pts, -width / 2)
    walls = [_wall(upper[k], upper[k + 1]) for k in range(legs)]
    walls += [_wall(lower[k], lower[k + 1]) for k in range(legs)]
    # Close the entrance off to both map edges, so the corridor is the way through.
    walls.append(_wall(upper[0], (upper[0][0], fr.height + WALL_OVERHANG)))
    walls.append(_wall(lower[0], (lower[0][0], -WALL_OVERHANG)))
    return [], walls, {"width": width, "legs": legs}


def _offset(pts: np.ndarray, dist: float) -> np.ndarray:
    """A polyline offset sideways (left of the travel direction for ``dist > 0``), mitred at the joints."""
    seg = np.diff(pts, axis=0)
    normal = np.stack([-seg[:, 1], seg[:, 0]], axis=1) / np.linalg.norm(seg, axis=1)[:, None]
    out = np.empty_like(pts)
    out[0] = pts[0] + dist * normal[0]
    out[-1] = pts[-1] + dist * normal[-1]
    for k in range(1, len(pts) - 1):
        m = normal[k - 1] + normal[k]
        m /= np.linalg.norm(m)
        out[k] = pts[k] + dist * m / float(np.dot(m, normal[k]))
    return out


def _el_gap(rng, fr: _Frame, zone) -> tuple[list, list, dict]:
    x0, x1 = zone
    count = int(rng.integers(1, 3))
    edges = np.linspace(x0, x1, count + 1)
    walls, gaps = [], []
    for k in range(count):
        tilt = math.radians(float(rng.uniform(-35.0, 35.0)))
        width = float(rng.uniform(2 * fr.r_prime + 0.3, 2 * fr.rho + 2.0))
        x_mid = float(rng.uniform(edges[k], edges[k + 1]))
        u, p0, t_lo, t_hi = _cross_wall(x_mid, tilt, fr.height)
        # Gap centre at a height inside the map, clear of the edges.
        y_c = float(rng.uniform(EDGE + width / 2, fr.height - EDGE - width / 2))
        t_c = (y_c - fr.height / 2) / u[1]
        walls.append(_wall(_at(p0, u, t_lo), _at(p0, u, t_c - width / 2)))
        walls.append(_wall(_at(p0, u, t_c + width / 2), _at(p0, u, t_hi)))
        gaps.append({"width": width, "tilt_deg": math.degrees(tilt)})
    return [], walls, {"walls": count, "gaps": gaps}


def _el_trap(rng, fr: _Frame, zone) -> tuple[list, list, dict]:
    x0, x1 = zone
    width = float(rng.uniform(1.0, 2.0)) * 2 * fr.rho + 1.0
    depth = float(rng.uniform(0.6, 1.4)) * width
    depth = min(depth, max(1.0, x1 - x0 - 0.5))
    turn = math.radians(float(rng.uniform(-25.0, 25.0)))
    xb = float(rng.uniform(min(x0 + depth + 0.5, x1), x1))
    # The back wall's centre sits near the straight line from the start to the goal, the U's axis
    # along that line (turned by up to 25°), its mouth towards the start.
    back = (xb, fr.line_y(xb) + float(rng.uniform(-0.3, 0.3)) * width)
    (sx, sy), (gx, gy) = fr.start_centre, fr.goal
    axis = math.atan2(gy - sy, gx - sx) + turn
    u = (math.cos(axis), math.sin(axis))
    v = (-u[1], u[0])
    b_plus = (back[0] + width / 2 * v[0], back[1] + width / 2 * v[1])
    b_minus = (back[0] - width / 2 * v[0], back[1] - width / 2 * v[1])
    c = [
        (b_plus[0] - depth * u[0], b_plus[1] - depth * u[1]),
        b_plus,
        b_minus,
        (b_minus[0] - depth * u[0], b_minus[1] - depth * u[1]),
    ]
    walls = [_wall(c[0], c[1]), _wall(c[1], c[2]), _wall(c[2], c[3])]
    return [], walls, {"width": width, "depth": depth, "turn_deg": math.degrees(turn)}


def _el_slalom(rng, fr: _Frame, zone) -> tuple[list, list, dict]:
    x0, x1 = zone
    count = int(rng.integers(2, 6))
    side = int(rng.integers(0, 2))  # 0: the first wall comes from the bottom edge
    pitch = (x1 - x0) / count
    walls, reach = [], []
    for k in range(count):
        x_mid = x0 + (k + 0.5) * pitch + float(rng.uniform(-0.25, 0.25)) * pitch
        tilt = math.radians(float(rng.uniform(-15.0, 15.0)))
        frac = float(rng.uniform(0.45, 0.80))
        u, p0, t_lo, t_hi = _cross_wall(x_mid, tilt, fr.height)
        if (k + side) % 2 == 0:  # from the bottom edge up
            t_end = (frac * fr.height - fr.height / 2) / u[1]
            walls.append(_wall(_at(p0, u, t_lo), _at(p0, u, t_end)))
        else:  # from the top edge down
            t_end = ((1.0 - frac) * fr.height - fr.height / 2) / u[1]
            walls.append(_wall(_at(p0, u, t_end), _at(p0, u, t_hi)))
        reach.append(frac)
    return [], walls, {"walls": count, "reach": reach, "first_from": "bottom" if side == 0 else "top"}


ELEMENTS = {
    "circles": _el_circles,
    "corridor": _el_corridor,
    "gap": _el_gap,
    "trap": _el_trap,
    "slalom": _el_slalom,
}


def _element(rng, kind: str, fr: _Frame, zone) -> tuple[list, list, dict] | None:
    """An element of ``kind`` in ``zone`` that keeps the start and goal clear (None if none found)."""
    for _ in range(ELEMENT_TRIES):
        circles, walls, info = ELEMENTS[kind](rng, fr, zone)
        if fr.clear(circles, walls) and (circles or walls):
            return circles, walls, {"kind": kind, "zone": [float(zone[0]), float(zone[1])], **info}
    return None


def _obstacles(rng, family: str, fr: _Frame) -> tuple[list, list, list] | None:
    if family != "mixed":
        el = _element(rng, family, fr, fr.arena)
        return None if el is None else ([*el[0]], [*el[1]], [el[2]])
    zones = int(rng.integers(2, 4))
    kinds = [str(k) for k in rng.choice(sorted(ELEMENTS), size=zones, replace=False)]
    edges = np.linspace(fr.arena[0], fr.arena[1], zones + 1)
    circles, walls, infos = [], [], []
    for k, kind in enumerate(kinds):
        el = _element(rng, kind, fr, (float(edges[k]), float(edges[k + 1])))
        if el is None:
            return None
        circles += el[0]
        walls += el[1]
        infos.append(el[2])
    return circles, walls, infos


# -------------------------------------------------------------------------------- symmetry of the map


def _symmetry(k: int, flip: bool, length: float, height: float):
    """The map of one of the 8 symmetries of the square (flip y, then turn k quarter turns) that
    takes the canonical [0, length] x [0, height] onto [0, W] x [0, H]; returns (map, W, H)."""

    def f(p):
        x, y = float(p[0]), float(p[1])
        if flip:
            y = height - y
        if k == 0:
            return (x, y)
        if k == 1:
            return (height - y, x)
        if k == 2:
            return (length - x, height - y)
        return (y, length - x)

    w, h = (length, height) if k % 2 == 0 else (height, length)
    return f, w, h


def _mapped(f, circles, walls, rect, goal):
    circles = [_circle(f(c["center"]), c["radius"]) for c in circles]
    walls = [_wall(f(w["start"]), f(w["end"])) for w in walls]
    a, b = f((rect[0], rect[2])), f((rect[1], rect[3]))
    region = {
        "xmin": min(a[0], b[0]),
        "xmax": max(a[0], b[0]),
        "ymin": min(a[1], b[1]),
        "ymax": max(a[1], b[1]),
    }
    return circles, walls, region, f(goal)


# --------------------------------------------------------------------------------------------- start


def hard_core_start(
    rng: np.random.Generator, n: int, region: dict, d_min: float, r: float, attempts: int = START_ATTEMPTS
) -> np.ndarray | None:
    """Uniform points in ``region``, none closer than ``d_min`` to another, whose proximity graph
    (range ``r``) is connected; None after ``attempts`` draws."""
    from pinswarm.scenario import is_connected

    lo = np.array([region["xmin"], region["ymin"]])
    hi = np.array([region["xmax"], region["ymax"]])
    for _ in range(attempts):
        q = np.empty((n, 2))
        for i in range(n):
            for _ in range(POINT_TRIES):
                p = rng.uniform(lo, hi)
                if i == 0 or np.min(np.hypot(*(q[:i] - p).T)) >= d_min:
                    break
            else:
                return None  # the region is too crowded for the hard core
            q[i] = p
        if is_connected(q, r):
            return q
    return None


# ---------------------------------------------------------------------------------------------- entry


def generate(family: str, n_agents: int, operators: int, start: str, seed: int) -> Mission:
    """The mission drawn from ``(family, n_agents, operators, start, seed)`` (same inputs, same mission).

    Raises ``RuntimeError`` when no map passes the checks in ``MAX_DRAWS`` draws.
    """
    from pinswarm.params import Params
    from pinswarm.planning import PlanRequest, plan
    from pinswarm.scenario import ScenarioError, parse_scenario
    from pinswarm.seeding import child_rng, child_seed

    spec = MissionSpec(family, int(n_agents), int(operators), start, int(seed))
    params = Params()
    for draw in range(1, MAX_DRAWS + 1):
        rng = child_rng(spec.seed, "mission-map", draw)
        fr = _frame(rng, spec.n_agents, spec.start, params.d, params.r, params.r_prime, family)
        obstacles = _obstacles(rng, family, fr)
        if obstacles is None:
            continue
        circles, walls, infos = obstacles
        k, flip = int(rng.integers(0, 4)), bool(rng.integers(0, 2))
        f, width, height = _symmetry(k, flip, fr.length, fr.height)
        circles, walls, region, goal = _mapped(f, circles, walls, fr.start_rect, fr.goal)
        scenario_seed = int(child_seed(spec.seed, "mission-start", draw) % (2**32))
        if start == "lattice":
            agents = {
                "count": spec.n_agents,
                "region": {k_: float(v) for k_, v in region.items()},
                "start": start,
            }
        else:
            q = hard_core_start(rng, spec.n_agents, region, params.d_safe, params.r)
            if q is None:
                continue
            agents = {"count": spec.n_agents, "positions": q.tolist()}
        scenario = {
            "seed": scenario_seed,
            "scenario": {
                "name": f"mission-{family}-{spec.n_agents}-{spec.seed}",
                "description": f"generated mission: family {family}, {spec.n_agents} agents, "
                f"{spec.operators} operator(s), {start} start, seed {spec.seed}",
            },
            "agents": agents,
            "obstacles": {"circle": circles, "wall": walls},
            "goal": {"position": [float(goal[0]), float(goal[1])]},
            "world": {
                "bounds": {"xmin": 0.0, "xmax": float(width), "ymin": 0.0, "ymax": float(height)},
                "dt": DT,
                "duration": DURATION_CAP,
                "record_every": RECORD_EVERY,
            },
            "control": {"operators": spec.operators, "acceptance_radius": ACCEPTANCE_RADIUS},
        }
        try:
            sc = parse_scenario(scenario, source=f"<mission:{family}:{spec.seed}>")
        except ScenarioError:
            continue
        centroid = np.asarray(sc.initial_q).mean(axis=0)
        res = plan(
            PlanRequest(
                start=(float(centroid[0]), float(centroid[1])),
                goal=sc.goal,
                obstacles=sc.obstacles,
                bounds=sc.bounds,
                inflate=sc.params.r_prime,
                planner=sc.planner,
                seed=child_seed(spec.seed, "mission-route", draw),
                max_iterations=sc.planner_max_iterations,
                spacing=sc.waypoint_spacing,
            )
        )
        if not res.ok:
            continue
        duration = duration_for(res.length)
        scenario["world"]["duration"] = duration
        return Mission(
            spec=spec,
            scenario=scenario,
            route=np.asarray(res.waypoints).tolist(),
            route_length=float(res.length),
            duration=duration,
            arrival_radius=fr.radius,
            draws=draw,
            start_region={k_: float(v) for k_, v in region.items()},
            info={
                "elements": infos,
                "symmetry": {"quarter_turns": k, "flip": flip},
                "map_size": [float(width), float(height)],
                "arena_length": float(fr.arena[1] - fr.arena[0]),
                "scenario_seed": scenario_seed,
            },
        )
    raise RuntimeError(f"no mission map for {spec} passed the checks in {MAX_DRAWS} draws")
