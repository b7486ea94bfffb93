"""Read a .rrd back with rerun's own reader (``rerun.chunk.RrdReader``, rerun-sdk 0.41)."""

from __future__ import annotations

import warnings
from collections import defaultdict
from dataclasses import dataclass, field

import numpy as np
import pyarrow as pa
from rerun.chunk import RrdReader

INDEX_COLUMNS = ("tick", "sim_time")
CONTROL_COLUMN = "rerun.controls.RowId"


@dataclass
class Entity:
    static: dict = field(default_factory=dict)  # component -> value (list per row; last row wins)
    rows: dict = field(default_factory=lambda: defaultdict(list))  # component -> [(tick, sim_time_ns, value)]
    timelines: set = field(default_factory=set)

    def series(self, component: str):
        """(ticks, sim_time_ns, values) of a temporal component, sorted by tick (stable)."""
        rows = sorted(self.rows[component], key=lambda r: r[0])
        ticks = np.array([r[0] for r in rows], dtype=np.int64)
        times = np.array([r[1] for r in rows], dtype=np.int64)
        return ticks, times, [r[2] for r in rows]

    def at(self, component: str, tick: int):
        """Latest-at value of a component at ``tick`` (what the viewer shows)."""
        ticks, _, values = self.series(component)
        k = np.searchsorted(ticks, tick, side="right") - 1
        return None if k < 0 else values[k]


@dataclass
class Recording:
    application_id: str
    recording_id: str
    entities: dict
    n_blueprints: int


def read_rrd(path) -> Recording:
    reader = RrdReader(str(path))
    stores = reader.recordings()
    assert len(stores) == 1, stores
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        chunks = reader.store().stream().to_chunks()
    entities: dict[str, Entity] = defaultdict(Entity)
    for c in chunks:
        path_ = c.entity_path.lstrip("/")
        e = entities[path_]
        rb = c.to_record_batch()
        d = rb.to_pydict()
        comps = [k for k in d if k not in INDEX_COLUMNS and k != CONTROL_COLUMN]
        if c.is_static:
            for k in comps:
                e.static[k] = d[k][-1]
            continue
        e.timelines.update(c.timeline_names)
        ticks = d["tick"]
        times = rb.column("sim_time").cast(pa.int64()).to_pylist()  # exact nanoseconds
        for k in comps:
            for tk, ts, v in zip(ticks, times, d[k], strict=True):
                if v is not None:
                    e.rows[k].append((int(tk), ts, v))
    return Recording(
        stores[0].application_id, stores[0].recording_id, dict(entities), len(reader.blueprints())
    )


def content(rec: Recording) -> dict:
    """Everything but row ids, comparable with ``==``: entity -> (static, {component: sorted rows})."""
    out = {}
    for path, e in rec.entities.items():
        rows = {k: sorted(v, key=lambda r: (r[0], repr(r[2]))) for k, v in e.rows.items()}
        out[path] = (_canon(e.static), _canon(rows))
    return out


def _canon(x):
    if isinstance(x, float) and np.isnan(x):
        return "nan"
    if isinstance(x, dict):
        return {k: _canon(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_canon(v) for v in x]
    return x
