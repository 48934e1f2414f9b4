"""Numba kernels of the McClure terrain generator (array in, array out).

Point location on a 2-D triangulation by a *visibility walk*: from a start triangle,
repeatedly cross the edge whose barycentric coordinate of the query is most negative.
On a Delaunay triangulation this walk cannot cycle (Edelsbrunner's acyclicity of the
in-front/behind relation), so it always ends in the triangle that contains the query;
``max_steps`` only guards against floating-point trouble, and a query that hits it (or
leaves the hull) is reported as ``-1`` so that the caller can fall back to scipy.

The triangulation comes from :class:`scipy.spatial.Delaunay`: ``simplices[t]`` are the
three vertex indices of triangle ``t`` and ``neighbors[t, i]`` is the triangle across the
edge opposite vertex ``i`` (``-1`` on the hull).
"""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["EPS", "barycentric", "interpolate", "locate", "serpentine_grid"]

#: barycentric tolerance: a query with every coordinate >= -EPS is accepted (scipy's
#: ``find_simplex`` uses 100 * DBL_EPSILON as well).
EPS = 100.0 * np.finfo(np.float64).eps


@nb.njit(cache=True)
def _bary(px: np.ndarray, py: np.ndarray, a: int, b: int, c: int, qx: float, qy: float,
          out: np.ndarray) -> None:
    xa, ya = px[a], py[a]
    xb, yb = px[b], py[b]
    xc, yc = px[c], py[c]
    det = (xb - xa) * (yc - ya) - (xc - xa) * (yb - ya)
    la = ((xb - qx) * (yc - qy) - (xc - qx) * (yb - qy)) / det
    lb = ((xc - qx) * (ya - qy) - (xa - qx) * (yc - qy)) / det
    out[0] = la
    out[1] = lb
    out[2] = 1.0 - la - lb


@nb.njit(cache=True)
def locate(px: np.ndarray, py: np.ndarray, simplices: np.ndarray, neighbors: np.ndarray,
           qx: np.ndarray, qy: np.ndarray, start: np.ndarray, chain: bool,
           max_steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Triangle and barycentric coordinates of every query point.

    Args:
        px, py: vertex coordinates (float64).
        simplices: ``(T, 3)`` vertex indices (int32).
        neighbors: ``(T, 3)`` neighbour across the edge opposite each vertex (int32).
        qx, qy: query coordinates (float64, length Q).
        start: start triangle per query (length Q); with ``chain`` only ``start[0]`` is
            used and each later query starts where the previous one ended (for queries
            ordered so that consecutive ones are close, e.g. a serpentine grid).
        chain: see ``start``.
        max_steps: walk-length limit per query.

    Returns:
        ``(tri[Q] int64, bary[Q, 3] float64)``; ``tri[q] = -1`` where the walk failed.
    """
    nq = qx.shape[0]
    nt = simplices.shape[0]
    tri = np.empty(nq, dtype=np.int64)
    bary = np.empty((nq, 3), dtype=np.float64)
    lam = np.empty(3, dtype=np.float64)
    prev = start[0] if nq > 0 else 0
    for q in range(nq):
        t = prev if chain else start[q]
        if t < 0 or t >= nt:
            t = 0
        found = -1
        x = qx[q]
        y = qy[q]
        for _ in range(max_steps):
            _bary(px, py, simplices[t, 0], simplices[t, 1], simplices[t, 2], x, y, lam)
            k = 0
            if lam[1] < lam[k]:
                k = 1
            if lam[2] < lam[k]:
                k = 2
            if lam[k] >= -EPS:
                found = t
                break
            nxt = neighbors[t, k]
            if nxt < 0:
                break
            t = nxt
        tri[q] = found
        if found >= 0:
            bary[q, 0] = lam[0]
            bary[q, 1] = lam[1]
            bary[q, 2] = lam[2]
            prev = found
        else:
            bary[q, 0] = np.nan
            bary[q, 1] = np.nan
            bary[q, 2] = np.nan
    return tri, bary


@nb.njit(cache=True)
def barycentric(px: np.ndarray, py: np.ndarray, simplices: np.ndarray, tri: np.ndarray,
                qx: np.ndarray, qy: np.ndarray) -> np.ndarray:
    """Barycentric coordinates of each query in a given triangle (``tri[q] >= 0``)."""
    nq = qx.shape[0]
    bary = np.empty((nq, 3), dtype=np.float64)
    lam = np.empty(3, dtype=np.float64)
    for q in range(nq):
        t = tri[q]
        _bary(px, py, simplices[t, 0], simplices[t, 1], simplices[t, 2], qx[q], qy[q], lam)
        bary[q, 0] = lam[0]
        bary[q, 1] = lam[1]
        bary[q, 2] = lam[2]
    return bary


@nb.njit(cache=True)
def interpolate(values: np.ndarray, simplices: np.ndarray, tri: np.ndarray, bary: np.ndarray) -> np.ndarray:
    """``sum_i bary[q, i] * values[simplices[tri[q], i]]`` (NaN where ``tri[q] < 0``)."""
    nq = tri.shape[0]
    out = np.empty(nq, dtype=np.float64)
    for q in range(nq):
        t = tri[q]
        if t < 0:
            out[q] = np.nan
            continue
        out[q] = (bary[q, 0] * values[simplices[t, 0]] + bary[q, 1] * values[simplices[t, 1]]
                  + bary[q, 2] * values[simplices[t, 2]])
    return out


@nb.njit(cache=True)
def serpentine_grid(lin: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Query order of ``meshgrid(lin, lin)`` row by row, alternating direction.

    Returns ``(qx, qy, flat)`` where ``flat[q]`` is the row-major index of query ``q``, so
    consecutive queries are always neighbouring grid nodes (short walks, warm caches).
    """
    m = lin.shape[0]
    qx = np.empty(m * m, dtype=np.float64)
    qy = np.empty(m * m, dtype=np.float64)
    flat = np.empty(m * m, dtype=np.int64)
    q = 0
    for i in range(m):
        for jj in range(m):
            j = jj if i % 2 == 0 else m - 1 - jj
            qx[q] = lin[j]
            qy[q] = lin[i]
            flat[q] = i * m + j
            q += 1
    return qx, qy, flat
