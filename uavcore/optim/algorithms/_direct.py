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

import mmap

import numba as nb
import numpy as np

__all__ = ["INITIAL_ROWS", "MAP_FROM", "RESERVE_BYTES", "birmin_bisect_points", "birmin_record", "empty_rows",
           "group_argmin", "grow", "initial_rows", "rows_like", "sq_dist_rows"]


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


INITIAL_ROWS = 1 << 16
"""Rows the DIRECT-type methods allocate at least when their partition may grow beyond the
reservation (or the reservation is refused)."""

RESERVE_BYTES = 2 << 30
"""Address space (bytes, per array of ``d`` float64 columns) the DIRECT-type methods reserve for
their partition up front. ``np.empty`` only maps it: pages are touched as the partition fills
them, so a run uses the memory of its final partition, but never copies it while it grows (with
doubling from a small start the copies and the fresh pages of the intermediate arrays were a
fifth of a DV 10, 150 000-evaluation I-DTC-GL run)."""


def initial_rows(cap_max: int, d: int) -> int:
    """Rows to allocate first for a partition of ``cap_max`` rows of ``d`` coordinates (plus 1 024
    for the last iteration, whose divisions may overshoot a budget the evaluator truncates): all
    of them when they fit in :data:`RESERVE_BYTES`, else as many as fit (then :func:`grow`
    doubles), and at least :data:`INITIAL_ROWS`."""
    return int(min(cap_max + 1024, max(INITIAL_ROWS, RESERVE_BYTES // (8 * max(int(d), 1)))))


MAP_FROM = 32 << 20
"""Arrays of this many bytes or more are fresh anonymous memory maps (see :func:`_new`)."""


def _new(shape: tuple[int, ...], dtype: type) -> np.ndarray:
    """An uninitialised array for a partition. Large ones (:data:`MAP_FROM` bytes and up) are
    anonymous memory maps with ordinary pages: NumPy asks the kernel for huge pages
    (``MADV_HUGEPAGE``) on every large array, and where the kernel then compacts memory to find
    them (``defrag`` = ``madvise``, as on the development machine) each first touch of 2 MiB
    can stall. Measured there, one run each with NumPy's arrays / maps: BIRMIN DV 10 with 3 M
    evaluations 9.4-10.3 / 7.8-8.4 s, I-DTC-GL DV 20 with 1.2 M 12.3-12.5 / 11.3-11.7 s (the maps
    for the first array only). Smaller arrays come from ``np.empty``: the allocator reuses them
    across runs, and at B = 1e3 they cause no page faults at all.

    Raises:
        MemoryError: the system refuses the memory.
    """
    dt = np.dtype(dtype)
    count = int(np.prod(shape, dtype=np.int64))
    nbytes = count * dt.itemsize
    if nbytes < MAP_FROM:
        return np.empty(shape, dtype=dt)
    try:
        buf = mmap.mmap(-1, nbytes)
    except OSError as exc:  # ENOMEM under strict overcommit
        raise MemoryError(f"cannot map {nbytes} bytes: {exc}") from None
    return np.frombuffer(buf, dtype=dt, count=count).reshape(shape)


def empty_rows(rows: int, shape: tuple[int, ...], dtype: type = np.float64) -> np.ndarray:
    """An uninitialised ``(rows, *shape)`` array (:func:`_new`), or :data:`INITIAL_ROWS` rows when
    the system refuses to map that much (strict overcommit): the partition then grows from there."""
    try:
        return _new((rows, *shape), dtype)
    except MemoryError:
        return _new((min(rows, INITIAL_ROWS), *shape), dtype)


def rows_like(rows: int, shape: tuple[int, ...] = (), dtype: type = np.float64) -> np.ndarray:
    """An uninitialised ``(rows, *shape)`` array (:func:`_new`): a partition's other arrays, with
    exactly the rows :func:`empty_rows` gave the first one."""
    return _new((rows, *shape), dtype)


def grow(a: np.ndarray, need: int, cap_max: int) -> np.ndarray:
    """Return ``a`` or a copy with at least ``need`` rows (doubling, at most ``cap_max``)."""
    if need <= a.shape[0]:
        return a
    new = min(max(need, 2 * a.shape[0]), max(cap_max, need))
    out = _new((new, *a.shape[1:]), a.dtype)
    out[: a.shape[0]] = a
    return out


@nb.njit(cache=True, nogil=True)
def trisect(C: np.ndarray, L: np.ndarray, G: np.ndarray, count: np.ndarray, sel: np.ndarray, n: int,
            least_divided: bool) -> None:  # pragma: no cover - numba
    """Trisect the rectangles ``sel`` along one longest side each (I-DTC-GL).

    The parent keeps its centre (the middle third); the two new centres
    ``c -+ 3^-(k+1) e_j`` go to rows ``n + 2q`` and ``n + 2q + 1``. The side ``j`` is the
    longest side (fewest trisections ``k``) divided least often in the run (``count``,
    first index on ties) when ``least_divided``, else the first longest side.
    """
    d = C.shape[1]
    for q in range(sel.size):
        r = sel[q]
        k = 255
        for t in range(d):
            if L[r, t] < k:
                k = L[r, t]
        j = -1
        for t in range(d):
            if L[r, t] == k:
                if j < 0:
                    j = t
                    if not least_divided:
                        break
                elif count[t] < count[j]:
                    j = t
        count[j] += 1
        L[r, j] = k + 1
        G[r] += 1
        delta = 3.0 ** (-(k + 1.0))
        for s in range(2):
            row = n + 2 * q + s
            for t in range(d):
                C[row, t] = C[r, t]
                L[row, t] = L[r, t]
            C[row, j] += delta if s == 1 else -delta
            G[row] = G[r]


@nb.njit(cache=True, nogil=True)
def bisect(P1: np.ndarray, P2: np.ndarray, F2: np.ndarray, G: np.ndarray, sel: np.ndarray, n: int,
           new_pts: np.ndarray) -> None:  # pragma: no cover - numba
    """Bisect the rectangles ``sel`` along their first longest side (BIRMIN).

    In the unit cube a rectangle bisected ``t`` times has its first longest side at
    ``t mod D``, of length ``2^-(t // D)``. The left child stays in row ``r``, keeps ``p1``
    and gets a new ``p2``; the right child goes to row ``n + q``, keeps ``p2`` (and its
    cost) and gets a new ``p1``. The new points are written to ``new_pts[2q]`` (right's
    ``p1``) and ``new_pts[2q + 1]`` (left's ``p2``).
    """
    d = P1.shape[1]
    for q in range(sel.size):
        r = sel[q]
        t = G[r]
        ls = t % d
        dl = 2.0 ** (-(t // d + 1.0))
        s = n + q
        for j in range(d):
            P1[s, j] = P1[r, j]
            P2[s, j] = P2[r, j]
        F2[s] = F2[r]
        if P1[r, ls] < P2[r, ls]:
            P1[s, ls] = P1[r, ls] + dl
            P2[r, ls] = P2[r, ls] - dl
        else:
            P1[s, ls] = P1[r, ls] - dl
            P2[r, ls] = P2[r, ls] + dl
        G[r] = t + 1
        G[s] = t + 1
        for j in range(d):
            new_pts[2 * q, j] = P1[s, j]
            new_pts[2 * q + 1, j] = P2[r, j]


@nb.njit(cache=True, nogil=True, inline="always")
def _np_minimum(a: float, b: float) -> float:  # pragma: no cover - numba
    """``np.minimum(a, b)`` for two floats (a NaN wins, the first one if both)."""
    if a != a:
        return a
    if b != b:
        return b
    return a if a <= b else b


@nb.njit(cache=True, nogil=True, inline="always")
def into_box(u: float, lo: float, span: float, hi: float) -> float:  # pragma: no cover - numba
    """``lo + u * span`` for a unit-cube coordinate ``u``, kept in ``[lo, hi]``: a centre deep
    in the partition next to a face (a side below the spacing of doubles there) rounds onto or
    past the face, and ``lo + 1 * span`` can round past ``hi``."""
    x = lo + u * span
    if x > hi:
        return hi
    if x < lo:
        return lo
    return x


@nb.njit(cache=True, nogil=True)
def birmin_bisect_points(P1: np.ndarray, P2: np.ndarray, F2: np.ndarray, G: np.ndarray, rows: np.ndarray, n: int,
                         lo: np.ndarray, span: np.ndarray, hi: np.ndarray) -> np.ndarray:  # pragma: no cover - numba
    """:func:`bisect` of ``rows`` and the new points in the problem's box, ``lo + new_pts * span``
    kept in ``[lo, hi]`` (:func:`into_box`; one row per new point, in :func:`bisect`'s order): one
    call per BIRMIN iteration."""
    d = P1.shape[1]
    X = np.empty((2 * rows.size, d))
    bisect(P1, P2, F2, G, rows, n, X)  # unit-cube points, mapped into the box in place
    for i in range(X.shape[0]):
        for j in range(d):
            X[i, j] = into_box(X[i, j], lo[j], span[j], hi[j])
    return X


@nb.njit(cache=True, nogil=True)
def birmin_record(F1: np.ndarray, F2: np.ndarray, FM: np.ndarray, G: np.ndarray, rows: np.ndarray, n: int,
                  fn: np.ndarray, ib: int) -> tuple[int, np.ndarray, int]:  # pragma: no cover - numba
    """Store the costs ``fn`` of :func:`birmin_bisect_points`' points and update the partition's
    best: the rectangles ``n .. n + m - 1`` (right children) get ``F1``, the divided ``rows``
    their new ``F2``, both ``FM = min(F1, F2)`` (``np.minimum``); the best rectangle is the
    ``np.argmin`` of ``FM`` over ``[ib, rows, right]`` (the best can only move to a child).

    Returns:
        ``(deepest group among rows, changed = rows then right, new ib)``.
    """
    m = rows.size
    for q in range(m):
        F1[n + q] = fn[2 * q]
    for q in range(m):
        F2[rows[q]] = fn[2 * q + 1]
    for q in range(m):
        r = rows[q]
        FM[r] = _np_minimum(F1[r], F2[r])
    for q in range(m):
        FM[n + q] = _np_minimum(F1[n + q], F2[n + q])
    gmax = G[rows[0]]
    for q in range(1, m):
        gmax = max(gmax, G[rows[q]])
    changed = np.empty(2 * m, dtype=np.int64)
    for q in range(m):
        changed[q] = rows[q]
        changed[m + q] = n + q
    # np.argmin(FM[[ib, *changed]]): the first NaN, else the first minimum
    best = ib
    bv = FM[ib]
    if bv == bv:
        for q in range(2 * m):
            v = FM[changed[q]]
            if v != v:
                best = changed[q]
                break
            if v < bv:
                best = changed[q]
                bv = v
    return gmax, changed, best


@nb.njit(cache=True, nogil=True)
def hull_mask(xs: np.ndarray, ys: np.ndarray) -> np.ndarray:  # pragma: no cover - numba
    """Convex-hull membership (collinear points kept) of points sorted by ``(x, y)``, distinct.

    Andrew's monotone chain for the lower and the upper hull; a point is removed only on
    a strict right turn, so points on a hull edge stay.
    """
    m = xs.size
    keep = np.zeros(m, dtype=np.bool_)
    if m <= 2:
        keep[:] = True
        return keep
    st = np.empty(m, dtype=np.int64)
    for direction in range(2):
        h = 0
        for q in range(m):
            i = q if direction == 0 else m - 1 - q
            while h >= 2:
                o, a = st[h - 2], st[h - 1]
                cr = (xs[a] - xs[o]) * (ys[i] - ys[o]) - (ys[a] - ys[o]) * (xs[i] - xs[o])
                if cr < 0:
                    h -= 1
                else:
                    break
            st[h] = i
            h += 1
        for q in range(h):
            keep[st[q]] = True
    return keep
