"""Wire codec: msgpack envelopes with typed numpy arrays (never pickle), validated on receipt.

Envelope (schema version ``PROTOCOL_VERSION``)::

    {"v": 1, "kind": <str>, "run": <run id>, "tick": <int>, "body": {...}}

Arrays travel as ``{"__nd__": [dtype str, shape list, raw little-endian bytes]}``; only the dtypes in
``ALLOWED_DTYPES`` are accepted, and the byte count must match dtype x shape.
"""

from __future__ import annotations

from typing import Any

import msgpack
import numpy as np

PROTOCOL_VERSION = 1
ALLOWED_DTYPES = {"<f8", "<i8", "|b1", "<i4"}
MAX_PAYLOAD_BYTES = 64 * 1024 * 1024


class ProtocolError(ValueError):
    """A payload that is not a valid message of the expected kind; the text says which field."""


def _default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        arr = obj if obj.flags.c_contiguous else obj.copy(order="C")  # keeps 0-d arrays 0-d
        if arr.dtype == np.bool_:
            dt = "|b1"
        else:
            arr = arr.astype(arr.dtype.newbyteorder("<"), copy=False)
            dt = arr.dtype.str
        return {"__nd__": [dt, list(arr.shape), arr.tobytes()]}
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, tuple):
        return list(obj)
    raise TypeError(f"cannot encode {type(obj).__name__}")


def _hook(obj: dict) -> Any:
    if "__nd__" in obj:
        spec = obj["__nd__"]
        if not (isinstance(spec, list) and len(spec) == 3):
            raise ProtocolError("array: malformed __nd__ triple")
        dtype, shape, data = spec
        if dtype not in ALLOWED_DTYPES:
            raise ProtocolError(f"array: dtype {dtype!r} not allowed")
        if not (isinstance(shape, list) and all(isinstance(s, int) and s >= 0 for s in shape)):
            raise ProtocolError("array: bad shape")
        if not isinstance(data, bytes):
            raise ProtocolError("array: data is not bytes")
        dt = np.dtype(dtype)
        if int(np.prod(shape, dtype=np.int64)) * dt.itemsize != len(data):
            raise ProtocolError("array: byte count does not match dtype and shape")
        return np.frombuffer(data, dtype=dt).reshape(shape).copy()
    return obj


def encode(kind: str, run: str, tick: int, body: dict[str, Any]) -> bytes:
    return msgpack.packb(
        {"v": PROTOCOL_VERSION, "kind": kind, "run": run, "tick": int(tick), "body": body},
        default=_default,
        use_bin_type=True,
    )


def decode(payload: bytes, *, run: str | None = None, kinds: set[str] | None = None) -> dict[str, Any]:
    """Parse and check the envelope; raises ProtocolError naming what is wrong."""
    if not isinstance(payload, bytes | bytearray | memoryview):
        raise ProtocolError("payload: not bytes")
    if len(payload) > MAX_PAYLOAD_BYTES:
        raise ProtocolError("payload: too large")
    try:
        msg = msgpack.unpackb(bytes(payload), object_hook=_hook, raw=False, strict_map_key=True)
    except ProtocolError:
        raise
    except Exception as exc:  # msgpack raises several types for garbage
        raise ProtocolError(f"payload: not msgpack ({type(exc).__name__})") from None
    if not isinstance(msg, dict):
        raise ProtocolError("envelope: not a map")
    if msg.get("v") != PROTOCOL_VERSION:
        raise ProtocolError(f"envelope.v: expected {PROTOCOL_VERSION}, got {msg.get('v')!r}")
    if not isinstance(msg.get("kind"), str):
        raise ProtocolError("envelope.kind: missing")
    if kinds is not None and msg["kind"] not in kinds:
        raise ProtocolError(f"envelope.kind: unexpected {msg['kind']!r}")
    if run is not None and msg.get("run") != run:
        raise ProtocolError(f"envelope.run: foreign run {msg.get('run')!r}")
    if not isinstance(msg.get("tick"), int) or isinstance(msg.get("tick"), bool) or msg["tick"] < 0:
        raise ProtocolError("envelope.tick: not a non-negative integer")
    if not isinstance(msg.get("body"), dict):
        raise ProtocolError("envelope.body: not a map")
    return msg
