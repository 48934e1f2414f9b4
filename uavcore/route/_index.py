"""Numba kernels of the route oracle over a uniform bucket grid of the threat discs.

The same tests as the reference kernels of :mod:`uavcore.route._geom` (the same floating-point
expressions per (segment, disc) or (node, disc) pair, so the same answers bit for bit), but each
test only visits the discs stored in the buckets the segment, node or cell touches:

* **The index.** The plane is cut into ``nbx x nby`` square buckets of side ``cell`` starting at
  ``(x0, y0)`` (bucket indices clamped to the grid, so points off the grid fall into its border
  buckets). Disc ``k`` is stored in every bucket its bounding box (radius ``rr[k] + pad``) overlaps,
  in CSR form: ``items[start[b]:start[b + 1]]`` are the discs of bucket ``b = iy * nbx + ix``, in
  increasing order. A disc that meets a segment meets it at a point of a bucket the segment passes
  through, and is stored there; the bucket function is monotone and both sides pad by ``pad`` (far
  above the rounding of the coordinates), so every disc the reference test would find is a candidate.
* **Bounded work per call.** The long loops (Dijkstra's pops, the layered programme's layers and
  nodes, the cover test's rows, the rasterisation's discs) run in kernels that stop after about
  ``budget`` units of work (a unit: one candidate disc tested, or one relaxation), keep their state in
  arrays and return to Python, which checks the deadline and the stop flag and calls them again. The
  order of the work is the reference kernels' order, so chunking changes nothing in the answers.

``gp`` packs the grid: ``[x0, y0, 1 / cell, nbx, nby, pad, cell]``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from uavcore.route._geom import _FROM_START, _STAY, _phi_ok, _square_in_disc, seg_dist2

GP_X0, GP_Y0, GP_INV, GP_NBX, GP_NBY, GP_PAD, GP_CELL = range(7)
GP_LEN = 7


@numba.njit(cache=True, nogil=True)
def _bucket(v: float, n: int) -> int:
    """Bucket index of the scaled coordinate ``v = (x - x0) / cell``, clamped to ``[0, n - 1]``
    (monotone in ``v``)."""
    if v < 0.0:
        return 0
    if v >= n:
        return n - 1
    return int(v)


@numba.njit(cache=True, nogil=True)
def build_index(cx: np.ndarray, cy: np.ndarray, rr: np.ndarray, gp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(start, items)``: the discs of every bucket (CSR, discs in increasing order)."""
    x0, y0, inv, pad = gp[GP_X0], gp[GP_Y0], gp[GP_INV], gp[GP_PAD]
    nbx = int(gp[GP_NBX])
    nby = int(gp[GP_NBY])
    start = np.zeros(nbx * nby + 1, dtype=np.int64)
    for k in range(cx.shape[0]):
        r = rr[k]
        i0 = _bucket((cx[k] - r - pad - x0) * inv, nbx)
        i1 = _bucket((cx[k] + r + pad - x0) * inv, nbx)
        j0 = _bucket((cy[k] - r - pad - y0) * inv, nby)
        j1 = _bucket((cy[k] + r + pad - y0) * inv, nby)
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                start[j * nbx + i + 1] += 1
    for b in range(nbx * nby):
        start[b + 1] += start[b]
    items = np.empty(start[nbx * nby], dtype=np.int64)
    fill = start[:-1].copy()
    for k in range(cx.shape[0]):
        r = rr[k]
        i0 = _bucket((cx[k] - r - pad - x0) * inv, nbx)
        i1 = _bucket((cx[k] + r + pad - x0) * inv, nbx)
        j0 = _bucket((cy[k] - r - pad - y0) * inv, nby)
        j1 = _bucket((cy[k] + r + pad - y0) * inv, nby)
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                b = j * nbx + i
                items[fill[b]] = k
                fill[b] += 1
    return start, items


@numba.njit(cache=True, nogil=True)
def seg_clear_ix(ax: float, ay: float, bx: float, by: float, cx: np.ndarray, cy: np.ndarray, rr: np.ndarray,
                 bstart: np.ndarray, bitems: np.ndarray, gp: np.ndarray, wk: np.ndarray) -> bool:
    """:func:`uavcore.route._geom.seg_clear` over the discs of the buckets the segment passes through
    (each bucket column: the buckets of the segment's y-range over the column's x-range, padded).
    Adds the discs tested to ``wk[0]``."""
    x0, y0, inv, pad, cell = gp[GP_X0], gp[GP_Y0], gp[GP_INV], gp[GP_PAD], gp[GP_CELL]
    nbx = int(gp[GP_NBX])
    nby = int(gp[GP_NBY])
    lox = min(ax, bx)
    hix = max(ax, bx)
    loy = min(ay, by)
    hiy = max(ay, by)
    ux = bx - ax
    uy = by - ay
    c0 = _bucket((lox - pad - x0) * inv, nbx)
    c1 = _bucket((hix + pad - x0) * inv, nbx)
    steep = abs(ux) <= pad or c0 == c1
    slope = 0.0 if steep else uy / ux
    n = 0
    for c in range(c0, c1 + 1):
        if steep:
            ylo = loy
            yhi = hiy
        else:
            xa = lox if c == c0 else max(x0 + c * cell, lox)
            xb = hix if c == c1 else min(x0 + (c + 1) * cell, hix)
            ya = ay + (xa - pad - ax) * slope
            yb = ay + (xb + pad - ax) * slope
            ylo = max(min(ya, yb), loy)
            yhi = min(max(ya, yb), hiy)
        r0 = _bucket((ylo - pad - y0) * inv, nby)
        r1 = _bucket((yhi + pad - y0) * inv, nby)
        for q in range(r0, r1 + 1):
            b = q * nbx + c
            for p in range(bstart[b], bstart[b + 1]):
                k = bitems[p]
                n += 1
                r = rr[k]
                if cx[k] + r < lox or cx[k] - r > hix or cy[k] + r < loy or cy[k] - r > hiy:
                    continue
                if seg_dist2(ax, ay, bx, by, cx[k], cy[k]) < r * r:
                    wk[0] += n + 1
                    return False
    wk[0] += n + 1
    return True


@numba.njit(cache=True, nogil=True)
def _node_range(lo: float, hi: float, x0: float, h: float, n: int) -> tuple[int, int]:
    """Lattice indices ``i`` (spacing ``h`` from ``x0``, ``n`` nodes) whose coordinate may lie in
    ``[lo, hi]``, one node of margin each side (clamped; empty when ``i0 > i1``)."""
    a = math.floor((lo - x0) / h) - 1.0
    b = math.ceil((hi - x0) / h) + 1.0
    i0 = 0 if a < 0.0 else (n if a > n else int(a))
    i1 = -1 if b < 0.0 else (n - 1 if b > n - 1 else int(b))
    return i0, i1


@numba.njit(cache=True, nogil=True)
def free_nodes_chunk(xs: np.ndarray, ys: np.ndarray, cx: np.ndarray, cy: np.ndarray, rr: np.ndarray,
                     free: np.ndarray, k0: int, budget: int) -> int:
    """:func:`uavcore.route._geom.free_nodes` by rasterising the discs ``k0, k0 + 1, ...`` into ``free``
    (the nodes of each disc's bounding box, the reference's test per node) until about ``budget``
    nodes are tested. Returns the next disc to do (``len(cx)``: finished)."""
    hx = xs[1] - xs[0]
    hy = ys[1] - ys[0]
    nx = xs.shape[0]
    ny = ys.shape[0]
    done = 0
    k = k0
    while k < cx.shape[0] and done < budget:
        r = rr[k]
        i0, i1 = _node_range(cx[k] - r, cx[k] + r, xs[0], hx, nx)
        j0, j1 = _node_range(cy[k] - r, cy[k] + r, ys[0], hy, ny)
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                dx = xs[i] - cx[k]
                dy = ys[j] - cy[k]
                if dx * dx + dy * dy < r * r:
                    free[j, i] = False
        done += (j1 - j0 + 2) * (i1 - i0 + 2)
        k += 1
    return k


@numba.njit(cache=True, nogil=True)
def blocked_cells_chunk(xs: np.ndarray, ys: np.ndarray, cx: np.ndarray, cy: np.ndarray, rr: np.ndarray,
                        bstart: np.ndarray, bitems: np.ndarray, gp: np.ndarray, out: np.ndarray,
                        near: np.ndarray, stamp: np.ndarray, j0: int, budget: int, sub: int = 8) -> int:
    """:func:`uavcore.route._geom.blocked_cells` for the cell rows ``j0, j0 + 1, ...`` into ``out``, each
    cell testing the discs of the buckets it overlaps (each disc once: ``stamp``), until about
    ``budget`` units are done. Returns the next row to do (``len(ys) - 1``: finished)."""
    x0g, y0g, inv, pad = gp[GP_X0], gp[GP_Y0], gp[GP_INV], gp[GP_PAD]
    nbx = int(gp[GP_NBX])
    nby = int(gp[GP_NBY])
    nx = xs.shape[0] - 1
    ny = ys.shape[0] - 1
    done = 0
    j = j0
    while j < ny and done < budget:
        for i in range(nx):
            x0, x1, y0, y1 = xs[i], xs[i + 1], ys[j], ys[j + 1]
            tag = j * nx + i + 1
            m = 0
            hit = False
            b0 = _bucket((x0 - pad - x0g) * inv, nbx)
            b1 = _bucket((x1 + pad - x0g) * inv, nbx)
            r0 = _bucket((y0 - pad - y0g) * inv, nby)
            r1 = _bucket((y1 + pad - y0g) * inv, nby)
            for q in range(r0, r1 + 1):
                for c in range(b0, b1 + 1):
                    b = q * nbx + c
                    for p in range(bstart[b], bstart[b + 1]):
                        k = bitems[p]
                        done += 1
                        if stamp[k] == tag:
                            continue
                        stamp[k] = tag
                        r2 = rr[k] * rr[k]
                        if _square_in_disc(x0, y0, x1, y1, cx[k], cy[k], r2):
                            hit = True
                            break
                        qx = min(max(cx[k], x0), x1)
                        qy = min(max(cy[k], y0), y1)
                        if (qx - cx[k]) ** 2 + (qy - cy[k]) ** 2 < r2:
                            near[m] = k
                            m += 1
                    if hit:
                        break
                if hit:
                    break
            if hit:
                out[j, i] = True
                continue
            if m < 2:
                continue
            covered = True
            hx = (x1 - x0) / sub
            hy = (y1 - y0) / sub
            for a in range(sub):
                for bb in range(sub):
                    sx0 = x0 + a * hx
                    sy0 = y0 + bb * hy
                    ok = False
                    for t in range(m):
                        k = near[t]
                        done += 1
                        if _square_in_disc(sx0, sy0, sx0 + hx, sy0 + hy, cx[k], cy[k], rr[k] * rr[k]):
                            ok = True
                            break
                    if not ok:
                        covered = False
                        break
                if not covered:
                    break
            out[j, i] = covered
        done += nx
        j += 1
    return j


# ------------------------------------------------------------------------------ Dijkstra
@numba.njit(cache=True, nogil=True)
def _before(dist: np.ndarray, u: int, v: int) -> bool:
    """Heap order: ``(dist[u], u) < (dist[v], v)`` (the reference's ``heapq`` tuples)."""
    return dist[u] < dist[v] or (dist[u] == dist[v] and u < v)


@numba.njit(cache=True, nogil=True)
def _sift_up(heap: np.ndarray, pos: np.ndarray, dist: np.ndarray, i: int) -> None:
    u = heap[i]
    while i > 0:
        p = (i - 1) >> 1
        w = heap[p]
        if not _before(dist, u, w):
            break
        heap[i] = w
        pos[w] = i
        i = p
    heap[i] = u
    pos[u] = i


@numba.njit(cache=True, nogil=True)
def _sift_down(heap: np.ndarray, pos: np.ndarray, dist: np.ndarray, size: int, i: int) -> None:
    u = heap[i]
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        if c + 1 < size and _before(dist, heap[c + 1], heap[c]):
            c += 1
        w = heap[c]
        if not _before(dist, w, u):
            break
        heap[i] = w
        pos[w] = i
        i = c
    heap[i] = u
    pos[u] = i


@numba.njit(cache=True, nogil=True)
def _heap_set(heap: np.ndarray, pos: np.ndarray, dist: np.ndarray, hs: np.ndarray, v: int, d: float) -> None:
    """``dist[v] = d`` (a decrease) and ``v`` in the heap at its new key."""
    dist[v] = d
    if pos[v] < 0:
        i = hs[0]
        hs[0] += 1
        heap[i] = v
        pos[v] = i
    _sift_up(heap, pos, dist, pos[v])


def dijkstra_state(n: int, src: np.ndarray, src_d: np.ndarray) -> tuple[np.ndarray, ...]:
    """Fresh state ``(dist, parent, done, heap, pos, hsize)`` of :func:`dijkstra_chunk` with the sources."""
    dist = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    done = np.zeros(n, dtype=np.bool_)
    heap = np.empty(n, dtype=np.int64)
    pos = np.full(n, -1, dtype=np.int64)
    hs = np.zeros(1, dtype=np.int64)
    _dijkstra_sources(dist, heap, pos, hs, np.asarray(src, dtype=np.int64), np.asarray(src_d, dtype=np.float64))
    return dist, parent, done, heap, pos, hs


@numba.njit(cache=True, nogil=True)
def _dijkstra_sources(dist, heap, pos, hs, src, src_d) -> None:  # noqa: ANN001
    for s in range(src.shape[0]):
        if src_d[s] < dist[src[s]]:
            _heap_set(heap, pos, dist, hs, src[s], src_d[s])


@numba.njit(cache=True, nogil=True)
def dijkstra_chunk(xs: np.ndarray, ys: np.ndarray, free: np.ndarray, dist: np.ndarray, parent: np.ndarray,
                   done: np.ndarray, heap: np.ndarray, pos: np.ndarray, hs: np.ndarray,
                   cx: np.ndarray, cy: np.ndarray, rr: np.ndarray, bstart: np.ndarray, bitems: np.ndarray,
                   gp: np.ndarray, budget: int) -> bool:
    """:func:`uavcore.route._geom.grid_dijkstra` (16-connected lattice, every edge checked exactly),
    resumable: pops in the reference's order (by ``(distance, node)``, one heap entry per node with
    decrease-key) until the heap is empty (returns ``True``) or about ``budget`` units are done."""
    ny, nx = free.shape
    di = np.array([1, 1, 0, -1, -1, -1, 0, 1, 2, 1, -1, -2, -2, -1, 1, 2])
    dj = np.array([0, 1, 1, 1, 0, -1, -1, -1, 1, 2, 2, 1, -1, -2, -2, -1])
    wk = np.zeros(1, dtype=np.int64)
    while hs[0] > 0:
        if wk[0] >= budget:
            return False
        u = heap[0]
        d = dist[u]
        hs[0] -= 1
        pos[u] = -1
        if hs[0] > 0:
            heap[0] = heap[hs[0]]
            pos[heap[0]] = 0
            _sift_down(heap, pos, dist, hs[0], 0)
        done[u] = True
        uj = u // nx
        ui = u - uj * nx
        wk[0] += 16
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
            if nd < dist[v] and seg_clear_ix(xs[ui], ys[uj], xs[vi], ys[vj], cx, cy, rr, bstart, bitems, gp, wk):
                parent[v] = u
                _heap_set(heap, pos, dist, hs, v, nd)
    return True


@numba.njit(cache=True, nogil=True)
def shortcut_chunk(px: np.ndarray, py: np.ndarray, cx: np.ndarray, cy: np.ndarray, rr: np.ndarray,
                   bstart: np.ndarray, bitems: np.ndarray, gp: np.ndarray, keep: np.ndarray, st: np.ndarray,
                   budget: int) -> bool:
    """The greedy line-of-sight shortening of :func:`uavcore.route.oracle.shortcut`, resumable: from
    point ``st[0]`` (with ``st[1]`` points kept in ``keep``), the farthest visible point ``j`` (from the
    end down) is kept next. Returns ``True`` when the last point is kept."""
    m = px.shape[0]
    wk = np.zeros(1, dtype=np.int64)
    i = st[0]
    while i < m - 1:
        if wk[0] >= budget:
            st[0] = i
            return False
        j = m - 1
        while j > i + 1 and not seg_clear_ix(px[i], py[i], px[j], py[j], cx, cy, rr, bstart, bitems, gp, wk):
            j -= 1
        keep[st[1]] = j
        st[1] += 1
        i = j
    st[0] = i
    return True


# ------------------------------------------------------------------------------ layered search
@numba.njit(cache=True, nogil=True)
def layered_offsets(hx: float, hy: float, r_max: float, phi_lo: float, phi_hi: float) -> np.ndarray:
    """The step offsets ``(di, dj)`` of :func:`uavcore.route._geom.layered_search`, in its order."""
    m = int(r_max / min(hx, hy)) + 1
    buf = np.empty(((2 * m + 1) ** 2, 2), dtype=np.int64)
    n = 0
    for dj in range(-m, m + 1):
        for di in range(-m, m + 1):
            if di == 0 and dj == 0:
                continue
            ex = di * hx
            ey = dj * hy
            if ex * ex + ey * ey <= r_max * r_max and _phi_ok(ex, ey, phi_lo, phi_hi):
                buf[n, 0] = di
                buf[n, 1] = dj
                n += 1
    return buf[:n].copy()


@numba.njit(cache=True, nogil=True)
def layered_first(xs: np.ndarray, ys: np.ndarray, free: np.ndarray, sx: float, sy: float, r_max: float,
                  phi_lo: float, phi_hi: float, cx: np.ndarray, cy: np.ndarray, rr: np.ndarray,
                  bstart: np.ndarray, bitems: np.ndarray, gp: np.ndarray, hz: np.ndarray, hs: float,
                  cost: np.ndarray, par_node: np.ndarray, par_vi: np.ndarray, par_vj: np.ndarray) -> bool:
    """Layer 1 of the layered search (from the start to virtual lattice points) into ``cost[1]`` etc.;
    returns ``start_ok`` (the start itself is free)."""
    ny, nx = free.shape
    hx = xs[1] - xs[0]
    hy = ys[1] - ys[0]
    x0 = xs[0]
    y0 = ys[0]
    wk = np.zeros(1, dtype=np.int64)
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
            if c < cost[1, v] and seg_clear_ix(sx, sy, ax, ay, cx, cy, rr, bstart, bitems, gp, wk):
                cost[1, v] = c
                par_node[1, v] = _FROM_START
                par_vi[1, v] = vi
                par_vj[1, v] = vj
    return seg_clear_ix(sx, sy, sx, sy, cx, cy, rr, bstart, bitems, gp, wk)


@numba.njit(cache=True, nogil=True)
def layered_chunk(xs: np.ndarray, ys: np.ndarray, free: np.ndarray, n_steps: int, offs: np.ndarray,
                  cx: np.ndarray, cy: np.ndarray, rr: np.ndarray, bstart: np.ndarray, bitems: np.ndarray,
                  gp: np.ndarray, hz: np.ndarray, cost: np.ndarray, par_node: np.ndarray, par_vi: np.ndarray,
                  par_vj: np.ndarray, edge: np.ndarray, st: np.ndarray, budget: int) -> bool:
    """The dynamic programme over layers ``2 .. n_steps`` of the layered search, resumable at node
    ``st[1]`` of layer ``st[0]`` (start with ``st = [1, 0]``). Returns ``True`` when every layer is done."""
    ny, nx = free.shape
    n = nx * ny
    wk = np.zeros(1, dtype=np.int64)
    k = st[0]
    u = st[1]
    while k < n_steps:
        while u < n:
            if wk[0] >= budget:
                st[0] = k
                st[1] = u
                return False
            cu = cost[k, u]
            if cu == np.inf:
                u += 1
                continue
            wk[0] += offs.shape[0]
            if cu < cost[k + 1, u]:  # stay
                cost[k + 1, u] = cu
                par_node[k + 1, u] = _STAY
            uj = u // nx
            ui = u - uj * nx
            for e in range(offs.shape[0]):
                vi = ui + offs[e, 0]
                vj = uj + offs[e, 1]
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
                    edge[u, e] = 1 if seg_clear_ix(xs[ui], ys[uj], xs[ci], ys[cj], cx, cy, rr, bstart, bitems,
                                                   gp, wk) else 2
                if edge[u, e] == 1:
                    cost[k + 1, v] = c
                    par_node[k + 1, v] = u
                    par_vi[k + 1, v] = vi
                    par_vj[k + 1, v] = vj
            u += 1
        k += 1
        u = 0
    st[0] = k
    st[1] = 0
    return True


@numba.njit(cache=True, nogil=True)
def layered_last(xs: np.ndarray, ys: np.ndarray, free: np.ndarray, n_steps: int, sx: float, sy: float,
                 gx: float, gy: float, start_ok: bool, cx: np.ndarray, cy: np.ndarray, rr: np.ndarray,
                 bstart: np.ndarray, bitems: np.ndarray, gp: np.ndarray, hz: np.ndarray, hs: float, hg: float,
                 cost: np.ndarray, st: np.ndarray, best: np.ndarray, best_c: np.ndarray, budget: int) -> bool:
    """The last segments (layer ``n_steps`` to the goal) of the layered search: the best node so far in
    ``best[0]`` / ``best_c[0]`` (start with ``-1`` / ``inf`` and ``st = [0]``), resumable at node ``st[0]``;
    then, with ``start_ok``, the route that stays at the start and flies straight to the goal
    (``best[0] = -2``). Returns ``True`` when done."""
    ny, nx = free.shape
    n = nx * ny
    wk = np.zeros(1, dtype=np.int64)
    u = st[0]
    while u < n:
        if wk[0] >= budget:
            st[0] = u
            return False
        cu = cost[n_steps, u]
        if cu == np.inf:
            u += 1
            continue
        wk[0] += 1
        uj = u // nx
        ui = u - uj * nx
        c = cu + math.sqrt((gx - xs[ui]) ** 2 + (gy - ys[uj]) ** 2 + (hg - hz[uj, ui]) ** 2)
        if c < best_c[0] and seg_clear_ix(xs[ui], ys[uj], gx, gy, cx, cy, rr, bstart, bitems, gp, wk):
            best[0] = u
            best_c[0] = c
        u += 1
    st[0] = u
    if start_ok:
        c = math.sqrt((gx - sx) ** 2 + (gy - sy) ** 2 + (hg - hs) ** 2)
        if c < best_c[0] and seg_clear_ix(sx, sy, gx, gy, cx, cy, rr, bstart, bitems, gp, wk):
            best[0] = -1 - 1  # marker: stay at start
            best_c[0] = c
    return True
