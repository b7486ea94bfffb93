"""Wire codec: msgpack envelopes with typed numpy arrays (never pickle), validated on receipt.

Envelope (schema version ``PROTOCOL_VERSION``)::

    {"v": 4, "kind": <str>, "run": <run id>, "tick": <int>, "body": {...}}

Arrays travel as the msgpack extension type ``ARRAY_EXT`` (1) whose data is ``<dtype code: u8>
<ndim: u8> <shape: ndim x u32 little-endian> <raw little-endian bytes>``; only the dtypes of
``ALLOWED_DTYPES`` are accepted, and the byte count must match dtype x shape. (Protocol v1 sent arrays
as ``{"__nd__": [dtype, shape, bytes]}`` maps, which made the decoder call a Python hook on every map of
a message; the extension type is decoded only where an array is, about 3x faster.)
"""

from __future__ import annotations

import math
import struct
from typing import Any

import msgpack
import numpy as np

PROTOCOL_VERSION = 4
ARRAY_EXT = 1
ALLOWED_DTYPES = {"<f8": 0, "<i8": 1, "|b1": 2, "<i4": 3, "|i1": 4}  # dtype -> code on the wire
_DTYPE_OF_CODE = {code: np.dtype(name) for name, code in ALLOWED_DTYPES.items()}
MAX_PAYLOAD_BYTES = 64 * 1024 * 1024
MAX_NDIM = 8


class ProtocolError(ValueError):
    """A payload that is not a valid message of the expected kind; the text says which field."""


def _default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        if obj.dtype == np.bool_:
            name = "|b1"
        else:
            name = obj.dtype.newbyteorder("<").str
            if name not in ALLOWED_DTYPES:
                raise TypeError(f"cannot encode arrays of dtype {obj.dtype}")
        arr = obj.astype(np.dtype(name), order="C", copy=False)  # keeps 0-d arrays 0-d
        header = struct.pack(f"<BB{arr.ndim}I", ALLOWED_DTYPES[name], arr.ndim, *arr.shape)
        return msgpack.ExtType(ARRAY_EXT, header + arr.tobytes())
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, tuple):
        return list(obj)
    raise TypeError(f"cannot encode {type(obj).__name__}")


def _ext_hook(code: int, data: bytes) -> Any:
    if code != ARRAY_EXT:
        raise ProtocolError(f"array: unknown extension type {code}")
    if len(data) < 2:
        raise ProtocolError("array: truncated header")
    dtype = _DTYPE_OF_CODE.get(data[0])
    if dtype is None:
        raise ProtocolError(f"array: dtype code {data[0]} not allowed")
    ndim = data[1]
    if ndim > MAX_NDIM or len(data) < 2 + 4 * ndim:
        raise ProtocolError("array: bad shape")
    shape = struct.unpack_from(f"<{ndim}I", data, 2)
    offset = 2 + 4 * ndim
    if math.prod(shape) * dtype.itemsize != len(data) - offset:
        raise ProtocolError("array: byte count does not match dtype and shape")
    return np.frombuffer(data, dtype=dtype, offset=offset).reshape(shape).copy()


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
        msg = msgpack.unpackb(bytes(payload), ext_hook=_ext_hook, raw=False, strict_map_key=True)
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
