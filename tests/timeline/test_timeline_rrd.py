"""A run's .rrd, read back with rerun's own reader, holds the documented entities and the record's values."""

from __future__ import annotations

import numpy as np
import rerun as rr
from timeline_rrd_reader import content, read_rrd

from pinswarm.network import proximity_edges
from pinswarm.timeline import convert as cv
from pinswarm.timeline import entities as ent
from pinswarm.timeline.logger import TickLogger, new_recording, recording_id_for, scenario_from_doc
from pinswarm.timeline.sinks import write_rrd

SCALAR = "Scalars:scalars"
POS = "Points2D:positions"
STRIPS = "LineStrips2D:strips"


def _merge_tick(doc) -> int:
    """The tick the safe default's merge joined the two groups again (10**9 if none)."""
    return min((e["tick"] for e in doc["events"] if e["kind"] == "merge"), default=10**9)


def _split(doc):
    return next(e for e in doc["events"] if e["kind"] == "split")


def _sample_rows(arrays, doc):
    t = len(arrays["tick"])
    k_split = _split(doc)["tick"]
    return sorted({0, 1, 777, k_split - 1, k_split, k_split + 1, k_split + 40, t - 1})


def test_recording_identity(nav_run, nav_rrd):
    _, _, doc = nav_run
    _, rec = nav_rrd
    sc = scenario_from_doc(doc)
    assert rec.application_id == ent.APPLICATION_ID
    assert rec.recording_id == recording_id_for(sc)
    assert rec.recording_id.startswith("paper-navigation-seed1-")
    assert rec.n_blueprints == 1


def test_entity_paths_are_the_documented_ones(nav_run, nav_rrd):
    _, arrays, doc = nav_run
    _, rec = nav_rrd
    paths = {p for p in rec.entities if not p.startswith("__properties")}
    undocumented = {p for p in paths if ent.template_of(p) is None}
    assert not undocumented
    groups = sorted(set(np.unique(arrays["group"]).tolist()) - {-1})
    assert groups[:2] == [0, 1]  # the split made group 1 (a regroup may add more)
    expected = {
        ent.WORLD,
        ent.BOUNDS,
        ent.OBSTACLE_CIRCLES,
        ent.GOALS,
        ent.AGENTS,
        ent.PINS,
        ent.VIRTUAL_NODES,
        ent.WAYPOINTS,
        ent.EDGES,
        ent.BROKEN_EDGES,
        ent.METRIC_THRESHOLD,
        ent.GROUP_COUNT,
        ent.MIN_CLEARANCE,
        ent.MIN_DISTANCE,
        ent.D_SAFE,
        ent.SAFETY_FILTERED,
        *(ent.metric_path(i) for i in range(arrays["q"].shape[1])),
        *(ent.tracking_error_path(g) for g in groups),
        *(ent.pin_effort_path(g) for g in groups),
        *(ent.plan_path(e["operator"]) for e in doc["events"] if e["kind"] == "plan"),
        *(ent.event_path(e["kind"]) for e in doc["events"]),
    }
    assert paths == expected  # no walls, no arrows, no tick latency in this run


def test_only_simulation_timelines(nav_run, nav_rrd):
    _, _, doc = nav_run
    _, rec = nav_rrd
    dt = scenario_from_doc(doc).dt
    for path, e in rec.entities.items():
        if path.startswith("__properties"):
            continue
        assert e.timelines <= {ent.TICK, ent.SIM_TIME}, (path, e.timelines)
        for rows in e.rows.values():
            ticks = np.array([r[0] for r in rows])
            times = np.array([r[1] for r in rows])
            assert np.array_equal(times, cv.sim_time_ns(ticks, dt)), path


def test_metric_one_row_per_tick_equal_to_the_record(nav_run, nav_rrd):
    _, arrays, _ = nav_run
    _, rec = nav_rrd
    for i in range(arrays["metric"].shape[1]):
        ticks, _, values = rec.entities[ent.metric_path(i)].series(SCALAR)
        assert np.array_equal(ticks, arrays["tick"])  # one row per recorded tick, none twice
        v = np.array([x[0] for x in values])
        np.testing.assert_array_equal(v, arrays["metric"][:, i])  # exact (float64), NaN where isolated
    ticks, _, values = rec.entities[ent.METRIC_THRESHOLD].series(SCALAR)
    assert np.array_equal(ticks, arrays["tick"]) and {x[0] for x in values} == {0.4}


def test_positions_and_groups_equal_the_record_at_sampled_ticks(nav_run, nav_rrd):
    _, arrays, doc = nav_run
    _, rec = nav_rrd
    agents = rec.entities[ent.AGENTS]
    ticks, _, _ = agents.series(POS)
    assert np.array_equal(ticks, arrays["tick"])
    for k in _sample_rows(arrays, doc):
        tick = int(arrays["tick"][k])
        q = np.array(agents.at(POS, tick))
        np.testing.assert_array_equal(q, arrays["q"][k].astype(np.float32))
        colors = np.array(agents.at("Points2D:colors", tick), dtype=np.uint32)
        np.testing.assert_array_equal(colors, cv.group_rgba(arrays["group"][k]))
        labels = agents.at("Points2D:labels", tick)
        assert labels == cv.agent_labels(arrays["group"][k], arrays["pin"][k], arrays["stranded"][k])
        pins = np.array(rec.entities[ent.PINS].at(POS, tick)).reshape(-1, 2)
        np.testing.assert_array_equal(pins, arrays["q"][k][arrays["pin"][k]].astype(np.float32))
        pin_groups = arrays["group"][k][arrays["pin"][k]]
        assert rec.entities[ent.PINS].at("Points2D:labels", tick) == [f"pin g{g}" for g in pin_groups]


def test_agent_labels_are_not_drawn_over_the_swarm(nav_rrd):
    """Per-agent labels stay in the data (hover) but are off on the map; the pins' labels are on."""
    _, rec = nav_rrd
    show = {path: rec.entities[path].static.get("Points2D:show_labels") for path in (ent.AGENTS, ent.PINS)}
    assert [bool(np.ravel(show[ent.AGENTS])[0]), bool(np.ravel(show[ent.PINS])[0])] == [False, True], show


def _pairs_of(segments, q32):
    """Agent pairs of recorded segments (matched by exact float32 endpoints)."""
    index = {tuple(p): i for i, p in enumerate(q32.tolist())}
    out = set()
    for a, b in segments:
        i, j = index[tuple(a)], index[tuple(b)]
        out.add((min(i, j), max(i, j)))
    return out


def test_edges_are_proximity_minus_broken_and_broken_kept_apart(nav_run, nav_rrd):
    _, arrays, doc = nav_run
    _, rec = nav_rrd
    sc = scenario_from_doc(doc)
    split = _split(doc)
    broken = {tuple(sorted(e)) for e in split["broken_edges"]}
    saw_broken = False
    for k in _sample_rows(arrays, doc):
        tick = int(arrays["tick"][k])
        live = arrays["group"][k] >= 0
        prox = {tuple(e) for e in proximity_edges(arrays["q"][k], sc.params.r, live).tolist()}
        gone = broken if split["tick"] <= tick < _merge_tick(doc) else set()
        q32 = arrays["q"][k].astype(np.float32)
        active = _pairs_of(rec.entities[ent.EDGES].at(STRIPS, tick), q32)
        shown_broken = _pairs_of(rec.entities[ent.BROKEN_EDGES].at(STRIPS, tick), q32)
        assert active == prox - gone
        assert shown_broken == prox & gone
        saw_broken |= bool(shown_broken)
    assert saw_broken  # right after the split the cut edges are still within range: shown in red


def test_events_are_text_logs_at_their_ticks(nav_run, nav_rrd):
    _, _, doc = nav_run
    _, rec = nav_rrd
    for kind in {e["kind"] for e in doc["events"]}:
        evs = sorted(e["tick"] for e in doc["events"] if e["kind"] == kind)
        ticks, _, texts = rec.entities[ent.event_path(kind)].series("TextLog:text")
        assert sorted(ticks.tolist()) == evs
        assert all(t[0].startswith(kind) for t in texts)
    split = _split(doc)
    ticks, _, levels = rec.entities[ent.event_path("split")].series("TextLog:level")
    assert ticks.tolist() == [split["tick"]] and levels == [["WARN"]]


def test_swarm_series_equal_numpy(nav_run, nav_rrd):
    _, arrays, doc = nav_run
    _, rec = nav_rrd
    sc = scenario_from_doc(doc)
    split = _split(doc)
    ticks, _, values = rec.entities[ent.GROUP_COUNT].series(SCALAR)
    counts = np.array([len(set(r.tolist()) - {-1}) for r in arrays["group"]])
    assert np.array_equal(ticks, arrays["tick"]) and np.array_equal([v[0] for v in values], counts)
    ticks, _, _ = rec.entities[ent.tracking_error_path(1)].series(SCALAR)
    assert (
        ticks[0] == split["tick"] and len(ticks) == min(_merge_tick(doc), len(arrays["tick"])) - split["tick"]
    )
    for k in _sample_rows(arrays, doc):
        tick = int(arrays["tick"][k])
        for g in (0, 1):
            members = arrays["group"][k] == g
            if not members.any():
                continue
            pin = int(np.flatnonzero(members & arrays["pin"][k])[0])
            err = np.linalg.norm(arrays["q"][k][members].mean(axis=0) - arrays["q_ref"][k][pin])
            got = rec.entities[ent.tracking_error_path(g)].at(SCALAR, tick)[0]
            np.testing.assert_allclose(got, err, rtol=1e-12)
            effort = rec.entities[ent.pin_effort_path(g)].at(SCALAR, tick)[0]
            np.testing.assert_allclose(effort, np.linalg.norm(arrays["u"][k][pin]), rtol=1e-12)
        q = arrays["q"][k]
        d = np.linalg.norm(q[:, None] - q[None], axis=2)[np.triu_indices(len(q), 1)].min()
        np.testing.assert_allclose(rec.entities[ent.MIN_DISTANCE].at(SCALAR, tick)[0], d, rtol=1e-12)
        c = sc.obstacles.clearance(q).min()
        np.testing.assert_allclose(rec.entities[ent.MIN_CLEARANCE].at(SCALAR, tick)[0], c, rtol=1e-12)


def test_plans_and_goals(nav_run, nav_rrd):
    _, _, doc = nav_run
    _, rec = nav_rrd
    plans = [e for e in doc["events"] if e["kind"] == "plan"]
    for e in plans:
        strips = rec.entities[ent.plan_path(e["operator"])].at("LineStrips2D:strips", e["tick"])
        np.testing.assert_array_equal(np.array(strips[0]), np.float32(e["waypoints"]))
    goals = rec.entities[ent.GOALS].at(POS, 0)
    assert goals == [[28.0, 7.0]]


def test_content_is_deterministic(nav_run, nav_rrd, tmp_path):
    _, arrays, doc = nav_run
    _, rec = nav_rrd
    again = read_rrd(write_rrd(tmp_path / "again.rrd", arrays, doc))
    assert again.recording_id == rec.recording_id
    assert content(again) == content(rec)


def _slice(arrays, lo, hi):
    return {k: v[lo:hi] for k, v in arrays.items()}


def test_tick_logger_logs_what_log_run_logs(nav_run, tmp_path):
    """The live path (one row at a time, events as they come) equals the batch path."""
    _, arrays, doc = nav_run
    sc = scenario_from_doc(doc)
    k_split = _split(doc)["tick"]
    lo, hi = k_split - 15, k_split + 15
    part = _slice(arrays, lo, hi)
    last = int(part["tick"][-1])
    events = [e for e in doc["events"] if e["tick"] <= last + 1]
    batch = read_rrd(write_rrd(tmp_path / "batch.rrd", part, {**doc, "events": events}, tick_latency=None))

    stream = new_recording(sc)
    stream.set_sinks(rr.FileSink(str(tmp_path / "live.rrd")))
    logger = TickLogger(stream, sc)
    fed = 0
    for k in range(hi - lo):
        tick = int(part["tick"][k])
        due = [e for e in events[fed:] if e["tick"] <= tick + 1]  # a decision at k carries tick k + 1
        fed += len(due)
        logger.log_tick({name: part[name][k] for name in part}, due)
    stream.flush()
    stream.disconnect()
    live = read_rrd(tmp_path / "live.rrd")
    assert live.recording_id == batch.recording_id
    assert content(live) == content(batch)


def test_arrows_and_tick_latency_are_optional_inputs(nav_run, tmp_path):
    _, arrays, doc = nav_run
    part = _slice(arrays, 0, 50)
    latency = np.linspace(0.001, 0.002, 50)
    rec = read_rrd(write_rrd(tmp_path / "x.rrd", part, doc, arrows=True, tick_latency=latency))
    ticks, _, values = rec.entities[ent.TICK_LATENCY].series(SCALAR)
    assert np.array_equal(ticks, part["tick"])
    np.testing.assert_allclose([v[0] for v in values], latency * 1e3)
    for path, name in ((ent.VELOCITY, "p"), (ent.CONTROL, "u")):
        vec = rec.entities[path].at("Arrows2D:vectors", 10)
        np.testing.assert_array_equal(np.array(vec), part[name][10].astype(np.float32))
        org = rec.entities[path].at("Arrows2D:origins", 10)
        np.testing.assert_array_equal(np.array(org), part["q"][10].astype(np.float32))
