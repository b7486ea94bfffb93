"""Pure: a mission's recorded past as the gateway saw it, for the page's plots and its scrubbing.

:class:`MissionHistory` keeps samples of a live mission: per sample the tick, the scalar figures the page
plots (the connectivity metric of eq 11 against its threshold, the tracking error of the lead group, the
minimum separation between two agents and the minimum obstacle clearance *at that tick*, the tick rate,
the group count) and one frame (every agent's position, group, pin and failed flags).

Bounded. At most ``max_samples`` samples are kept, with a sample every ``stride`` ticks; when full, every
other sample is dropped and the stride doubles, so a mission of any length keeps an evenly spaced
history from its first tick in bounded memory (``max_samples`` x N x 2 float32 positions).

:func:`sample_of` builds one sample from the gateway's own answers (``MissionState``, ``Metrics``): the
history depends on the API's contract, not on the snapshot's internals.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, Field

from pinswarm.engine.safety_figures import nearest_neighbour
from pinswarm.geometry import ObstacleSet

from .models import Metrics, MissionState, Point

MAX_SAMPLES = 1500
MAX_FRAME_VALUES = 4_000_000  # positions kept at most (x and y of every agent in every sample)
SERIES = ("connectivity_max", "tracking_error", "min_separation", "min_clearance", "tick_rate", "group_count")


@dataclass
class Sample:
    tick: int
    time: float
    values: dict[str, float | None]
    q: np.ndarray  # (N, 2) float32
    group: np.ndarray  # (N,) int32
    pin: np.ndarray  # (N,) bool
    failed: np.ndarray  # (N,) bool


def _finite(x) -> float | None:
    return float(x) if x is not None and math.isfinite(float(x)) else None


def sample_of(state: MissionState, metrics: Metrics | None, obstacles: ObstacleSet) -> Sample:
    """One sample: the state's frame, the metrics' figures, and this tick's separation and clearance."""
    q = np.array([a.q for a in state.agents], dtype=np.float64).reshape(-1, 2)
    failed = np.array([a.failed for a in state.agents], dtype=bool)
    sep = None
    if len(q) >= 2:
        d, _ = nearest_neighbour(q[None])
        sep = _finite(d.min())
    clear = None
    live = q[~failed]
    if len(live) and (obstacles.n_circles or obstacles.n_walls):
        clear = _finite(np.min(obstacles.clearance(live)))
    m = metrics
    values = {
        "connectivity_max": _finite(m.connectivity.max) if m and m.connectivity.max is not None else None,
        "tracking_error": _finite(m.tracking_error) if m and m.tracking_error is not None else None,
        "min_separation": sep,
        "min_clearance": clear,
        "tick_rate": _finite(m.tick_rate) if m else None,
        "group_count": float(len(state.groups)),
    }
    return Sample(
        tick=state.tick,
        time=state.time,
        values=values,
        q=q.astype(np.float32),
        group=np.array([a.group for a in state.agents], dtype=np.int32),
        pin=np.array([a.pin for a in state.agents], dtype=bool),
        failed=failed,
    )


class MissionHistory:
    """Evenly spaced samples of one mission (see the module doc)."""

    def __init__(self, n_agents: int, max_samples: int = MAX_SAMPLES):
        cap = MAX_FRAME_VALUES // max(1, 2 * n_agents)
        self.max_samples = max(16, min(max_samples, cap))
        self.stride = 1
        self.samples: list[Sample] = []

    @property
    def last_tick(self) -> int | None:
        return self.samples[-1].tick if self.samples else None

    def wants(self, tick: int) -> bool:
        """Whether a sample of ``tick`` would be kept (the stride since the last one has passed)."""
        last = self.last_tick
        return last is None or tick >= last + self.stride

    def add(self, s: Sample) -> bool:
        if not self.wants(s.tick):
            return False
        self.samples.append(s)
        if len(self.samples) > self.max_samples:
            self.samples = self.samples[::2]  # keeps the first; the spacing stays even
            self.stride *= 2
        return True

    def since(self, tick: int) -> list[Sample]:
        return [s for s in self.samples if s.tick >= tick]

    def at(self, tick: int) -> int | None:
        """The index of the last sample at or before ``tick`` (the first one if ``tick`` precedes all)."""
        if not self.samples:
            return None
        ticks = [s.tick for s in self.samples]
        i = int(np.searchsorted(ticks, tick, side="right")) - 1
        return max(0, i)


# ----------------------------------------------------------------------------- answers
class HistorySeries(BaseModel):
    """The sampled time series, column by column (one entry per sample; null where undefined)."""

    mission: str
    stride_ticks: int = Field(description="ticks between two samples (doubles as the history fills)")
    connectivity_threshold: float = Field(description="the connectivity metric's split threshold")
    d_safe: float = Field(description="the separation the safety layer keeps (m)")
    r_prime: float = Field(description="obstacle safe distance r' (m)")
    tick: list[int]
    time: list[float]
    connectivity_max: list[float | None] = Field(description="largest m_i of eq 11")
    tracking_error: list[float | None] = Field(description="lead group's |centroid - waypoint| (m)")
    min_separation: list[float | None] = Field(description="closest two agents at that tick (m)")
    min_clearance: list[float | None] = Field(description="lowest obstacle clearance at that tick (m)")
    tick_rate: list[float | None] = Field(description="ticks per second seen then")
    group_count: list[float | None]


class HistoryFrame(BaseModel):
    """The recorded frame at (or just before) a tick, with the positions of the frames before it."""

    mission: str
    tick: int
    time: float
    q: list[Point] = Field(description="agent positions (m), by agent id")
    group: list[int]
    pin: list[bool]
    failed: list[bool]
    trail_ticks: list[int] = Field(description="ticks of the trail frames, oldest first")
    trail: list[list[Point]] = Field(description="agent positions of each trail frame")


def series_answer(
    mission: str, h: MissionHistory, since: int, threshold: float, d_safe: float, r_prime: float
) -> HistorySeries:
    got = h.since(since)
    cols = {k: [s.values.get(k) for s in got] for k in SERIES}
    return HistorySeries(
        mission=mission,
        stride_ticks=h.stride,
        connectivity_threshold=threshold,
        d_safe=d_safe,
        r_prime=r_prime,
        tick=[s.tick for s in got],
        time=[s.time for s in got],
        **cols,
    )


def _points(q: np.ndarray) -> list[list[float]]:
    return np.round(q.astype(np.float64), 3).tolist()


def frame_answer(
    mission: str, h: MissionHistory, tick: int, trail_s: float, dt: float
) -> HistoryFrame | None:
    i = h.at(tick)
    if i is None:
        return None
    s = h.samples[i]
    first = s.tick - int(round(trail_s / dt)) if dt > 0 else s.tick
    j = i
    while j > 0 and h.samples[j - 1].tick >= first:
        j -= 1
    trail = h.samples[j:i]
    if len(trail) > 60:  # at most 60 trail frames, evenly spaced
        step = math.ceil(len(trail) / 60)
        trail = trail[::step]
    return HistoryFrame(
        mission=mission,
        tick=s.tick,
        time=s.time,
        q=_points(s.q),
        group=s.group.tolist(),
        pin=s.pin.tolist(),
        failed=s.failed.tolist(),
        trail_ticks=[t.tick for t in trail],
        trail=[_points(t.q) for t in trail],
    )
