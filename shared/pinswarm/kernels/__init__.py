"""The tick's compiled kernels: C loops over whole arrays, called through ctypes.

One implementation: the numpy expressions these loops replaced are gone, and the oracles of the model
(the hand-computed eq 3 / eq 17 tests, the hypothesis properties, ``up`` equal to ``simulate`` and
batched runs equal to runs alone) check the kernels. :mod:`pinswarm.kernels.build` compiles them once
per source change; the library is loaded at first use (about 1 ms from a warm cache).

Arguments are C-contiguous float64 / int64 / uint8 arrays, passed by address: :func:`f64`, :func:`i64`
and :func:`u8` make an argument so (a copy only when it is not already), :func:`ptr` takes its address.
"""

from __future__ import annotations

import ctypes
import functools

import numpy as np

_I = ctypes.c_int64
_D = ctypes.c_double
_P = ctypes.c_void_p

# name -> (restype, argtypes)
SIGNATURES = {
    "pk_beta_agents": (_I, [_I, _P, _P, _P, _I, _P, _P, _I, _P, _P, _D, _D, _P, _P, _P, _P, _P, _P]),
    "pk_sight_blocked": (None, [_I, _P, _P, _I, _P, _P, _I, _P, _P, _P]),
    "pk_static_hazards": (
        _I,
        [_I, _P, _P, _P, _I, _P, _P, _I, _P, _P, _I, _P, _P, _I, _D, _D, _D, _P, _P, _P, _P],
    ),
    "pk_min_accel": (None, [_I, _P, _P, _P, _P, _D, _P]),
    "pk_barrier_rows": (None, [_I, _P, _P, _P, _D, _P, _P, _P, _P, _D, _D, _D, _P, _P]),
    "pk_speed_rows": (_I, [_I, _P, _D, _D, _P, _P, _P]),
    "pk_solve_qp": (None, [_I, _I, _P, _P, _P, _P, _D, _P, _P, _P, _P]),
    "pk_filter": (ctypes.c_int, [_I, _P, _P, _I, _P, _P, _P, _D, _P, _P]),
    "pk_neighbours": (_I, [_I, _P, _P, _P, _P, _P, _P, _P, _P]),
    "pk_proximity_edges": (_I, [_I, _P, _P, _I, _D, _I, _P]),
    "pk_pair_rows": (None, [ctypes.c_int, _I, _P, _P, _P, _P]),
    "pk_pair_sum": (None, [ctypes.c_int, _I, _I, _P, _P, _P, _P, ctypes.c_int, _P, _P, _P]),
}

# pk_pair_rows / pk_pair_sum terms
ALPHA, REPULSION, BETA = 0, 1, 2

_lib = None


class _Kernels:
    """The loaded library's functions, with their ctypes signatures, as attributes."""

    def __init__(self, cdll: ctypes.CDLL):
        for name, (restype, argtypes) in SIGNATURES.items():
            fn = getattr(cdll, name)
            fn.restype = restype
            fn.argtypes = argtypes
            setattr(self, name.removeprefix("pk_"), fn)


def lib() -> _Kernels:
    """The kernels (compiled on the first call ever, loaded on the first call of the process)."""
    global _lib
    if _lib is None:
        from pinswarm.kernels.build import load

        _lib = _Kernels(load())
    return _lib


def f64(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


def i64(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.int64)


def u8(a) -> np.ndarray:
    """A bool array as bytes (0/1) without a copy when it is contiguous."""
    a = np.ascontiguousarray(a)
    return a.view(np.uint8) if a.dtype == np.bool_ else a.astype(np.uint8)


def ptr(a: np.ndarray | None) -> int | None:
    """The address of a contiguous array's data (None for None: a NULL pointer)."""
    return None if a is None else a.__array_interface__["data"][0]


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
