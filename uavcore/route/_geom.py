"""Numba kernels of the route oracle: segment-versus-disc tests and the lattice searches.

Kept apart from the orchestration in :mod:`uavcore.route.oracle`. Distances are xy distances
from a threat centre to a segment, exactly the quantity the cost's F2 thresholds at ``R + D``.
"""

from __future__ import annotations

import heapq
import math

import numba
import numpy as np

_STAY = -2  # parent marker of a "stay" (r = 0) step in the layered search
_FROM_START = -1


@numba.njit(cache=True, nogil=True)
def seg_dist2(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> float:
    """Squared distance from ``(cx, cy)`` to the segment ``a -> b`` (a point if ``a == b``)."""
    ux = bx - ax
    uy = by - ay
    L2 = ux * ux + uy * uy
    t = 0.0
    if L2 > 0.0:
        t = ((cx - ax) * ux + (cy - ay) * uy) / L2
        if t < 0.0:
            t = 0.0
        elif t > 1.0:
            t = 1.0
    dx = ax + t * ux - cx
    dy = ay + t * uy - cy
    return dx * dx + dy * dy


@numba.njit(cache=True, nogil=True)
def seg_clear(ax: float, ay: float, bx: float, by: float, cx: np.ndarray, cy: np.ndarray,
              rr: np.ndarray) -> bool:
    """True when the segment keeps a distance ``>= rr[k]`` from every centre ``k``."""
    lox = min(ax, bx)
    hix = max(ax, bx)
    loy = min(ay, by)
    hiy = max(ay, by)
    for k in range(cx.shape[0]):
        r = rr[k]
        # bounding-box reject: the disc cannot reach the segment
        if cx[k] + r < lox or cx[k] - r > hix or cy[k] + r < loy or cy[k] - r > hiy:
            continue
        if seg_dist2(ax, ay, bx, by, cx[k], cy[k]) < r * r:
            return False
    return True


@numba.njit(cache=True, nogil=True)
def free_nodes(xs: np.ndarray, ys: np.ndarray, cx: np.ndarray, cy: np.ndarray, rr: np.ndarray) -> np.ndarray:
    """``free[j, i]``: lattice node ``(xs[i], ys[j])`` is at distance ``>= rr`` from every centre."""
    free = np.ones((ys.shape[0], xs.shape[0]), dtype=np.bool_)
    for j in range(ys.shape[0]):
        for i in range(xs.shape[0]):
            for k in range(cx.shape[0]):
                dx = xs[i] - cx[k]
                dy = ys[j] - cy[k]
                if dx * dx + dy * dy < rr[k] * rr[k]:
                    free[j, i] = False
                    break
    return free


@numba.njit(cache=True, nogil=True)
def _square_in_disc(x0: float, y0: float, x1: float, y1: float, cx: float, cy: float, r2: float) -> bool:
    """The square ``[x0, x1] x [y0, y1]`` lies wholly inside the open disc (all corners inside; convex)."""
    for px in (x0, x1):
        for py in (y0, y1):
            if (px - cx) ** 2 + (py - cy) ** 2 >= r2:
                return False
    return True


@numba.njit(cache=True, nogil=True)
def blocked_cells(xs: np.ndarray, ys: np.ndarray, cx: np.ndarray, cy: np.ndarray, rr: np.ndarray,
                  sub: int = 8) -> np.ndarray:
    """``blocked[j, i]``: the lattice cell ``[xs[i], xs[i+1]] x [ys[j], ys[j+1]]`` is covered by the open
    discs -- wholly inside one disc, or, cut into ``sub x sub`` sub-squares, each sub-square wholly
    inside one of the discs meeting the cell. Conservative: a cell called blocked has no free point."""
    nx = xs.shape[0] - 1
    ny = ys.shape[0] - 1
    out = np.zeros((ny, nx), dtype=np.bool_)
    near = np.empty(cx.shape[0], dtype=np.int64)
    for j in range(ny):
        for i in range(nx):
            x0, x1, y0, y1 = xs[i], xs[i + 1], ys[j], ys[j + 1]
            m = 0
            for k in range(cx.shape[0]):
                r2 = rr[k] * rr[k]
                if _square_in_disc(x0, y0, x1, y1, cx[k], cy[k], r2):
                    out[j, i] = True
                    break
                qx = min(max(cx[k], x0), x1)  # nearest point of the cell to the centre
                qy = min(max(cy[k], y0), y1)
                if (qx - cx[k]) ** 2 + (qy - cy[k]) ** 2 < r2:
                    near[m] = k
                    m += 1
            if out[j, i] or m < 2:
                continue
            covered = True
            hx = (x1 - x0) / sub
            hy = (y1 - y0) / sub
            for a in range(sub):
                for b in range(sub):
                    sx0 = x0 + a * hx
                    sy0 = y0 + b * hy
                    hit = False
                    for q in range(m):
                        k = near[q]
                        if _square_in_disc(sx0, sy0, sx0 + hx, sy0 + hy, cx[k], cy[k], rr[k] * rr[k]):
                            hit = True
                            break
                    if not hit:
                        covered = False
                        break
                if not covered:
                    break
            out[j, i] = covered
    return out


@numba.njit(cache=True, nogil=True)
def grid_dijkstra(xs: np.ndarray, ys: np.ndarray, free: np.ndarray, src: np.ndarray, src_d: np.ndarray,
                  cx: np.ndarray, cy: np.ndarray, rr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shortest paths on the 16-connected lattice of free nodes (Euclidean edge lengths, every edge
    checked exactly with :func:`seg_clear`) from the source nodes ``src`` (flat indices) at initial
    distances ``src_d``. Returns ``(dist, parent)`` over flat node indices (``-1``: a source)."""
    ny, nx = free.shape
    n = nx * ny
    dist = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    done = np.zeros(n, dtype=np.bool_)
    di = np.array([1, 1, 0, -1, -1, -1, 0, 1, 2, 1, -1, -2, -2, -1, 1, 2])
    dj = np.array([0, 1, 1, 1, 0, -1, -1, -1, 1, 2, 2, 1, -1, -2, -2, -1])
    heap = [(0.0, np.int64(0))]
    heap.pop()
    for s in range(src.shape[0]):
        if src_d[s] < dist[src[s]]:
            dist[src[s]] = src_d[s]
            heapq.heappush(heap, (src_d[s], np.int64(src[s])))
    while len(heap) > 0:
        d, u = heapq.heappop(heap)
        if done[u]:
            continue
        done[u] = True
        uj = u // nx
        ui = u - uj * nx
        for e in range(16):
            vi = ui + di[e]
            vj = uj + dj[e]
            if vi < 0 or vi >= nx or vj < 0 or vj >= ny or not free[vj, vi]:
                continue
            v = vj * nx + vi
            if done[v]:
                continue
            ex = xs[vi] - xs[ui]
            ey = ys[vj] - ys[uj]
            nd = d + math.sqrt(ex * ex + ey * ey)
            if nd < dist[v] and seg_clear(xs[ui], ys[uj], xs[vi], ys[vj], cx, cy, rr):
                dist[v] = nd
                parent[v] = u
                heapq.heappush(heap, (nd, np.int64(v)))
    return dist, parent


@numba.njit(cache=True, nogil=True)
def _phi_ok(dx: float, dy: float, phi_lo: float, phi_hi: float) -> bool:
    """The compass angle ``atan2(dx, dy)`` of a step lies in ``[phi_lo, phi_hi]`` (mod 2 pi)."""
    if phi_hi - phi_lo >= 2.0 * math.pi:
        return True
    a = math.atan2(dx, dy)
    k = math.floor((phi_lo - a) / (2.0 * math.pi))
    a += (k + 1) * 2.0 * math.pi  # smallest angle >= phi_lo congruent to a
    if a - 2.0 * math.pi >= phi_lo - 1e-12:
        a -= 2.0 * math.pi
    return a <= phi_hi + 1e-12


@numba.njit(cache=True, nogil=True)
def layered_search(xs: np.ndarray, ys: np.ndarray, free: np.ndarray, sx: float, sy: float, gx: float, gy: float,
                   n_steps: int, r_max: float, phi_lo: float, phi_hi: float,
                   cx: np.ndarray, cy: np.ndarray, rr: np.ndarray,
                   hz: np.ndarray, hs: float, hg: float):
    """Shortest route of exactly ``n_steps`` decision steps on the lattice, then a free segment to the goal.

    Lengths are ``sqrt(dx^2 + dy^2 + dh^2)`` with ``dh`` the difference of ``hz`` (per lattice node,
    shape of ``free``; ``hs`` at the start, ``hg`` at the goal) between a step's end points: all zeros
    give the planar length (the oracle), terrain heights give the length of a path flying at a constant
    height above the terrain at its waypoints (the terrain-aware seed).

    A step from ``p`` goes to a *virtual* lattice point ``q = p + (di hx, dj hy)`` (which may lie outside
    the map) with ``|q - p| <= r_max`` and compass angle ``atan2(dx, dy)`` in ``[phi_lo, phi_hi]``;
    the waypoint is ``q`` clipped to the map (the decoding's clipping), which is again a lattice node
    because the lattice spans the map box. A step of length 0 ("stay") is always allowed. Every segment
    is checked exactly. Returns ``(best_node, total_length, par_node, par_vi, par_vj)`` with per-layer
    parents (``par_node[k, v]``: the node of layer ``k - 1``, ``-1`` the start, ``-2`` a stay;
    ``par_vi/par_vj``: the virtual lattice indices of the step's unclipped target); ``best_node = -1``
    when no route exists on the lattice.
    """
    ny, nx = free.shape
    n = nx * ny
    hx = xs[1] - xs[0]
    hy = ys[1] - ys[0]
    x0 = xs[0]
    y0 = ys[0]
    # the step offsets allowed between lattice nodes
    m = int(r_max / min(hx, hy)) + 1
    offs = []
    for dj in range(-m, m + 1):
        for di in range(-m, m + 1):
            if di == 0 and dj == 0:
                continue
            ex = di * hx
            ey = dj * hy
            if ex * ex + ey * ey <= r_max * r_max and _phi_ok(ex, ey, phi_lo, phi_hi):
                offs.append((di, dj))
    cost = np.full((n_steps + 1, n), np.inf)
    par_node = np.full((n_steps + 1, n), -3, dtype=np.int64)
    par_vi = np.zeros((n_steps + 1, n), dtype=np.int64)
    par_vj = np.zeros((n_steps + 1, n), dtype=np.int64)
    # layer 1: from the start (not a lattice point) to virtual lattice points
    i_lo = int(math.floor((sx - r_max - x0) / hx)) - 1
    i_hi = int(math.ceil((sx + r_max - x0) / hx)) + 1
    j_lo = int(math.floor((sy - r_max - y0) / hy)) - 1
    j_hi = int(math.ceil((sy + r_max - y0) / hy)) + 1
    for vj in range(j_lo, j_hi + 1):
        for vi in range(i_lo, i_hi + 1):
            qx = x0 + vi * hx
            qy = y0 + vj * hy
            ex = qx - sx
            ey = qy - sy
            if ex * ex + ey * ey > r_max * r_max or not _phi_ok(ex, ey, phi_lo, phi_hi):
                continue
            ci = min(max(vi, 0), nx - 1)
            cj = min(max(vj, 0), ny - 1)
            if not free[cj, ci]:
                continue
            ax = xs[ci]
            ay = ys[cj]
            c = math.sqrt((ax - sx) ** 2 + (ay - sy) ** 2 + (hz[cj, ci] - hs) ** 2)
            v = cj * nx + ci
            if c < cost[1, v] and seg_clear(sx, sy, ax, ay, cx, cy, rr):
                cost[1, v] = c
                par_node[1, v] = _FROM_START
                par_vi[1, v] = vi
                par_vj[1, v] = vj
    start_ok = seg_clear(sx, sy, sx, sy, cx, cy, rr)
    # lazily filled edge table: 0 unknown, 1 free, 2 blocked
    edge = np.zeros((n, len(offs)), dtype=np.uint8)
    for k in range(1, n_steps):
        for u in range(n):
            cu = cost[k, u]
            if cu == np.inf:
                continue
            if cu < cost[k + 1, u]:  # stay
                cost[k + 1, u] = cu
                par_node[k + 1, u] = _STAY
            uj = u // nx
            ui = u - uj * nx
            for e in range(len(offs)):
                vi = ui + offs[e][0]
                vj = uj + offs[e][1]
                ci = min(max(vi, 0), nx - 1)
                cj = min(max(vj, 0), ny - 1)
                if not free[cj, ci]:
                    continue
                v = cj * nx + ci
                if v == u:
                    continue
                c = cu + math.sqrt((xs[ci] - xs[ui]) ** 2 + (ys[cj] - ys[uj]) ** 2 + (hz[cj, ci] - hz[uj, ui]) ** 2)
                if c >= cost[k + 1, v]:
                    continue
                if edge[u, e] == 0:
                    edge[u, e] = 1 if seg_clear(xs[ui], ys[uj], xs[ci], ys[cj], cx, cy, rr) else 2
                if edge[u, e] == 1:
                    cost[k + 1, v] = c
                    par_node[k + 1, v] = u
                    par_vi[k + 1, v] = vi
                    par_vj[k + 1, v] = vj
    best = -1
    best_c = np.inf
    for u in range(n):
        cu = cost[n_steps, u]
        if cu == np.inf:
            continue
        uj = u // nx
        ui = u - uj * nx
        c = cu + math.sqrt((gx - xs[ui]) ** 2 + (gy - ys[uj]) ** 2 + (hg - hz[uj, ui]) ** 2)
        if c < best_c and seg_clear(xs[ui], ys[uj], gx, gy, cx, cy, rr):
            best = u
            best_c = c
    # all n steps "stay" at the start, then straight to the goal
    if start_ok:
        c = math.sqrt((gx - sx) ** 2 + (gy - sy) ** 2 + (hg - hs) ** 2)
        if c < best_c and seg_clear(sx, sy, gx, gy, cx, cy, rr):
            best = -1 - 1  # marker: stay at start
            best_c = c
    return best, best_c, par_node, par_vi, par_vj
