"""Elementwise transcendental functions computed by the C library's ``libm``, one element at a
time, for result-bearing Python code (optimizers, problems, the terrain generator).

numpy's float64 ``exp``, ``log``, ``sin``, ``cos``, ``tan``, ``power``, ... are dispatched at run
time by CPU: on AVX-512 CPUs they run numpy's own SIMD implementations (``X86_V4`` in
``numpy.lib.introspect.opt_func_info()``), whose last bit can differ from glibc's, so the same
code gives other numbers on another machine. These kernels call ``math.<f>`` in a Numba loop:
Numba lowers it to one call of the libm function per element (with Intel SVML disabled, as
``uavcore`` does on import, nothing vectorises those calls), so the result equals Python's
``math.<f>`` of each element on every CPU with the same glibc.

Numba kernels need none of this: ``math.<f>`` inside ``njit`` code already calls libm. Each
function takes an array-like of any shape and returns a new float64 array of that shape
(a 0-d array for a scalar).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numpy.typing import ArrayLike

__all__ = ["cos", "exp", "log", "power", "sin", "tan"]


@nb.njit(cache=True)
def _cos(x, out):
    for i in range(x.shape[0]):
        out[i] = math.cos(x[i])


@nb.njit(cache=True)
def _sin(x, out):
    for i in range(x.shape[0]):
        out[i] = math.sin(x[i])


@nb.njit(cache=True)
def _tan(x, out):
    for i in range(x.shape[0]):
        out[i] = math.tan(x[i])


@nb.njit(cache=True)
def _exp(x, out):
    for i in range(x.shape[0]):
        out[i] = math.exp(x[i])


@nb.njit(cache=True)
def _log(x, out):
    for i in range(x.shape[0]):
        out[i] = math.log(x[i])  # in Numba, libm's: -inf at 0, NaN below (Python's math.log raises)


@nb.njit(cache=True)
def _power(x, y, out):
    for i in range(x.shape[0]):
        out[i] = math.pow(x[i], y[i])


def _unary(kernel: object, x: ArrayLike) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    flat = np.ascontiguousarray(a).reshape(-1)
    out = np.empty(flat.shape[0])
    kernel(flat, out)
    return out.reshape(a.shape)


def cos(x: ArrayLike) -> np.ndarray:
    """``cos`` of each element, by libm (``np.cos`` with machine-independent bits)."""
    return _unary(_cos, x)


def sin(x: ArrayLike) -> np.ndarray:
    """``sin`` of each element, by libm (``np.sin`` with machine-independent bits)."""
    return _unary(_sin, x)


def tan(x: ArrayLike) -> np.ndarray:
    """``tan`` of each element, by libm (``np.tan`` with machine-independent bits)."""
    return _unary(_tan, x)


def exp(x: ArrayLike) -> np.ndarray:
    """``exp`` of each element, by libm (``np.exp`` with machine-independent bits)."""
    return _unary(_exp, x)


def log(x: ArrayLike) -> np.ndarray:
    """Natural logarithm of each element, by libm (``np.log`` with machine-independent bits:
    ``-inf`` at 0, NaN below, without numpy's warnings)."""
    return _unary(_log, x)


def power(x: ArrayLike, y: ArrayLike) -> np.ndarray:
    """``x ** y`` elementwise (broadcast), by libm's ``pow`` (``np.power`` of floats with
    machine-independent bits)."""
    a, b = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
    fa = np.ascontiguousarray(a).reshape(-1)
    fb = np.ascontiguousarray(b).reshape(-1)
    out = np.empty(fa.shape[0])
    _power(fa, fb, out)
    return out.reshape(a.shape)
