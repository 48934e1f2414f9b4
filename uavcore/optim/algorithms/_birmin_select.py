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

from uavcore.optim.algorithms._direct import group_argmin, hull_mask

__all__ = ["find_po"]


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
