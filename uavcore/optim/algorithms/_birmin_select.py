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


@nb.njit(cache=True, error_model="numpy")
def _po_from_minima(idx, val, n_groups, diam, f_gen, not_impr, d, ep):
    """:func:`find_po` from the per-group minima ``(idx, val)`` (as :func:`group_argmin`).

    Divisions follow IEEE (and NumPy's and MATLAB's) rules, ``x / 0 = ±inf`` or NaN
    (``error_model="numpy"``): deep in a partition the group diameters, rounded to 12 decimals as
    the reference rounds them, become equal or 0, and Numba's default would raise
    ``ZeroDivisionError`` there."""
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


# One binary min-heap of (value, index) per size group, in flat arrays: ``hv[g]`` / ``hi[g]`` the
# values and indices (grown by doubling), ``hs[g]`` the size. Ordered by value, then index; the keys
# are distinct (a rectangle enters each group once) and never NaN (a NaN switches to the scan), so
# the top is the group's smallest value with the lowest index whatever the heap's layout. Typed lists
# of tuples with ``heapq`` cost 2.5 us per push and pop against 0.06 us for these arrays.


@nb.njit(cache=True)
def _push(hv, hi, hs, g, v, i):
    while len(hv) <= g:
        hv.append(np.empty(16))
        hi.append(np.empty(16, dtype=np.int64))
    vals = hv[g]
    idxs = hi[g]
    size = hs[g]
    if size == vals.size:
        nv = np.empty(2 * size)
        ni = np.empty(2 * size, dtype=np.int64)
        nv[:size] = vals
        ni[:size] = idxs
        hv[g] = nv
        hi[g] = ni
        vals = nv
        idxs = ni
    pos = size
    while pos > 0:
        par = (pos - 1) >> 1
        pv = vals[par]
        pi = idxs[par]
        if pv < v or (pv == v and pi < i):
            break
        vals[pos] = pv
        idxs[pos] = pi
        pos = par
    vals[pos] = v
    idxs[pos] = i
    hs[g] = size + 1


@nb.njit(cache=True)
def _pop(vals, idxs, hs, g):
    """Remove the top of group ``g``'s heap (``vals``, ``idxs``)."""
    size = hs[g] - 1
    hs[g] = size
    lv = vals[size]
    li = idxs[size]
    pos = 0
    while True:
        c = 2 * pos + 1
        if c >= size:
            break
        if c + 1 < size and (vals[c + 1] < vals[c] or (vals[c + 1] == vals[c] and idxs[c + 1] < idxs[c])):
            c += 1
        if lv < vals[c] or (lv == vals[c] and li < idxs[c]):
            break
        vals[pos] = vals[c]
        idxs[pos] = idxs[c]
        pos = c
    vals[pos] = lv
    idxs[pos] = li


@nb.njit(cache=True)
def _build_heaps(FM, G, n, nan_seen, hs):
    """The heaps ``(hv, hi)`` of the first ``n`` rectangles (sizes into ``hs``, zero on entry)."""
    hv = List()
    hi = List()
    hv.append(np.empty(16))
    hi.append(np.empty(16, dtype=np.int64))
    for i in range(n):
        if math.isnan(FM[i]):
            nan_seen[0] = True
        _push(hv, hi, hs, G[i], FM[i], i)
    return hv, hi


@nb.njit(cache=True)
def _select_incremental(hv, hi, hs, nan_seen, FM, G, n, changed, n_groups, diam, f_gen, not_impr, d, ep, idx, val,
                        n_known):
    """Record the rectangles ``changed`` since the last call (divided: one group deeper with a new
    value; or new), then :func:`find_po` from the heaps' minima -- or from a full scan once a NaN
    value was seen (a NaN breaks the heap order; ``group_argmin`` has numpy's NaN rule).

    ``idx, val`` (room for ``n_groups``) hold the group minima of the last call for the groups
    below ``n_known`` and are updated in place. Only a group that a changed rectangle entered or
    left (its group, and the one above for a divided rectangle) can have a new minimum; the others
    keep theirs, so only those heaps are read."""
    for q in range(changed.shape[0]):
        i = changed[q]
        v = FM[i]
        if math.isnan(v):
            nan_seen[0] = True
        if not nan_seen[0]:
            _push(hv, hi, hs, G[i], v, i)
    if nan_seen[0]:
        return find_po(FM, G, n, n_groups, diam, f_gen, not_impr, d, ep)
    dirty = np.zeros(n_groups, dtype=np.bool_)
    for g in range(n_known, n_groups):
        dirty[g] = True
    for q in range(changed.shape[0]):
        g = G[changed[q]]
        dirty[g] = True
        if g > 0:
            dirty[g - 1] = True
    for g in range(n_groups):
        if not dirty[g]:
            continue
        idx[g] = -1
        val[g] = np.inf
        if g < len(hv):
            vals = hv[g]
            idxs = hi[g]
            while hs[g] > 0:
                v = vals[0]
                i = idxs[0]
                if G[i] == g and FM[i] == v:  # a rectangle's value is fixed while it stays in a group
                    idx[g] = i
                    val[g] = v
                    break
                _pop(vals, idxs, hs, g)  # stale: the rectangle was divided (it moved one group deeper)
    return _po_from_minima(idx[:n_groups], val[:n_groups], n_groups, diam, f_gen, not_impr, d, ep)


HEAP_FROM = 8192
"""Partition size from which :class:`GroupMinima` keeps heaps. Below it a full scan is as cheap
(DV 10, B = 1e3: 50-52 ms per run either way, heaps from the start 55-57 ms); above it the heaps
win: DV 5 with 60 000 evaluations 146 ms (from 8 192) against 176 ms (from 32 768) and 177-210 ms
(never); DV 10 with 150 000, 320 / 340 / 420-450 ms."""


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
        self._heaps = None  # (values, indices) per group, from heap_from rectangles on
        self._nan = np.zeros(1, dtype=np.bool_)
        self._hs = np.zeros(0, dtype=np.int64)  # heap sizes per group
        self._idx = np.empty(0, dtype=np.int64)  # the group minima of the last call (heap mode)
        self._val = np.empty(0)
        self._known = 0  # groups whose minima _idx / _val hold

    def _grow(self, n_groups: int) -> None:
        """Room for ``n_groups`` groups in the per-group arrays (new groups: empty, minima unknown)."""
        if self._idx.size >= n_groups:
            return
        add = max(n_groups, 2 * self._idx.size, 64) - self._idx.size
        self._hs = np.concatenate([self._hs, np.zeros(add, dtype=np.int64)])
        self._idx = np.concatenate([self._idx, np.full(add, -1, dtype=np.int64)])
        self._val = np.concatenate([self._val, np.full(add, np.inf)])

    def select(self, FM: np.ndarray, G: np.ndarray, n: int, changed: np.ndarray, n_groups: int,
               diam: np.ndarray, f_gen: float, not_impr: int, d: int, ep: float) -> np.ndarray:
        """:func:`find_po` on the first ``n`` rectangles; ``changed``: the rectangles divided or
        created since the last call."""
        if self._heaps is None:
            if n < self._heap_from:
                return find_po(FM, G, n, n_groups, diam, f_gen, not_impr, d, ep)
            self._grow(n_groups)
            self._heaps = _build_heaps(FM, G, n, self._nan, self._hs)
            changed = changed[:0]
        self._grow(n_groups)
        hv, hi = self._heaps
        rows = _select_incremental(hv, hi, self._hs, self._nan, FM, G, n, changed, n_groups, diam, f_gen, not_impr,
                                   d, ep, self._idx, self._val, self._known)
        self._known = n_groups
        return rows
