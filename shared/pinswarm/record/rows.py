"""The one recorder of every wiring: row k of the run record from the state, command and grouping of k.

The in-process engine, the batched engine (one recorder over the B·N stacked agents) and the world
service of the distributed runtime all record through :class:`Recorder`; where the rows go is its sink:
:class:`MemoryRows` (studies, tests) or :class:`pinswarm.record.chunks.ChunkWriter` (a run folder,
streamed to disk as the run goes).
"""

from __future__ import annotations

from collections import defaultdict
from typing import Protocol

import numpy as np

ARRAY_ORDER = (
    "t",
    "tick",
    "q",
    "p",
    "u",
    "u_nominal",
    "safety",
    "group",
    "pin",
    "minimal",
    "metric",
    "q_ref",
    "q_vn",
    "p_vn",
    "stranded",
)
# dtype of each recorded array; every other array is float64.
ARRAY_DTYPES = {
    "tick": np.int64,
    "group": np.int64,
    "pin": bool,
    "minimal": bool,
    "stranded": bool,
    "safety": np.int8,
}


def dtype_of(name: str) -> np.dtype:
    return np.dtype(ARRAY_DTYPES.get(name, np.float64))


def stack_rows(rows: dict[str, list]) -> dict[str, np.ndarray]:
    """Lists of rows -> arrays with a leading row axis, each of its recorded dtype."""
    return {k: np.asarray(v, dtype=dtype_of(k)) for k, v in rows.items()}


class RowSink(Protocol):
    def append(self, row: dict[str, np.ndarray]) -> None: ...


class MemoryRows:
    """Rows kept in memory (a study's runs, tests); ``arrays()`` stacks them."""

    def __init__(self):
        self.rows: dict[str, list] = defaultdict(list)
        self.last: dict[str, np.ndarray] | None = None

    def append(self, row: dict[str, np.ndarray]) -> None:
        for name, value in row.items():
            self.rows[name].append(value)
        self.last = row

    def arrays(self) -> dict[str, np.ndarray]:
        return stack_rows(self.rows)


def _spread(n: int, ids, values, fill: float) -> np.ndarray:
    full = np.full((n, 2), fill)
    full[ids] = values
    return full


class Recorder:
    """Records row k (every ``every``-th tick) into ``sink``; see ``pinswarm.record`` for the arrays."""

    def __init__(self, n: int, every: int = 1, sink: RowSink | None = None):
        self.n = int(n)
        self.every = int(every)
        self.sink = sink if sink is not None else MemoryRows()

    def due(self, tick: int) -> bool:
        return tick % self.every == 0

    def add(self, dt: float, state, cmd, *, group, pin, minimal, metric, stranded) -> bool:
        """Row ``state.tick`` (False when the stride skips it).

        ``state``: the world state of tick k (``q``, ``p``, ``failed``); ``cmd``: the merged command of k
        (``ids``, ``u``, ``nominal()``, ``safety_modes()``, ``q_ref``, ``q_vn``, ``p_vn``); ``group``,
        ``pin``, ``minimal``: the assignment in force at k; ``metric``, ``stranded``: the monitor's
        observation of k (eq 11).
        """
        k = state.tick
        if not self.due(k):
            return False
        n, failed = self.n, state.failed
        safety = np.zeros(n, dtype=np.int8)
        safety[cmd.ids] = cmd.safety_modes()
        self.sink.append(
            {
                "t": k * dt,
                "tick": k,
                "q": state.q,
                "p": state.p,
                "u": _spread(n, cmd.ids, cmd.u, 0.0),
                "u_nominal": _spread(n, cmd.ids, cmd.nominal(), 0.0),
                "safety": safety,
                "group": np.where(failed, -1, group),
                "pin": pin & ~failed,
                "minimal": minimal & ~failed,
                "metric": metric,
                "q_ref": _spread(n, cmd.ids, cmd.q_ref, np.nan),
                "q_vn": _spread(n, cmd.ids, cmd.q_vn, np.nan),
                "p_vn": _spread(n, cmd.ids, cmd.p_vn, np.nan),
                "stranded": stranded,
            }
        )
        return True
