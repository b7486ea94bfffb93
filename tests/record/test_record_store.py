"""The record on disk: atomic files tied by run id and digest, chunks read back, summaries per chunk."""

from __future__ import annotations

import io
import json
import shutil
import zipfile

import numpy as np
import pytest

from pinswarm.components import WorldState
from pinswarm.engine import Engine
from pinswarm.engine.summary import RunSummary, summarize
from pinswarm.record import ChunkWriter, RecordError, load_run, write_run
from pinswarm.record.files import write_npz_stream
from pinswarm.scenario import load_scenario

SHORT = 300  # ticks


@pytest.fixture(scope="module")
def runs():
    """Two short runs of one scenario that differ only in their seed."""
    out = {}
    for seed in (1, 2):
        sc = load_scenario("paper-navigation", overrides={"seed": seed, "world.duration": SHORT * 0.02})
        out[seed] = (sc, Engine(sc).run())
    return out


def test_npz_bytes_equal_numpy_writer(runs):
    """The streamed npz writer writes, entry for entry, the bytes ``np.lib.format`` writes."""
    arrays = runs[1][1].arrays
    buf = io.BytesIO()
    members = [(n, a.shape, a.dtype, np.array_split(a, 7)) for n, a in arrays.items()]
    write_npz_stream(buf, members)
    with zipfile.ZipFile(buf) as zf:
        for name, a in arrays.items():
            ref = io.BytesIO()
            np.lib.format.write_array(ref, np.ascontiguousarray(a), allow_pickle=False)
            assert zf.read(f"{name}.npy") == ref.getvalue(), name


def test_run_json_of_another_run_is_refused(runs, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for seed, d in ((1, a), (2, b)):
        write_run(d, runs[seed][1].arrays, runs[seed][1].document())
    arrays, doc = load_run(a)
    assert doc["run_id"] and doc["npz_digest"].startswith("sha256:")
    assert np.array_equal(arrays["q"], runs[1][1].arrays["q"])
    # A kill between the two renames of the old writer left seed-2 arrays beside a seed-1 run.json.
    shutil.copy(b / "run.npz", a / "run.npz")
    with pytest.raises(RecordError, match="different runs"):
        load_run(a)


def test_arrays_changed_under_the_same_run_id_are_refused(runs, tmp_path):
    res = runs[1][1]
    write_run(tmp_path, res.arrays, res.document(), run_id="r1")
    other = dict(res.arrays, q=res.arrays["q"] + 1e-12)
    write_run(tmp_path / "x", other, res.document(), run_id="r1")
    shutil.copy(tmp_path / "x" / "run.npz", tmp_path / "run.npz")
    with pytest.raises(RecordError, match="digest"):
        load_run(tmp_path)


def test_no_record_is_a_clear_error(tmp_path):
    with pytest.raises(RecordError, match="no run record"):
        load_run(tmp_path)


def test_chunks_read_back_and_consolidate(runs, tmp_path):
    """Rows streamed in small chunks read back (partial) as the first rows, and consolidate into the
    record the in-memory engine gives."""
    sc, ref = runs[1]
    engine = Engine(sc, out=tmp_path, run_id="chunked")
    engine.recorder.sink.chunk_bytes = 20_000  # many chunks
    for _ in range(120):
        engine.step()
    engine.recorder.sink.flush()
    part, doc = load_run(tmp_path)
    assert doc["partial"] and doc["run_id"] == "chunked" and doc["chunks"] > 3
    assert doc["last_tick"] == part["tick"][-1] < 120
    for name, a in part.items():
        assert np.array_equal(a, ref.arrays[name][: len(a)], equal_nan=True), name
    assert doc["events"] == [e for e in ref.events if e["tick"] <= doc["last_tick"]]
    result = engine.run()
    engine.write_record(result.document())
    arrays, doc = load_run(tmp_path)
    assert not (tmp_path / "chunks").exists() and "partial" not in doc
    assert sorted(arrays) == sorted(ref.arrays)
    for name in arrays:
        assert np.array_equal(arrays[name], ref.arrays[name], equal_nan=True), name
    assert doc["summary"] == json.loads(json.dumps(ref.summary)) and doc["events"] == ref.events


@pytest.mark.parametrize("chunk", [1, 7, 64])
def test_summary_fed_by_chunks_equals_the_whole(runs, chunk):
    sc, res = runs[2]
    final = WorldState(
        tick=SHORT, q=res.final_q, p=res.final_p, failed=np.zeros(sc.n_agents, bool), edges=None
    )
    acc = RunSummary(sc)
    t = len(res.arrays["tick"])
    for lo in range(0, t, chunk):
        acc.add({k: v[lo : lo + chunk] for k, v in res.arrays.items()})
    assert acc.finish(res.events, final) == summarize(sc, res.arrays, res.events, final)


def test_chunk_of_another_run_is_refused(runs, tmp_path):
    sc, _ = runs[1]
    w = ChunkWriter(tmp_path, "one", {"scenario": sc.to_dict()})
    w.append({"tick": np.int64(0), "q": np.zeros((2, 2))})
    w.flush()
    other = ChunkWriter(tmp_path / "o", "two", {})
    other.append({"tick": np.int64(1), "q": np.zeros((2, 2))})
    other.flush()
    shutil.copy(tmp_path / "o" / "chunks" / "000000.npz", tmp_path / "chunks" / "000001.npz")
    with pytest.raises(RecordError, match="of run 'two'"):
        load_run(tmp_path)
