"""Wire codec (protocol v2): typed arrays as a msgpack extension, every malformed payload named."""

import struct

import msgpack
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from pinswarm.components import Command, TableBatch
from pinswarm.protocol import PROTOCOL_VERSION, ProtocolError, decode, encode
from pinswarm.protocol import messages as pm
from pinswarm.protocol.codec import ARRAY_EXT

DTYPES = st.sampled_from([np.float64, np.int64, np.bool_, np.int32])


@settings(max_examples=150, deadline=None)
@given(hnp.arrays(DTYPES, hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=5)))
def test_arrays_round_trip_exactly(arr):
    msg = decode(encode("state", "run-a", 7, {"x": arr, "nested": [{"y": arr}]}), run="run-a")
    for got in (msg["body"]["x"], msg["body"]["nested"][0]["y"]):
        assert got.dtype == arr.dtype and got.shape == arr.shape
        np.testing.assert_array_equal(got, arr)
        got[...] = 0  # decoded arrays are writable copies, not views of the payload


def test_big_endian_and_strided_arrays_are_sent_little_endian_and_contiguous():
    a = np.arange(12, dtype=">f8").reshape(3, 4)[:, ::2]
    got = decode(encode("state", "r", 0, {"a": a}), run="r")["body"]["a"]
    assert got.dtype == np.dtype("<f8")
    np.testing.assert_array_equal(got, a)


def test_unsupported_dtypes_cannot_be_encoded():
    with pytest.raises(TypeError, match="dtype"):
        encode("state", "r", 0, {"a": np.zeros(2, dtype=np.float32)})


def _with_ext(data: bytes, code: int = ARRAY_EXT) -> bytes:
    return msgpack.packb(
        {
            "v": PROTOCOL_VERSION,
            "kind": "state",
            "run": "r",
            "tick": 0,
            "body": {"a": msgpack.ExtType(code, data)},
        },
        use_bin_type=True,
    )


@pytest.mark.parametrize(
    ("data", "code", "why"),
    [
        (b"", ARRAY_EXT, "truncated"),
        (bytes([9, 1]) + struct.pack("<I", 1) + b"\0" * 8, ARRAY_EXT, "dtype code 9"),
        (bytes([0, 1]) + struct.pack("<I", 2) + b"\0" * 8, ARRAY_EXT, "byte count"),
        (bytes([0, 3]) + struct.pack("<I", 1), ARRAY_EXT, "bad shape"),
        (bytes([0, 0]) + b"\0" * 8, 7, "extension type 7"),
    ],
)
def test_malformed_arrays_are_refused_with_the_reason(data, code, why):
    with pytest.raises(ProtocolError, match=why):
        decode(_with_ext(data, code), run="r")


@pytest.mark.parametrize(
    ("payload", "why"),
    [
        (b"\x00\xffgarbage", "not msgpack"),
        (msgpack.packb([1, 2]), "not a map"),
        (msgpack.packb({"v": 1, "kind": "state", "run": "r", "tick": 0, "body": {}}), "envelope.v"),
        (
            msgpack.packb({"v": PROTOCOL_VERSION, "kind": "state", "run": "x", "tick": 0, "body": {}}),
            "foreign run",
        ),
        (msgpack.packb({"v": PROTOCOL_VERSION, "kind": "state", "run": "r", "tick": -1, "body": {}}), "tick"),
        (msgpack.packb({"v": PROTOCOL_VERSION, "kind": "nope", "run": "r", "tick": 0, "body": {}}), "kind"),
    ],
)
def test_bad_envelopes_are_refused_naming_the_field(payload, why):
    with pytest.raises(ProtocolError, match=why):
        decode(payload, run="r", kinds={"state"})


def _batch(sent: int) -> TableBatch:
    return TableBatch(
        sent_tick=sent,
        senders=np.array([0, 1]),
        recipient_start=np.array([0, 1, 2]),
        recipients=np.array([1, 0]),
        entry_start=np.array([0, 2, 3]),
        ids=np.array([0, 1, 1]),
        stamps=np.array([4, 3, 4]),
        q=np.arange(6.0).reshape(3, 2),
        p=np.zeros((3, 2)),
        ref_group=np.array([0, -1]),
        ref_stamp=np.array([4, -1]),
        ref=np.array([[1.0, 2.0, 0.5, 0.0], [0.0, 0.0, 0.0, 0.0]]),
    )


def _cmd(ids: list[int]) -> Command:
    zeros = np.zeros((len(ids), 2))
    return Command(tick=4, ids=np.array(ids), u=np.ones((len(ids), 2)), q_ref=zeros, q_vn=zeros, p_vn=zeros)


def test_a_command_carries_its_tables_and_the_world_checks_their_senders():
    shards = {0: np.array([0, 1]), 1: np.array([2, 3])}
    msg = decode(encode("cmd", "r", 4, pm.cmd_body(0, _cmd([0, 1]), _batch(4))), run="r")
    shard, _, tables = pm.cmd_from(msg, 4, shards)
    assert shard == 0 and tables.sent_tick == 4
    np.testing.assert_array_equal(tables.q, _batch(4).q)
    for name in ("ref_group", "ref_stamp", "ref"):  # the relayed references (protocol v4)
        np.testing.assert_array_equal(getattr(tables, name), getattr(_batch(4), name))
    # The same tables claimed by shard 1, whose agents are 2 and 3: refused.
    bad = decode(encode("cmd", "r", 4, pm.cmd_body(1, _cmd([2, 3]), _batch(4))), run="r")
    with pytest.raises(ProtocolError, match="cmd.tables"):
        pm.cmd_from(bad, 4, shards)


def test_table_offsets_must_be_consistent():
    body = pm.tables_body(0, _batch(1))
    body["entry_start"] = np.array([0, 3, 2])
    with pytest.raises(ProtocolError, match="entry_start"):
        pm.tables_from({"tick": 1, "body": body}, 4)


def test_relayed_references_must_have_one_row_per_sender():
    body = pm.tables_body(0, _batch(1))
    body["ref"] = np.zeros((3, 4))
    with pytest.raises(ProtocolError, match="tables.ref"):
        pm.tables_from({"tick": 1, "body": body}, 4)
