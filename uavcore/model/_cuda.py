"""Optional GPU batch cost with ``numba.cuda``: one CUDA thread per decision vector.

The per-row code is **the CPU kernel's own** (:func:`uavcore.model._kernels._row_terms` and
its helpers): their Python source is compiled a second time as CUDA device functions, so
the GPU computes the same formulas with the same operations (no FMA contraction: Numba's
CUDA target contracts only with ``fastmath``). Transcendentals come from CUDA's libdevice
instead of the C library, so results may differ from the CPU kernel in the last bits.

Scratch space is per-thread local memory of fixed size, which bounds the problem size:
``n + 2 <= MAX_POINTS`` path points and ``K <= MAX_THREATS`` threats.

Importing this module never needs CUDA; :func:`available` says whether a GPU can be used
and :func:`cost_batch` compiles on first use. Select it with ``Problem(..., device="cuda")``.
Tested in the CUDA simulator (``NUMBA_ENABLE_CUDASIM=1``) against the CPU kernel.
"""

from __future__ import annotations

import math
import types
from typing import Any

import numpy as np
from numba import cuda  # importable without a GPU; nothing is initialised until first use

from uavcore.model import _kernels as K
from uavcore.model.options import P_CLIMB_MAX, P_TURN_MAX, P_W1, P_W2, P_W3, P_W4

__all__ = ["MAX_POINTS", "MAX_THREATS", "available", "check_size", "cost_batch", "prepare"]

MAX_POINTS = 66
"""Largest path (start + waypoints + goal) the GPU kernel accepts: 64 waypoints."""

MAX_THREATS = 256
"""Largest number of threats the GPU kernel accepts."""

_THREADS_PER_BLOCK = 128
_kernel: Any = None


def available() -> bool:
    """True when ``numba.cuda`` can run kernels here (a GPU and a driver, or the simulator)."""
    try:
        return bool(cuda.is_available())
    except Exception:
        return False


def _rebind(fn: Any, namespace: dict[str, Any]) -> types.FunctionType:
    """``fn``'s Python function with its globals resolved in ``namespace``."""
    py = fn.py_func
    return types.FunctionType(py.__code__, namespace, py.__name__, py.__defaults__, py.__closure__)


def _build() -> Any:
    from numba import float64

    # the CPU kernel's functions, compiled again for the device, calling each other there
    ns = dict(K.__dict__)
    for name in ("_clip", "_mround_index", "_climb", "_clearance_violations"):
        ns[name] = cuda.jit(device=True, inline=True)(_rebind(getattr(K, name), ns))
    ns["decode_into"] = cuda.jit(device=True)(_rebind(K.decode_into, ns))
    row_terms = cuda.jit(device=True)(_rebind(K._row_terms, ns))
    s_rows, max_points, max_threats = K.S_ROWS, MAX_POINTS, MAX_THREATS

    @cuda.jit
    def kernel(X, H, start, goal, T, p, cos_turn, cos_climb, out, terms, want):
        r = cuda.grid(1)
        if r >= X.shape[0]:
            return
        sc = cuda.local.array((s_rows, max_points), float64)
        qk = cuda.local.array(max_threats, float64)
        t = cuda.local.array(4, float64)
        row_terms(X[r], H, start, goal, T, p, cos_turn, cos_climb, sc, qk, t)
        out[r] = p[P_W1] * t[0] + p[P_W2] * t[1] + p[P_W3] * t[2] + p[P_W4] * t[3]
        if want:
            for i in range(4):
                terms[r, i] = t[i]

    return kernel


def check_size(n_points: int, n_threats: int) -> None:
    """Raise ``ValueError`` when a problem is too large for the GPU kernel's scratch space."""
    if n_points > MAX_POINTS or n_threats > MAX_THREATS:
        msg = (f"the CUDA cost supports up to {MAX_POINTS - 2} waypoints and {MAX_THREATS} threats, "
               f"got {n_points - 2} waypoints and {n_threats} threats (use device='cpu')")
        raise ValueError(msg)


def prepare(H: np.ndarray, start: np.ndarray, goal: np.ndarray, threats: np.ndarray, heights: np.ndarray,
            p: np.ndarray) -> tuple[Any, ...]:
    """Upload a problem's constant arrays once (``Problem`` keeps the result).

    Raises:
        RuntimeError: no CUDA device is available.
        ValueError: more than :data:`MAX_THREATS` threats.
    """
    if not available():
        msg = "no CUDA device is available (numba.cuda.is_available() is False); use device='cpu'"
        raise RuntimeError(msg)
    check_size(2, threats.shape[0])
    T = np.ascontiguousarray(K.prepare_threats(threats, heights, p))
    return (cuda.to_device(H), cuda.to_device(start), cuda.to_device(goal), cuda.to_device(T), cuda.to_device(p),
            math.cos(p[P_TURN_MAX] * K.DEG2RAD), math.cos(p[P_CLIMB_MAX] * K.DEG2RAD), threats.shape[0])


def cost_batch(X: np.ndarray, dev: tuple[Any, ...], out: np.ndarray, terms: np.ndarray) -> None:
    """GPU version of :func:`uavcore.model._kernels.cost_batch_serial` on arrays from :func:`prepare`.

    ``out[pop]`` receives the totals and ``terms`` (``[pop, 4]``, or ``[0, 4]`` for none) the
    unweighted F1..F4.

    Raises:
        ValueError: more than :data:`MAX_POINTS` path points.
    """
    global _kernel
    check_size(X.shape[1] // 3 + 2, dev[-1])
    pop = X.shape[0]
    if pop == 0:
        return
    if _kernel is None:
        _kernel = _build()
    dH, dstart, dgoal, dT, dp, cos_turn, cos_climb = dev[:7]
    want = terms.shape[0] > 0
    d_out = cuda.device_array(pop)
    d_terms = cuda.device_array((pop if want else 1, 4))
    blocks = (pop + _THREADS_PER_BLOCK - 1) // _THREADS_PER_BLOCK
    _kernel[blocks, _THREADS_PER_BLOCK](cuda.to_device(np.ascontiguousarray(X)), dH, dstart, dgoal, dT, dp,
                                        cos_turn, cos_climb, d_out, d_terms, want)
    out[:] = d_out.copy_to_host()
    if want:
        terms[:] = d_terms.copy_to_host()
