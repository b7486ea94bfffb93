"""Wire protocol v2 of the distributed runtime: codec, message kinds, key layout (see docs/protocol.md)."""

from pinswarm.protocol.codec import PROTOCOL_VERSION, ProtocolError, decode, encode
from pinswarm.protocol.keys import Key, Keys, check_run_id

__all__ = ["PROTOCOL_VERSION", "Key", "Keys", "ProtocolError", "check_run_id", "decode", "encode"]
