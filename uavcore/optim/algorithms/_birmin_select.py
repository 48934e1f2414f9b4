"""BIRMIN's selection step (``Find_po``) compiled: per-group minima, the globally-biased
choice of the groups and the convex hull, in one Numba call per iteration.

It computes exactly what :meth:`uavcore.optim.algorithms.birmin.BIRMIN._select` (with
:func:`~uavcore.optim.algorithms._direct.group_argmin` and
:func:`~uavcore.optim.algorithms.birmin.hull_points`) computes with numpy: the same
floating-point operations in the same order (rounding to ``1e-12`` by ``rint``, as
``np.round``; unique points in lexicographic order, as ``np.unique(axis=0)``; numpy's
``argmin`` rule that the first NaN wins), so the partition and the results are
bit-identical. The profile showed the numpy version at about 0.2 ms per iteration, more
than the cost of the iteration's evaluations at DV 10.
"""

from __future__ import annotations

import heapq
import math

import numba as nb
import numpy as np
from numba.typed import List

from uavcore.optim.algorithms._direct import group_argmin, hull_mask

__all__ = ["GroupMinima", "find_po"]


@nb.njit(cache=True)
def _hull_subset(xv, yv, tol):
    """Positions ``0..m-1`` (ascending) of the points on the convex hull of ``(xv, yv)``
    after rounding to ``tol``, duplicates of a hull point included (``hull_points``)."""
    m = xv.shape[0]
    xr = np.rint(xv / tol) * tol
    yr = np.rint(yv / tol) * tol
    # lexicographic order (x, then y); a stable insertion sort (m is small: one per group)
    order = np.arange(m)
    for i in range(1, m):
        k = order[i]
        j = i - 1
        while j >= 0 and (xr[order[j]] > xr[k] or (xr[order[j]] == xr[k] and yr[order[j]] > yr[k])):
            order[j + 1] = order[j]
            j -= 1
        order[j + 1] = k
    ux = np.empty(m)
    uy = np.empty(m)
    inv = np.empty(m, dtype=np.int64)
    u = -1
    for q in range(m):
        k = order[q]
        if u < 0 or xr[k] != ux[u] or yr[k] != uy[u]:
            u += 1
            ux[u] = xr[k]
            uy[u] = yr[k]
        inv[k] = u
    keep = hull_mask(ux[:u + 1].copy(), uy[:u + 1].copy())
    cnt = 0
    for k in range(m):
        if keep[inv[k]]:
            cnt += 1
    out = np.empty(cnt, dtype=np.int64)
    c = 0
    for k in range(m):
        if keep[inv[k]]:
            out[c] = k
            c += 1
    return out


@nb.njit(cache=True)
def find_po(FM, G, n, n_groups, diam, f_gen, not_impr, d, ep):
    """The potentially optimal rectangles (indices into the partition), as ``BIRMIN._select``.

    Args:
        FM: the rectangles' best values; G: their size groups; n: live rectangles;
        n_groups: groups; diam: size per group; f_gen: best value so far;
        not_impr: iterations without improvement; d: dimension; ep: ``BIRMIN.ep``.
    """
    idx, val = group_argmin(FM, G, n, n_groups, False)
    return _po_from_minima(idx, val, n_groups, diam, f_gen, not_impr, d, ep)


@nb.njit(cache=True)
def _po_from_minima(idx, val, n_groups, diam, f_gen, not_impr, d, ep):
    """:func:`find_po` from the per-group minima ``(idx, val)`` (as :func:`group_argmin`)."""
    jj = -1
    for g in range(n_groups):
        if idx[g] >= 0:
            jj = g
            break
    shift = max(ep * abs(f_gen), 1e-8)
    ratio = np.empty(n_groups)
    any_finite = False
    for g in range(n_groups):
        if idx[g] >= 0:
            ratio[g] = (val[g] - f_gen + shift) / diam[g]
        else:
            ratio[g] = math.inf
        if math.isfinite(ratio[g]):
            any_finite = True
    if not any_finite:
        out = np.empty(1, dtype=np.int64)
        out[0] = idx[jj]
        return out
    i_min = 0
    for g in range(n_groups):  # numpy argmin: the first NaN, else the first minimum
        if math.isnan(ratio[g]):
            i_min = g
            break
        if ratio[g] < ratio[i_min]:
            i_min = g
    i_m = i_min - jj
    if not_impr > 5 * d and not_impr % 5 != 0:
        i_m -= (6 * i_m) // 8
    jl = i_m + jj
    if i_m <= 1:
        cnt = 0
        for g in range(n_groups):
            if idx[g] >= 0 and g <= jl:
                cnt += 1
        out = np.empty(cnt, dtype=np.int64)
        c = 0
        for g in range(n_groups):
            if idx[g] >= 0 and g <= jl:
                out[c] = idx[g]
                c += 1
        return out
    a1 = diam[i_min]
    b1 = val[i_min]
    a2 = diam[jj]
    b2 = val[jj]
    slope = (b2 - b1) / (a2 - a1)
    const = b1 - slope * a1
    ca = np.empty(n_groups, dtype=np.int64)
    m = 0
    for g in range(n_groups):
        if idx[g] >= 0 and g <= jl:
            v = val[g]
            if v <= slope * diam[g] + const + 1e-8 and math.isfinite(v):
                ca[m] = g
                m += 1
    if m == 0:
        for g in range(n_groups):
            if idx[g] >= 0 and math.isfinite(val[g]):
                ca[m] = g
                m += 1
    xs = np.empty(m)
    ys = np.empty(m)
    for q in range(m):
        xs[q] = diam[ca[q]]
        ys[q] = val[ca[q]]
    h = _hull_subset(xs, ys, 1e-12)
    out = np.empty(h.shape[0], dtype=np.int64)
    for q in range(h.shape[0]):
        out[q] = idx[ca[h[q]]]
    return out


_ENTRY = nb.types.Tuple((nb.float64, nb.int64))


@nb.njit(cache=True)
def _push(heaps, g, v, i):
    while len(heaps) <= g:
        heaps.append(List.empty_list(_ENTRY))
    heapq.heappush(heaps[g], (v, i))


@nb.njit(cache=True)
def _build_heaps(FM, G, n, nan_seen):
    """One heap of ``(value, index)`` per size group holding the first ``n`` rectangles."""
    heaps = List()
    heaps.append(List.empty_list(_ENTRY))
    for i in range(n):
        if math.isnan(FM[i]):
            nan_seen[0] = True
        _push(heaps, G[i], FM[i], i)
    return heaps


@nb.njit(cache=True)
def _select_incremental(heaps, nan_seen, FM, G, n, changed, n_groups, diam, f_gen, not_impr, d, ep):
    """Record the rectangles ``changed`` since the last call (divided: one group deeper with a new
    value; or new), then :func:`find_po` from the heaps' minima -- or from a full scan once a NaN
    value was seen (a NaN breaks the heap order; ``group_argmin`` has numpy's NaN rule)."""
    for q in range(changed.shape[0]):
        i = changed[q]
        v = FM[i]
        if math.isnan(v):
            nan_seen[0] = True
        if not nan_seen[0]:
            _push(heaps, G[i], v, i)
    if nan_seen[0]:
        return find_po(FM, G, n, n_groups, diam, f_gen, not_impr, d, ep)
    idx = np.full(n_groups, -1, dtype=np.int64)
    val = np.full(n_groups, np.inf)
    for g in range(min(n_groups, len(heaps))):
        h = heaps[g]
        while len(h) > 0:
            v, i = h[0]
            if G[i] == g and FM[i] == v:  # a rectangle's value is fixed while it stays in a group
                idx[g] = i
                val[g] = v
                break
            heapq.heappop(h)  # stale: the rectangle was divided (it moved one group deeper)
    return _po_from_minima(idx, val, n_groups, diam, f_gen, not_impr, d, ep)


HEAP_FROM = 32768
"""Partition size from which :class:`GroupMinima` keeps heaps (below it a full scan is cheaper
than the heaps' bookkeeping: measured at DV 10, B = 1e3)."""


class GroupMinima:
    """Per-size-group minima of BIRMIN's partition, kept up to date instead of rescanned.

    BIRMIN divides a few rectangles per iteration, so rescanning all ``n`` rectangles for the
    group minima (:func:`group_argmin`) makes a run quadratic in its budget (at B = 3e4, DV 5,
    Find_po was 58 % of the wall time). From :data:`HEAP_FROM` rectangles on, each group keeps
    a binary heap of ``(value, index)`` with lazy deletion: a divided rectangle's old entry is
    dropped when it reaches the top (its group no longer matches). The top of a heap is the
    group's smallest value with the lowest index among equal values -- exactly
    :func:`group_argmin` with ``newest=False`` -- so the selection, and every result, is
    bit-identical; a NaN value (no heap order) switches back to the full scan for the rest of
    the run.
    """

    def __init__(self, heap_from: int = HEAP_FROM) -> None:
        self._heap_from = int(heap_from)
        self._heaps = None
        self._nan = np.zeros(1, dtype=np.bool_)

    def select(self, FM: np.ndarray, G: np.ndarray, n: int, changed: np.ndarray, n_groups: int,
               diam: np.ndarray, f_gen: float, not_impr: int, d: int, ep: float) -> np.ndarray:
        """:func:`find_po` on the first ``n`` rectangles; ``changed``: the rectangles divided or
        created since the last call."""
        if self._heaps is None:
            if n < self._heap_from:
                return find_po(FM, G, n, n_groups, diam, f_gen, not_impr, d, ep)
            self._heaps = _build_heaps(FM, G, n, self._nan)
            changed = changed[:0]
        return _select_incremental(self._heaps, self._nan, FM, G, n, changed, n_groups, diam, f_gen, not_impr,
                                   d, ep)
