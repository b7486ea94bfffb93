"""The compiled kernels' own contract: exact graphs, checked arguments, a cache built once and safely.

The model's numbers are checked by the model's oracles (tests/model: eq 3 and eq 17 by hand, the
hypothesis properties) and the wirings' bit-identity (tests/distributed, tests/engine); these tests
cover what only the kernel layer does.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pinswarm.kernels import f64, lib
from pinswarm.network import block_proximity_edges, proximity_edges


def brute_force_edges(q: np.ndarray, r: float, active=None, block=None) -> np.ndarray:
    """Every pair (i < j) of one swarm with hypot(q_j - q_i) < r, lexicographic: the definition."""
    n = len(q)
    block = block or n
    rows = []
    for i in range(n):
        for j in range(i + 1, n):
            if i // block != j // block or (active is not None and not (active[i] and active[j])):
                continue
            if np.hypot(*(q[j] - q[i])) < r:
                rows.append((i, j))
    return np.array(rows, dtype=np.int64).reshape(-1, 2)


coords = st.one_of(
    st.floats(-20, 20, allow_nan=False),
    st.sampled_from([0.0, -0.0, 1.3, -1.3, 0.65, 2.6]),  # exact multiples of the range and cell edges
)


@settings(max_examples=80, deadline=None)
@given(
    pts=st.lists(st.tuples(coords, coords), min_size=0, max_size=40),
    r=st.sampled_from([0.5, 1.0, 1.3, 5.0]),
    data=st.data(),
)
def test_proximity_grid_equals_the_brute_force_definition(pts, r, data):
    q = np.array(pts, dtype=float).reshape(-1, 2)
    active = np.array(data.draw(st.lists(st.booleans(), min_size=len(q), max_size=len(q))), dtype=bool)
    assert np.array_equal(proximity_edges(q, r), brute_force_edges(q, r))
    assert np.array_equal(proximity_edges(q, r, active), brute_force_edges(q, r, active))
    if len(q) and len(q) % 2 == 0:
        half = len(q) // 2
        assert np.array_equal(block_proximity_edges(q, r, half), brute_force_edges(q, r, block=half))


def test_proximity_grid_far_off_and_non_finite_agents():
    far = 1e19  # cell index 7.7e18: beyond the grid's clamp (4e18)
    q = np.array([[0.0, 0.0], [1.0, 0.0], [far, 0.0], [far, 0.5], [-far, 0.2], [np.nan, 0.0], [np.inf, 1.0]])
    # the two far-off neighbours share a clamped cell and are still compared exactly; NaN/inf sense nobody
    assert proximity_edges(q, 1.3).tolist() == [[0, 1], [2, 3]]
    many = np.repeat([[0.0, 0.0]], 300, axis=0)  # more edges than the first guess of room: retried
    assert len(proximity_edges(many, 1.0)) == 300 * 299 // 2


def test_arguments_are_checked_by_kind():
    k = lib()
    q = np.zeros((3, 2))
    out = np.empty((8, 2), dtype=np.int64)
    with pytest.raises(TypeError, match="proximity_edges: argument 1 must be a C-contiguous float64"):
        k.proximity_edges(3, q.astype(np.float32), None, 3, 1.0, 8, out)
    with pytest.raises(TypeError, match="proximity_edges: argument 1"):
        k.proximity_edges(3, np.zeros((2, 3)).T, None, 3, 1.0, 8, out)  # not C-contiguous
    with pytest.raises(TypeError, match="proximity_edges: argument 6 must be a C-contiguous int64"):
        k.proximity_edges(3, q, None, 3, 1.0, 8, out.astype(np.float64))
    with pytest.raises(TypeError, match="proximity_edges: 6 arguments, expected 7"):
        k.proximity_edges(3, q, None, 3, 1.0, 8)
    assert k.proximity_edges(3, f64(q), None, 3, 1.0, 8, out) == 3


def _warm(cache: str) -> subprocess.Popen:
    env = {**os.environ, "PINSWARM_KERNEL_CACHE": cache}
    code = "from pinswarm.kernels import lib; print(lib().proximity_edges.__name__)"
    return subprocess.Popen(
        [sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def test_a_cold_cache_compiles_once_with_a_line_and_concurrent_first_uses_agree(tmp_path):
    cache = str(tmp_path / "cache")
    first = [_warm(cache) for _ in range(3)]  # three processes racing on a cold cache
    said = []
    for proc in first:
        out, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, err
        assert out.strip() == "proximity_edges"
        said.append("compiling the tick kernels" in err)
    assert any(said)  # whoever compiled said so (a late one may find the module built)
    built = [p for p in os.listdir(cache) if p.startswith("pinswarm-kernels-")]
    assert len(built) == 1 and not [p for p in os.listdir(cache) if p.startswith(".build-")]
    again = _warm(cache)
    out, err = again.communicate(timeout=120)
    assert again.returncode == 0 and err == ""  # warm: silent
