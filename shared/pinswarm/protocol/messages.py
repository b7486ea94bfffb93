"""Message kinds of protocol v4: component messages <-> validated msgpack bodies.

=========  ==============================  ======================================================
kind       key (see ``keys``)              body
=========  ==============================  ======================================================
state      ``world/state``                 q (N,2) f8, p (N,2) f8, failed (N,) bool, edges (E,2) i8
tick       ``world/tick``                  state (a state body), assignment (the map of an assign),
                                           refs [ref bodies, operator order], tables [tables bodies]
cmd        ``agents/<shard>/cmd``          shard, ids (n,), u, u_nominal, q_ref, q_vn, p_vn (n,2) f8,
                                           safety (n,) i1, tables or nil
(tables)   inside cmd and tick             shard, senders (M,), recipient_start (M+1,), recipients,
                                           entry_start (M+1,), ids, stamps (E,) i8, q, p (E,2) f8,
                                           ref_group, ref_stamp (M,) i8, ref (M,4) f8
assign     ``monitor/assign``              assignment {group, pin, minimal, broken, groups[]},
                                           observed (tick seen, -1 initial), metric, stranded, events
ref        ``operator/<op>/ref``           operator, observed, ref {gid, q_ref, p_ref, index, status, rejoin}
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

import math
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

KINDS = {"state", "tick", "cmd", "assign", "ref", "control", "status", "row"}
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
    if v.dtype.kind == "f" and name in ("q", "p", "u", "u_nominal") and not np.isfinite(v).all():
        raise ProtocolError(f"{where}.{name}: non-finite values")
    return v


def _ids(v: np.ndarray, n: int, where: str) -> np.ndarray:
    if len(v) and (v.min() < 0 or v.max() >= n):
        raise ProtocolError(f"{where}: agent id out of range")
    return v


def _xy(v: Any, where: str) -> tuple[float, float]:
    if not (
        isinstance(v, list)
        and len(v) == 2
        and all(isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) for x in v)
    ):
        raise ProtocolError(f"{where}: expected [x, y], two finite numbers")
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
def cmd_body(shard: int, c: Command, tables: TableBatch | None = None) -> dict:
    """A shard's command for tick k, with the tables its agents send at k (the world relays them)."""
    return {
        "shard": shard,
        "ids": c.ids,
        "u": c.u,
        "u_nominal": c.nominal(),
        "safety": c.safety_modes(),
        "q_ref": c.q_ref,
        "q_vn": c.q_vn,
        "p_vn": c.p_vn,
        "tables": None if tables is None else tables_body(shard, tables),
    }


def cmd_from(msg: dict, n: int, shard_ids: dict[int, np.ndarray]) -> tuple[int, Command, TableBatch | None]:
    b = msg["body"]
    shard = _int(b, "shard", "cmd")
    if shard not in shard_ids:
        raise ProtocolError("cmd.shard: unknown shard")
    ids = _arr(b, "ids", "cmd", "<i8", (None,))
    if not np.array_equal(ids, shard_ids[shard]):
        raise ProtocolError("cmd.ids: not the shard's agents")
    m = len(ids)
    arrays = {k: _arr(b, k, "cmd", "<f8", (m, 2)) for k in ("u", "u_nominal", "q_ref", "q_vn", "p_vn")}
    arrays["safety"] = _arr(b, "safety", "cmd", "|i1", (m,))
    raw = _get(b, "tables", "cmd")
    tables = None
    if raw is not None:
        if not isinstance(raw, dict):
            raise ProtocolError("cmd.tables: expected a map or nil")
        owner, tables = tables_from({"tick": msg["tick"], "body": raw}, n, "cmd.tables")
        if owner != shard or not np.isin(tables.senders, ids).all():
            raise ProtocolError("cmd.tables: senders outside the shard")
    return shard, Command(tick=msg["tick"], ids=ids, **arrays), tables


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
        "ref_group": batch.ref_group,
        "ref_stamp": batch.ref_stamp,
        "ref": batch.ref,
    }


def _offsets(body: dict, name: str, m: int, total: int, where: str) -> np.ndarray:
    v = _arr(body, name, where, "<i8", (m + 1,))
    if v[0] != 0 or v[-1] != total or (np.diff(v) < 0).any():
        raise ProtocolError(f"{where}.{name}: expected non-decreasing offsets from 0 to {total}")
    return v


def tables_from(msg: dict, n: int, where: str = "tables") -> tuple[int, TableBatch]:
    b = msg["body"]
    shard = _int(b, "shard", where)
    senders = _ids(_arr(b, "senders", where, "<i8", (None,)), n, f"{where}.senders")
    m = len(senders)
    recipients = _ids(_arr(b, "recipients", where, "<i8", (None,)), n, f"{where}.recipients")
    ids = _ids(_arr(b, "ids", where, "<i8", (None,)), n, f"{where}.ids")
    e = len(ids)
    batch = TableBatch(
        sent_tick=msg["tick"],
        senders=senders,
        recipient_start=_offsets(b, "recipient_start", m, len(recipients), where),
        recipients=recipients,
        entry_start=_offsets(b, "entry_start", m, e, where),
        ids=ids,
        stamps=_arr(b, "stamps", where, "<i8", (e,)),
        q=_arr(b, "q", where, "<f8", (e, 2)),
        p=_arr(b, "p", where, "<f8", (e, 2)),
        ref_group=_arr(b, "ref_group", where, "<i8", (m,)),
        ref_stamp=_arr(b, "ref_stamp", where, "<i8", (m,)),
        ref=_arr(b, "ref", where, "<f8", (m, 4)),
    )
    return shard, batch


# ----------------------------------------------------------------------------- assign
def assign_body(a: Assignment, observed: int, metric, stranded, events: list[dict]) -> dict:
    return {
        "assignment": assignment_body(a),
        "observed": observed,
        "metric": metric,
        "stranded": stranded,
        "events": events,
    }


def assignment_body(a: Assignment) -> dict:
    return {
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
    }


def assignment_from(a: Any, tick: int, n: int, where: str) -> Assignment:
    """An ``assignment`` map (of an ``assign`` or a ``tick`` body) in force from ``tick``."""
    if not isinstance(a, dict):
        raise ProtocolError(f"{where}: expected a map")
    group = _arr(a, "group", where, "<i8", (n,))
    pin = _arr(a, "pin", where, "|b1", (n,))
    minimal = _arr(a, "minimal", where, "|b1", (n,))
    broken = _arr(a, "broken", where, "<i8", (None, 2))
    _ids(broken.reshape(-1), n, f"{where}.broken")
    raw_groups = _get(a, "groups", where)
    if not isinstance(raw_groups, list):
        raise ProtocolError(f"{where}.groups: expected a list")
    groups = []
    for i, g in enumerate(raw_groups):
        where_g = f"{where}.groups[{i}]"
        groups.append(_group_info(g, n, where_g))
    return Assignment(tick=tick, group=group, pin=pin, minimal=minimal, broken=broken, groups=tuple(groups))


def _group_info(g: Any, n: int, where: str) -> GroupInfo:
    if not isinstance(g, dict):
        raise ProtocolError(f"{where}: expected a map")
    members = _get(g, "members", where)
    if not isinstance(members, list) or not all(isinstance(m, int) and 0 <= m < n for m in members):
        raise ProtocolError(f"{where}.members: expected agent ids")
    mini = _get(g, "minimal", where)
    if not isinstance(mini, bool):
        raise ProtocolError(f"{where}.minimal: expected a bool")
    return GroupInfo(
        gid=_int(g, "gid", where),
        members=tuple(members),
        pin=_int(g, "pin", where, -1),
        minimal=mini,
        operator=_int(g, "operator", where),
        goal=_xy(_get(g, "goal", where), f"{where}.goal"),
    )


def assign_from(msg: dict, n: int) -> tuple[Assignment, int, np.ndarray | None, np.ndarray | None, list]:
    b = msg["body"]
    assignment = assignment_from(_get(b, "assignment", "assign"), msg["tick"], n, "assign.assignment")
    observed = _get(b, "observed", "assign")
    if not isinstance(observed, int) or observed < -1:
        raise ProtocolError("assign.observed: expected an integer >= -1")
    metric = b.get("metric")
    stranded = b.get("stranded")
    if observed >= 0:
        metric = _arr(b, "metric", "assign", "<f8", (n,))
        stranded = _arr(b, "stranded", "assign", "|b1", (n,))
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
            "rejoin": [[int(a), float(x), float(y)] for a, x, y in ref.rejoin],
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
            rejoin=_rejoin(r.get("rejoin", [])),
        )
    return op, observed, ref, _events(b, "ref")


def _rejoin(raw) -> tuple[tuple[int, float, float], ...]:
    """``ref.ref.rejoin``: [[agent, x, y], ...] with finite coordinates."""
    if not isinstance(raw, list):
        raise ProtocolError("ref.ref.rejoin: expected a list")
    out = []
    for e in raw:
        if not (isinstance(e, list) and len(e) == 3) or isinstance(e[0], bool) or not isinstance(e[0], int):
            raise ProtocolError("ref.ref.rejoin: expected [agent, x, y] entries")
        if e[0] < 0:
            raise ProtocolError("ref.ref.rejoin: agent must be >= 0")
        x, y = _xy(e[1:], "ref.ref.rejoin")
        if not (np.isfinite(x) and np.isfinite(y)):
            raise ProtocolError("ref.ref.rejoin: coordinates must be finite")
        out.append((int(e[0]), x, y))
    return tuple(out)


# ----------------------------------------------------------------------------- tick
def tick_body(state: WorldState, assignment: dict, refs: list[dict], tables: list[dict]) -> dict:
    """Everything an agent shard needs for tick k, in one message (the world relays it).

    ``assignment``: the ``assignment`` map in force at k (from the monitor's ``assign``); ``refs``: every
    operator's ``ref`` body for k, in operator order; ``tables``: the ``tables`` bodies the shards sent
    with their commands of k - 1.
    """
    return {"state": state_body(state), "assignment": assignment, "refs": refs, "tables": tables}


def tick_from(
    msg: dict, n: int, operators: int
) -> tuple[WorldState, Assignment, dict[int, Reference | None], list[TableBatch]]:
    b = msg["body"]
    k = msg["tick"]
    state = state_from({"tick": k, "body": _get(b, "state", "tick")}, n)
    assignment = assignment_from(_get(b, "assignment", "tick"), k, n, "tick.assignment")
    raw_refs = _get(b, "refs", "tick")
    if not isinstance(raw_refs, list) or len(raw_refs) != operators:
        raise ProtocolError(f"tick.refs: expected {operators} ref bodies")
    refs: dict[int, Reference | None] = {}
    for body in raw_refs:
        if not isinstance(body, dict):
            raise ProtocolError("tick.refs: expected maps")
        op, _, ref, _ = ref_from({"tick": k, "body": body}, operators)
        refs[op] = ref
    if len(refs) != operators:
        raise ProtocolError("tick.refs: an operator appears twice")
    raw_tables = _get(b, "tables", "tick")
    if not isinstance(raw_tables, list) or not all(isinstance(t, dict) for t in raw_tables):
        raise ProtocolError("tick.tables: expected a list of tables bodies")
    tables = [tables_from({"tick": k - 1, "body": t}, n, "tick.tables")[1] for t in raw_tables]
    return state, assignment, refs, tables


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
    "u_nominal": ("<f8", (2,)),
    "safety": ("|i1", ()),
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
