"""The run record: ``run.npz`` (one row per recorded tick) and ``run.json`` (scenario, events, summary).

Both files are byte-for-byte deterministic: the zip entries carry a fixed timestamp, arrays are written in
a fixed order, and the JSON is sorted with no wall-clock content.

Arrays (row k: the state at tick k, the input applied from k to k+1, and the grouping used to compute it):

===========  =========  ==========================================================================
``t``        (T,)       time of tick k, seconds
``tick``     (T,)       tick index k
``q, p, u``  (T, N, 2)  position, velocity, the input integrated (after the safety filter)
``u_nominal`` (T, N, 2) the nominal input of eq 17 (equal to ``u`` under the paper model)
``safety``   (T, N)     safety filter mode: 0 untouched, 1 saturated at u_max, 2 a barrier row binds,
                        3 infeasible (least-violation fallback); see ``pinswarm.model.safety``
``group``    (T, N)     group id, -1 for a failed agent
``pin``      (T, N)     pin flag (g_i of eq 16)
``minimal``  (T, N)     member of a minimal group
``metric``   (T, N)     connectivity metric (eq 11), NaN when isolated
``q_ref``    (T, N, 2)  navigation reference of eq 16 (waypoint), NaN where g_i = 0
``q_vn``     (T, N, 2)  the agent's own virtual-node estimate (eq 14), NaN outside minimal groups
``p_vn``     (T, N, 2)  its velocity part
``stranded`` (T, N)     live agent in a graph component holding no pin
===========  =========  ==========================================================================
"""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path
from typing import Any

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
RECORD_VERSION = 1
# dtype of each recorded array; every other array is float64.
ARRAY_DTYPES = {
    "tick": np.int64,
    "group": np.int64,
    "pin": bool,
    "minimal": bool,
    "stranded": bool,
    "safety": np.int8,
}


def write_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write ``arrays`` as an uncompressed .npz with fixed zip metadata (reproducible bytes)."""
    names = [n for n in ARRAY_ORDER if n in arrays] + sorted(n for n in arrays if n not in ARRAY_ORDER)
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_STORED) as zf:
        for name in names:
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.ascontiguousarray(arrays[name]), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.external_attr = 0o644 << 16
            zf.writestr(info, buf.getvalue())


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating | float):
        f = float(obj)
        return f if np.isfinite(f) else None
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def dumps_json(doc: dict[str, Any]) -> str:
    return json.dumps(_jsonable(doc), sort_keys=True, indent=1, allow_nan=False) + "\n"


def write_run(out_dir: str | Path, arrays: dict[str, np.ndarray], doc: dict[str, Any]) -> Path:
    """Write ``OUT/run.npz`` and ``OUT/run.json``; returns the folder."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_npz(out / "run.npz", arrays)
    (out / "run.json").write_text(dumps_json({"record_version": RECORD_VERSION, **doc}))
    return out


def load_run(run_dir: str | Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    d = Path(run_dir)
    with np.load(d / "run.npz", allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    doc = json.loads((d / "run.json").read_text())
    return arrays, doc
