"""The history routes and the thread that records it (see :mod:`.history` for what a sample holds).

* ``GET /api/v1/missions/{id}/history?since=TICK`` — the sampled time series from ``since`` on
  (``HistorySeries``); the page polls it with the last tick it has.
* ``GET /api/v1/missions/{id}/history/frame?tick=T&trail=S`` — the recorded frame at or just before
  tick T (default: the latest), with the agents' positions over the S seconds before it (``trail``,
  default 5 s, at most 60 frames) for the page's scrubbing.

:class:`HistoryRecorder` polls every live mission ten times a second and keeps a sample whenever the
mission's consistent tick has moved on by the history's stride; it reads the mission only through the
snapshot's public answers (``state``, ``metrics``), under the mission's lock, and builds the sample
outside it. Missions that ended before this gateway started have no history (404 on the frame).
"""

import contextlib
import logging
import threading
import time
from collections import OrderedDict
from typing import Annotated

from fastapi import FastAPI, Query
from fastapi import Path as PathParam

from .history import HistoryFrame, HistorySeries, MissionHistory, frame_answer, sample_of, series_answer
from .missions import ApiError, MissionManager
from .models import API_PREFIX, MISSION_ID_PATTERN

log = logging.getLogger("pinswarm.gateway.history")
POLL_S = 0.1
MAX_MISSIONS_KEPT = 16  # histories of ended missions beyond this are dropped, oldest first


class HistoryRecorder:
    def __init__(self, manager: MissionManager, poll_s: float = POLL_S):
        self.mgr = manager
        self.poll_s = poll_s
        self.histories: OrderedDict[str, MissionHistory] = OrderedDict()
        self.lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="pinswarm-history", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)

    def get(self, mission_id: str) -> MissionHistory | None:
        with self.lock:
            return self.histories.get(mission_id)

    def _run(self) -> None:
        while not self._stop.wait(self.poll_s):
            for m in self.mgr.list():
                if m.historical:
                    continue
                try:
                    self.record(m)
                except Exception:  # the recorder must survive anything one mission does
                    log.exception("recording the history of mission %s", m.id)

    def record(self, m) -> bool:
        """Take a sample of mission ``m`` if its tick moved on by the stride; True if one was kept."""
        with self.lock:
            h = self.histories.get(m.id)
            if h is None:
                h = self.histories[m.id] = MissionHistory(m.sc.n_agents)
                while len(self.histories) > MAX_MISSIONS_KEPT:
                    self.histories.popitem(last=False)
        with m.lock:
            t = m.snapshot.tick
            if t is None or not h.wants(t):
                return False
            st = m.state()
            k = m.snapshot.metrics(time.monotonic())
        if st is None:
            return False
        s = sample_of(st, k, m.sc.obstacles)
        with self.lock:
            return h.add(s)


MissionIdParam = Annotated[str, PathParam(pattern=MISSION_ID_PATTERN, description="mission id")]


def add_history_routes(app: FastAPI, mgr: MissionManager, recorder: HistoryRecorder, errors) -> None:
    """Register the two history routes (tag "state"); ``errors(*codes)`` documents their error answers.

    (This module does not use ``from __future__ import annotations``: FastAPI reads the route signatures.)
    """

    @app.get(
        f"{API_PREFIX}/missions/{{mission_id}}/history",
        response_model=HistorySeries,
        responses=errors(404, 422),
        tags=["state"],
    )
    def history(
        mission_id: MissionIdParam,
        since: Annotated[int, Query(ge=0, le=2**62, description="first tick to return")] = 0,
    ):
        m = mgr.get(mission_id)
        h = recorder.get(m.id) or MissionHistory(m.sc.n_agents)
        p = m.sc.params
        with recorder.lock:
            return series_answer(
                m.id, h, since, float(p.connectivity_threshold), float(p.d_safe), float(p.r_prime)
            )

    @app.get(
        f"{API_PREFIX}/missions/{{mission_id}}/history/frame",
        response_model=HistoryFrame,
        responses=errors(404, 422),
        tags=["state"],
    )
    def history_frame(
        mission_id: MissionIdParam,
        tick: Annotated[
            int | None, Query(ge=0, le=2**62, description="the tick to show (default: the latest)")
        ] = None,
        trail: Annotated[float, Query(ge=0, le=600, description="seconds of trail before it")] = 5.0,
    ):
        m = mgr.get(mission_id)
        h = recorder.get(m.id)
        out = None
        if h is not None:
            with recorder.lock:
                out = frame_answer(m.id, h, h.last_tick if tick is None else tick, trail, m.sc.dt)
        if out is None:
            raise ApiError(404, f"mission {m.id}: no recorded frame (yet)")
        return out


@contextlib.contextmanager
def recording(recorder: HistoryRecorder):
    recorder.start()
    try:
        yield recorder
    finally:
        recorder.stop()
