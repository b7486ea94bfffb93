"""The tick's compiled kernels: C loops over whole arrays, in the CPython module ``_pk``.

One implementation: the numpy expressions these loops replaced are gone, and the oracles of the model
(the hand-computed eq 3 / eq 17 tests, the hypothesis properties, ``up`` equal to ``simulate`` and
batched runs equal to runs alone) check the kernels. :mod:`pinswarm.kernels.build` compiles the module
once per source change; it is loaded at first use (about 1 ms from a warm cache).

Array arguments are C-contiguous float64 / int64 / one-byte arrays (or None, where a kernel takes
NULL): :func:`f64`, :func:`i64` and :func:`u8` make an argument so, copying only when it is not
already. The module checks each argument's kind; the callers own the sizes.
"""

from __future__ import annotations

import functools

import numpy as np

# pair_rows / pair_sum terms
ALPHA, REPULSION, BETA = 0, 1, 2

_lib = None


def lib():
    """The kernels' module (compiled on the first call ever, loaded on the first call of the process)."""
    global _lib
    if _lib is None:
        from pinswarm.kernels.build import load

        _lib = load()
    return _lib


def f64(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


def i64(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.int64)


def u8(a) -> np.ndarray:
    """A bool (or uint8) array as contiguous bytes, without a copy when it already is."""
    a = np.ascontiguousarray(a)
    return a if a.dtype in (np.bool_, np.uint8) else a.astype(np.uint8)


@functools.lru_cache(maxsize=32)
def model_constants(params) -> np.ndarray:
    """The constants of eqs 3-10 in the order of terms.c's ``K_*`` (read-only)."""
    c_phi = abs(params.a - params.b) / np.sqrt(4.0 * params.a * params.b)  # eq 7's c, as phi() has it
    k = np.array(
        [
            params.epsilon, params.r_alpha, params.d_alpha, params.h, params.a, params.b, c_phi,
            params.c1_alpha, params.c2_alpha, params.d_beta, params.c1_beta, params.c2_beta,
        ],
        dtype=np.float64,
    )  # fmt: skip
    k.setflags(write=False)
    return k
