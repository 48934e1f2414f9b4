"""Success-history memories (SHADE): the weighted Lehmer mean and the memory update."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

__all__ = ["SuccessMemory", "lehmer_mean", "memory_update", "successes"]


@nb.njit(cache=True)
def lehmer_mean(v, w, n):
    """The weighted Lehmer mean of ``v[:n]`` with weights ``w[:n]``."""
    any_inf = False
    for i in range(n):
        if math.isinf(w[i]):
            any_inf = True
    s = 0.0
    for i in range(n):
        s += (1.0 if math.isinf(w[i]) else 0.0) if any_inf else w[i]
    num = 0.0
    den = 0.0
    for i in range(n):
        if not (s > 0.0):
            wi = 1.0 / n
        elif any_inf:
            wi = (1.0 if math.isinf(w[i]) else 0.0) / s
        else:
            wi = w[i] / s
        den += wi * v[i]
        num += wi * v[i] * v[i]
    return 0.0 if den == 0.0 else num / den


@nb.njit(cache=True)
def memory_update(M_F, M_CR, k, S_F, S_CR, W, n):
    """In-place SHADE memory update (L-SHADE defaults: weighted
    Lehmer means, terminal ``M_CR = -1``, all slots cycled) with the first ``n`` successes.

    Returns the next slot (``k`` unchanged when ``n == 0``).
    """
    if n == 0:
        return k
    M_F[k] = lehmer_mean(S_F, W, n)
    mx = S_CR[0]
    for i in range(1, n):
        mx = max(mx, S_CR[i])
    if M_CR[k] == -1.0 or mx == 0.0:
        M_CR[k] = -1.0
    else:
        M_CR[k] = lehmer_mean(S_CR, W, n)
    return (k + 1) % M_F.shape[0]


@nb.njit(cache=True, inline="always")
def successes(f, fu, F, CR, n):
    """The strict improvements ``fu < f`` among the first ``n`` rows: their indices, ``F``,
    ``CR`` and weights ``|f - fu|`` -> ``(sel, S_F, S_CR, W, m)`` (the first ``m`` are set)."""
    sel = np.empty(n, dtype=np.int64)
    S_F = np.empty(n)
    S_CR = np.empty(n)
    W = np.empty(n)
    m = 0
    for i in range(n):
        if fu[i] < f[i]:
            sel[m] = i
            S_F[m] = F[i]
            S_CR[m] = CR[i]
            W[m] = abs(f[i] - fu[i])
            m += 1
    return sel, S_F, S_CR, W, m


class SuccessMemory:
    """SHADE success-history memory state: ``M_F``, ``M_CR`` with ``H`` slots, the slot ``k``
    written next, and ``n_cycled``, the number of slots the pointer cycles over (jSO keeps the
    last slot fixed). The updates run compiled (:func:`memory_update`, and jSO's blended form
    in :func:`uavcore.optim.algorithms.ea4eig.ea_jso_select`).

    Args:
        H: number of slots.
        init_f: initial ``M_F``.
        init_cr: initial ``M_CR``.
        n_cycled: slots cycled (default all ``H``).
    """

    def __init__(self, H: int, init_f: float = 0.5, init_cr: float = 0.5, n_cycled: int | None = None) -> None:
        if H < 1:
            msg = f"SuccessMemory: H must be >= 1, got {H}"
            raise ValueError(msg)
        self.H = int(H)
        self.M_F = np.full(self.H, float(init_f))
        self.M_CR = np.full(self.H, float(init_cr))
        self.k = 0
        self.n_cycled = n_cycled
