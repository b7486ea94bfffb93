"""Message kinds of protocol v1: component messages <-> validated msgpack bodies.

=========  ==============================  ======================================================
kind       key (see ``keys``)              body
=========  ==============================  ======================================================
state      ``world/state``                 q (N,2) f8, p (N,2) f8, failed (N,) bool, edges (E,2) i8
cmd        ``agents/<shard>/cmd``          shard, ids (n,), u, q_ref, q_vn, p_vn (n,2) f8
tables     ``agents/<shard>/tables``       shard, senders (M,), recipient_start (M+1,), recipients,
                                           entry_start (M+1,), ids, stamps (E,) i8, q, p (E,2) f8
assign     ``monitor/assign``              assignment {group, pin, minimal, broken, groups[]},
                                           observed (tick seen, -1 initial), metric, stranded, events
ref        ``operator/<op>/ref``           operator, observed, ref {gid, q_ref, p_ref, index, status}
                                           or nil, events
row        ``world/row``                   row {t, tick, q, p, u, group, ...: one recorded row}, events,
                                           tick_latency (s or nil)
control    ``control/<target>``            command, args (launcher / gateway -> services)
status     ``status/<service>``            service, state, detail
=========  ==============================  ======================================================

``tick`` in the envelope is the tick the message belongs to: the state's tick, the tick a command is
for, the tick an assignment or a reference takes effect, a table batch's send tick.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pinswarm.components.messages import (
    Assignment,
    Command,
    GroupInfo,
    Reference,
    TableBatch,
    WorldState,
)
from pinswarm.protocol.codec import ProtocolError

KINDS = {"state", "cmd", "tables", "assign", "ref", "control", "status", "row"}
REFERENCE_STATUSES = {"ok", "arrived", "no_path", "idle", "external"}


# ----------------------------------------------------------------------------- validation helpers
def _get(body: dict, name: str, where: str) -> Any:
    if name not in body:
        raise ProtocolError(f"{where}.{name}: missing")
    return body[name]


def _int(body: dict, name: str, where: str, lo: int = 0, hi: int | None = None) -> int:
    v = _get(body, name, where)
    if not isinstance(v, int) or isinstance(v, bool) or v < lo or (hi is not None and v > hi):
        raise ProtocolError(f"{where}.{name}: expected an integer in [{lo}, {hi}]")
    return v


def _arr(body: dict, name: str, where: str, dtype: str, shape: tuple) -> np.ndarray:
    v = _get(body, name, where)
    if not isinstance(v, np.ndarray):
        raise ProtocolError(f"{where}.{name}: expected an array")
    if v.dtype != np.dtype(dtype):
        raise ProtocolError(f"{where}.{name}: expected dtype {dtype}, got {v.dtype}")
    if v.ndim != len(shape) or any(s is not None and s != d for s, d in zip(shape, v.shape, strict=True)):
        raise ProtocolError(f"{where}.{name}: expected shape {shape}, got {v.shape}")
    if v.dtype.kind == "f" and name in ("q", "p", "u") and not np.isfinite(v).all():
        raise ProtocolError(f"{where}.{name}: non-finite values")
    return v


def _ids(v: np.ndarray, n: int, where: str) -> np.ndarray:
    if len(v) and (v.min() < 0 or v.max() >= n):
        raise ProtocolError(f"{where}: agent id out of range")
    return v


def _xy(v: Any, where: str) -> tuple[float, float]:
    if not (isinstance(v, list) and len(v) == 2 and all(isinstance(x, int | float) for x in v)):
        raise ProtocolError(f"{where}: expected [x, y]")
    return float(v[0]), float(v[1])


def _events(body: dict, where: str) -> list[dict]:
    ev = _get(body, "events", where)
    if not isinstance(ev, list) or not all(
        isinstance(e, dict) and isinstance(e.get("kind"), str) for e in ev
    ):
        raise ProtocolError(f"{where}.events: expected a list of event maps")
    return ev


# ----------------------------------------------------------------------------- state
def state_body(s: WorldState) -> dict:
    return {"q": s.q, "p": s.p, "failed": s.failed, "edges": s.edges}


def state_from(msg: dict, n: int) -> WorldState:
    b = msg["body"]
    q = _arr(b, "q", "state", "<f8", (n, 2))
    p = _arr(b, "p", "state", "<f8", (n, 2))
    failed = _arr(b, "failed", "state", "|b1", (n,))
    edges = _arr(b, "edges", "state", "<i8", (None, 2))
    _ids(edges.reshape(-1), n, "state.edges")
    return WorldState(tick=msg["tick"], q=q, p=p, failed=failed, edges=edges)


# ----------------------------------------------------------------------------- cmd
def cmd_body(shard: int, c: Command) -> dict:
    return {"shard": shard, "ids": c.ids, "u": c.u, "q_ref": c.q_ref, "q_vn": c.q_vn, "p_vn": c.p_vn}


def cmd_from(msg: dict, n: int, shard_ids: dict[int, np.ndarray]) -> tuple[int, Command]:
    b = msg["body"]
    shard = _int(b, "shard", "cmd")
    if shard not in shard_ids:
        raise ProtocolError("cmd.shard: unknown shard")
    ids = _arr(b, "ids", "cmd", "<i8", (None,))
    if not np.array_equal(ids, shard_ids[shard]):
        raise ProtocolError("cmd.ids: not the shard's agents")
    m = len(ids)
    arrays = {k: _arr(b, k, "cmd", "<f8", (m, 2)) for k in ("u", "q_ref", "q_vn", "p_vn")}
    return shard, Command(tick=msg["tick"], ids=ids, **arrays)


# ----------------------------------------------------------------------------- tables
def tables_body(shard: int, batch: TableBatch) -> dict:
    return {
        "shard": shard,
        "senders": batch.senders,
        "recipient_start": batch.recipient_start,
        "recipients": batch.recipients,
        "entry_start": batch.entry_start,
        "ids": batch.ids,
        "stamps": batch.stamps,
        "q": batch.q,
        "p": batch.p,
    }


def _offsets(body: dict, name: str, m: int, total: int) -> np.ndarray:
    v = _arr(body, name, "tables", "<i8", (m + 1,))
    if v[0] != 0 or v[-1] != total or (np.diff(v) < 0).any():
        raise ProtocolError(f"tables.{name}: expected non-decreasing offsets from 0 to {total}")
    return v


def tables_from(msg: dict, n: int) -> tuple[int, TableBatch]:
    b = msg["body"]
    shard = _int(b, "shard", "tables")
    senders = _ids(_arr(b, "senders", "tables", "<i8", (None,)), n, "tables.senders")
    m = len(senders)
    recipients = _ids(_arr(b, "recipients", "tables", "<i8", (None,)), n, "tables.recipients")
    ids = _ids(_arr(b, "ids", "tables", "<i8", (None,)), n, "tables.ids")
    e = len(ids)
    batch = TableBatch(
        sent_tick=msg["tick"],
        senders=senders,
        recipient_start=_offsets(b, "recipient_start", m, len(recipients)),
        recipients=recipients,
        entry_start=_offsets(b, "entry_start", m, e),
        ids=ids,
        stamps=_arr(b, "stamps", "tables", "<i8", (e,)),
        q=_arr(b, "q", "tables", "<f8", (e, 2)),
        p=_arr(b, "p", "tables", "<f8", (e, 2)),
    )
    return shard, batch


# ----------------------------------------------------------------------------- assign
def assign_body(a: Assignment, observed: int, metric, stranded, events: list[dict]) -> dict:
    return {
        "assignment": {
            "group": a.group,
            "pin": a.pin,
            "minimal": a.minimal,
            "broken": a.broken.astype(np.int64),
            "groups": [
                {
                    "gid": g.gid,
                    "members": list(g.members),
                    "pin": g.pin,
                    "minimal": g.minimal,
                    "operator": g.operator,
                    "goal": list(g.goal),
                }
                for g in a.groups
            ],
        },
        "observed": observed,
        "metric": metric,
        "stranded": stranded,
        "events": events,
    }


def assign_from(msg: dict, n: int) -> tuple[Assignment, int, np.ndarray | None, np.ndarray | None, list]:
    b = msg["body"]
    a = _get(b, "assignment", "assign")
    if not isinstance(a, dict):
        raise ProtocolError("assign.assignment: expected a map")
    group = _arr(a, "group", "assign.assignment", "<i8", (n,))
    pin = _arr(a, "pin", "assign.assignment", "|b1", (n,))
    minimal = _arr(a, "minimal", "assign.assignment", "|b1", (n,))
    broken = _arr(a, "broken", "assign.assignment", "<i8", (None, 2))
    raw_groups = _get(a, "groups", "assign.assignment")
    if not isinstance(raw_groups, list):
        raise ProtocolError("assign.assignment.groups: expected a list")
    groups = []
    for i, g in enumerate(raw_groups):
        where = f"assign.assignment.groups[{i}]"
        if not isinstance(g, dict):
            raise ProtocolError(f"{where}: expected a map")
        members = _get(g, "members", where)
        if not isinstance(members, list) or not all(isinstance(m, int) and 0 <= m < n for m in members):
            raise ProtocolError(f"{where}.members: expected agent ids")
        mini = _get(g, "minimal", where)
        if not isinstance(mini, bool):
            raise ProtocolError(f"{where}.minimal: expected a bool")
        groups.append(
            GroupInfo(
                gid=_int(g, "gid", where),
                members=tuple(members),
                pin=_int(g, "pin", where, -1),
                minimal=mini,
                operator=_int(g, "operator", where),
                goal=_xy(_get(g, "goal", where), f"{where}.goal"),
            )
        )
    observed = _get(b, "observed", "assign")
    if not isinstance(observed, int) or observed < -1:
        raise ProtocolError("assign.observed: expected an integer >= -1")
    metric = b.get("metric")
    stranded = b.get("stranded")
    if observed >= 0:
        metric = _arr(b, "metric", "assign", "<f8", (n,))
        stranded = _arr(b, "stranded", "assign", "|b1", (n,))
    assignment = Assignment(
        tick=msg["tick"], group=group, pin=pin, minimal=minimal, broken=broken, groups=tuple(groups)
    )
    return assignment, observed, metric, stranded, _events(b, "assign")


# ----------------------------------------------------------------------------- ref
def ref_body(operator: int, observed: int, ref: Reference | None, events: list[dict]) -> dict:
    r = None
    if ref is not None:
        r = {
            "gid": ref.gid,
            "q_ref": list(ref.q_ref),
            "p_ref": list(ref.p_ref),
            "index": ref.waypoint_index,
            "status": ref.status,
        }
    return {"operator": operator, "observed": observed, "ref": r, "events": events}


def ref_from(msg: dict, operators: int) -> tuple[int, int, Reference | None, list]:
    b = msg["body"]
    op = _int(b, "operator", "ref", 0, operators - 1)
    observed = _get(b, "observed", "ref")
    if not isinstance(observed, int) or observed < -1:
        raise ProtocolError("ref.observed: expected an integer >= -1")
    r = _get(b, "ref", "ref")
    ref = None
    if r is not None:
        if not isinstance(r, dict):
            raise ProtocolError("ref.ref: expected a map or nil")
        status = _get(r, "status", "ref.ref")
        if status not in REFERENCE_STATUSES:
            raise ProtocolError("ref.ref.status: unknown")
        ref = Reference(
            tick=msg["tick"],
            operator=op,
            gid=_int(r, "gid", "ref.ref"),
            q_ref=_xy(_get(r, "q_ref", "ref.ref"), "ref.ref.q_ref"),
            p_ref=_xy(_get(r, "p_ref", "ref.ref"), "ref.ref.p_ref"),
            waypoint_index=_int(r, "index", "ref.ref", -1),
            status=status,
        )
    return op, observed, ref, _events(b, "ref")


# ----------------------------------------------------------------------------- control / status
def control_from(msg: dict) -> tuple[str, dict]:
    b = msg["body"]
    cmd = _get(b, "command", "control")
    args = b.get("args", {})
    if not isinstance(cmd, str) or not isinstance(args, dict):
        raise ProtocolError("control: expected command (str) and args (map)")
    return cmd, args


ROW_SHAPES = {
    "t": ("<f8", ()),
    "tick": ("<i8", ()),
    "q": ("<f8", (2,)),
    "p": ("<f8", (2,)),
    "u": ("<f8", (2,)),
    "group": ("<i8", ()),
    "pin": ("|b1", ()),
    "minimal": ("|b1", ()),
    "metric": ("<f8", ()),
    "q_ref": ("<f8", (2,)),
    "q_vn": ("<f8", (2,)),
    "p_vn": ("<f8", (2,)),
    "stranded": ("|b1", ()),
}


def row_from(msg: dict, n: int) -> tuple[dict, list[dict], float | None]:
    b = msg["body"]
    raw = _get(b, "row", "row")
    if not isinstance(raw, dict):
        raise ProtocolError("row.row: expected a map")
    row = {}
    for name, (dtype, tail) in ROW_SHAPES.items():
        shape = tail if name in ("t", "tick") else (n, *tail)
        row[name] = _arr(raw, name, "row.row", dtype, shape)
    lat = b.get("tick_latency")
    if lat is not None and not isinstance(lat, float):
        raise ProtocolError("row.tick_latency: expected seconds or nil")
    return row, _events(b, "row"), lat
