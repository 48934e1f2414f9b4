"""Numba kernels and storage shared by the DIRECT-type optimizers (BIRMIN, I-DTC-GL).

Both methods keep a flat, preallocated partition of the unit cube in which every
rectangle carries an integer *size group* ``t`` (the number of divisions it went
through). Because both always divide a longest side, all rectangles of one group have
the same size, and a larger ``t`` means a smaller rectangle; the selection steps only
need the per-group minimum of a key (cost, or distance to the best point), which
:func:`group_argmin` finds in one O(N) pass. Orchestration (selection rules, division,
batching through the evaluator) lives in the algorithm modules.
"""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["group_argmin", "sq_dist_rows", "grow"]


@nb.njit(cache=True, nogil=True)
def group_argmin(key: np.ndarray, group: np.ndarray, n: int, n_groups: int,
                 newest: bool) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - numba
    """Per-group minimum of ``key[:n]``.

    Args:
        key: values (cost or distance) per rectangle.
        group: size group per rectangle (``0 <= group < n_groups``).
        n: number of live rectangles.
        n_groups: number of groups.
        newest: on ties take the highest index (the most recent rectangle), else the lowest.

    Returns:
        ``(idx, val)``: index of the minimiser per group (``-1`` if the group is empty) and
        the minimum (``inf`` for empty groups).
    """
    idx = np.full(n_groups, -1, dtype=np.int64)
    val = np.full(n_groups, np.inf)
    for i in range(n):
        g = group[i]
        k = key[i]
        if idx[g] < 0 or k < val[g] or (newest and k == val[g]):
            idx[g] = i
            val[g] = k
    return idx, val


@nb.njit(cache=True, nogil=True)
def sq_dist_rows(P: np.ndarray, lo: int, hi: int, x: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
    """``out[i] = ||P[i] - x||^2`` for ``lo <= i < hi``."""
    d = P.shape[1]
    for i in range(lo, hi):
        s = 0.0
        for j in range(d):
            v = P[i, j] - x[j]
            s += v * v
        out[i] = s


def grow(a: np.ndarray, need: int, cap_max: int) -> np.ndarray:
    """Return ``a`` or a copy with at least ``need`` rows (doubling, at most ``cap_max``)."""
    if need <= a.shape[0]:
        return a
    new = min(max(need, 2 * a.shape[0]), max(cap_max, need))
    out = np.empty((new,) + a.shape[1:], dtype=a.dtype)
    out[: a.shape[0]] = a
    return out
