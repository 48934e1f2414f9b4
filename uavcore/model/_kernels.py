"""Numba kernels of the cost model (array in, array out; no Python objects).

The maths is in ``docs/cost-model.md``; ``_reference.py`` holds the same
formulas in plain Python and the property tests check that the two agree to 1e-9
(in practice bit for bit: every quantity that decides a branch is computed with the
same floating-point operations in the same order as the reference, no ``fastmath``).

Kernel arguments (all float64, C-contiguous):

* ``X[pop, 3n]``: decision vectors, interleaved ``[r1, psi1, phi1, r2, ...]``;
* ``H[rows, cols]``: terrain;
* ``start[3]``, ``goal[3]``: ``[x, y, z_rel]``;
* ``threats[K, 4]``: ``[x, y, z_base, R]``; ``heights[K]``: cylinder heights (inf = unbounded);
* ``p``: the packed parameters of :meth:`uavcore.model.options.ModelOptions.pack`.

Speed (docs/requirements.md: Performance) comes from exact shortcuts, never from approximations:

* the threat table is precomputed once per batch in structure-of-arrays form
  (:func:`prepare_threats`: centre, ``R + D``, ``R + D + S``, a squared reject radius,
  the top of finite cylinders);
* F2 runs in two passes per segment: a branch-free pass over all threats (SIMD-vectorised
  by LLVM) rejects with squared distances (no ``sqrt``, no division) every pair farther
  than ``(R + D + S)(1 + 1e-9)``, where the cost is 0 exactly; the second pass evaluates the
  pairs that are left (about 5 % on the suite) with the reference's ``DistP2S`` operations;
* the turning and climb angles of F4 are first compared with their thresholds through
  cosines (dot products against the segment lengths already computed for F1), with the
  same 1e-9 safety margin; only angles near or above the threshold call ``atan2``, and a
  climb angle is computed once per segment and reused by the next interior point;
* no allocation per row: each work item (16 rows) allocates its scratch buffers once;
* no ``fastmath`` and no FMA contraction, so the branch decisions at the exact boundaries
  (``d < R + D``, ``turn > 45``, MATLAB rounding of ``x.5``) are the reference's.

The per-chunk function is written once and compiled twice (serial, and ``parallel=True``
over chunks of the batch).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numba import prange

from uavcore.model.options import (
    P_CLEAR_MARGIN,
    P_CLEAR_SAMPLES,
    P_CLEARANCE,
    P_CLIMB_MAX,
    P_DANGER,
    P_DRONE,
    P_FINITE_THREATS,
    P_JPEN,
    P_TURN_MAX,
    P_W1,
    P_W2,
    P_W3,
    P_W4,
    P_XMAX,
    P_XMIN,
    P_YMAX,
    P_YMIN,
    P_ZMAX,
    P_ZMIN,
)

__all__ = [
    "collisions_batch",
    "cost_batch_parallel",
    "cost_batch_serial",
    "cost_one",
    "decode_batch",
    "decode_into",
    "prepare_threats",
]

RAD2DEG = 180.0 / math.pi
DEG2RAD = math.pi / 180.0

# Relative safety margin of the exact shortcuts (squared-distance and cosine rejects).
# Rounding errors of the compared quantities are ~1e-15 relative; 1e-9 leaves a wide
# gap, and a pair inside the margin is simply evaluated the exact way.
_MARGIN = 1e-9

# Rows per parallel work item (each item allocates its scratch buffer once).
_CHUNK = 16

# Rows of the threat table of prepare_threats().
T_X, T_Y, T_IN, T_OUT, T_LIM2, T_TOP = 0, 1, 2, 3, 4, 5
T_ROWS = 6

# Rows of the per-thread scratch buffer (length N = n + 2 each).
S_PX, S_PY, S_PZ, S_ZA, S_DX, S_DY, S_DN, S_L3 = 0, 1, 2, 3, 4, 5, 6, 7
S_ROWS = 8


@nb.njit(cache=True, inline="always")
def _clip(v: float, lo: float, hi: float) -> float:
    # MATLAB: v = max(lo, v); v = min(hi, v)
    if v < lo:
        v = lo
    if v > hi:
        v = hi
    return v


@nb.njit(cache=True, inline="always")
def _mround_index(v: float, n: int) -> int:
    """0-based index of MATLAB ``round(v)`` (halves away from zero) clamped to [0, n-1]."""
    if not (v >= 1.0):  # also catches NaN (never reached from the cost: rows are checked first)
        return 0
    i = int(math.floor(v + 0.5)) - 1
    if i > n - 1:
        i = n - 1
    return i


@nb.njit(cache=True)
def decode_into(x, start, goal, p, px, py, pz):
    """Decode one decision vector into the full path (start, waypoints, goal), relative z.

    ``px, py, pz`` have length at least n + 2. Each coordinate is clipped right after it
    is computed and the clipped value is the base of the next step (reference behaviour).
    Returns False when ``x`` holds a NaN or an infinity (the path is then meaningless).
    """
    n = x.shape[0] // 3
    xmin, xmax, ymin, ymax = p[P_XMIN], p[P_XMAX], p[P_YMIN], p[P_YMAX]
    zmin, zmax = p[P_ZMIN], p[P_ZMAX]
    cx, cy, cz = start[0], start[1], start[2]
    px[0], py[0], pz[0] = cx, cy, cz
    finite = True
    for i in range(n):
        r = x[3 * i]
        psi = x[3 * i + 1]
        phi = x[3 * i + 2]
        if not (abs(r) < math.inf and abs(psi) < math.inf and abs(phi) < math.inf):
            finite = False
        rc = r * math.cos(psi)
        cx = _clip(cx + rc * math.sin(phi), xmin, xmax)
        cy = _clip(cy + rc * math.cos(phi), ymin, ymax)
        cz = _clip(cz + r * math.sin(psi), zmin, zmax)
        px[i + 1], py[i + 1], pz[i + 1] = cx, cy, cz
    px[n + 1], py[n + 1], pz[n + 1] = goal[0], goal[1], goal[2]
    return finite


@nb.njit(cache=True)
def prepare_threats(threats, heights, p):
    """The threat table ``T[6, K]`` (structure of arrays) used by the cost kernels.

    Rows: centre x, centre y, ``R + D``, ``R + D + S``, the squared reject radius
    ``(R + D + S)^2 (1 + 1e-9)`` and the top of the cylinder (``z_base + height`` in
    finite-height mode, else ``+inf``). ``R + D`` and ``R + D + S`` are summed in the
    reference's order so that the boundary tests compare identical numbers.
    """
    K = threats.shape[0]
    T = np.empty((T_ROWS, K))
    D = p[P_DRONE]
    S = p[P_DANGER]
    finite = p[P_FINITE_THREATS] != 0.0
    for k in range(K):
        R = threats[k, 3]
        outer = R + D + S
        T[T_X, k] = threats[k, 0]
        T[T_Y, k] = threats[k, 1]
        T[T_IN, k] = R + D
        T[T_OUT, k] = outer
        T[T_LIM2, k] = outer * outer * (1.0 + _MARGIN)
        T[T_TOP, k] = threats[k, 2] + heights[k] if finite else math.inf
    return T


@nb.njit(cache=True, inline="always")
def _clearance_violations(px, py, za, N, H, rows, cols, p):  # noqa: ANN001, ANN202
    """Extended mode: the segments of the decoded path (absolute altitudes ``za``) with a sample
    below the terrain + margin (``P_CLEAR_SAMPLES`` interior samples per segment)."""
    ns = int(p[P_CLEAR_SAMPLES])
    margin = p[P_CLEAR_MARGIN]
    n_bad = 0
    for j in range(N - 1):
        for s in range(1, ns + 1):
            t = s / (ns + 1.0)
            sx = px[j] + t * (px[j + 1] - px[j])
            sy = py[j] + t * (py[j + 1] - py[j])
            sz = za[j] + t * (za[j + 1] - za[j])
            if sz < H[_mround_index(sy, rows), _mround_index(sx, cols)] + margin:
                n_bad += 1
                break
    return n_bad


@nb.njit(cache=True, inline="always")
def _segment_below_terrain(ax, ay, az, bx, by, bz, H, rows, cols, margin):  # noqa: ANN001, ANN202
    """True when some point of the segment ``(ax, ay, az) -> (bx, by, bz)`` (cell coordinates,
    absolute altitudes, linear in between) is below the terrain + ``margin``, exactly.

    The terrain is the model's: constant on each cell (``H`` at the MATLAB-rounded coordinates), so
    its boundaries lie at half-integers. The segment is cut there into pieces that each lie over one
    cell (the cell under the piece's midpoint); on a piece the altitude is linear, so its lowest
    point is one of the piece's ends. Each piece is compared with its cell - every cell the segment
    passes over, whatever its length (the cost's clearance term samples a fixed number of points).
    """
    dx = bx - ax
    dy = by - ay
    dz = bz - az
    xs = 1.0 if dx > 0.0 else (-1.0 if dx < 0.0 else 0.0)
    ys = 1.0 if dy > 0.0 else (-1.0 if dy < 0.0 else 0.0)
    xb = math.floor(ax + 0.5) + 0.5 * xs  # the first cell boundary ahead in x (half-integer)
    yb = math.floor(ay + 0.5) + 0.5 * ys
    tx = (xb - ax) / dx if xs != 0.0 else 2.0
    ty = (yb - ay) / dy if ys != 0.0 else 2.0
    t0 = 0.0
    while True:
        t1 = min(tx, ty)
        if t1 >= 1.0:
            t1 = 1.0
        if t1 > t0:
            tm = 0.5 * (t0 + t1)
            h = H[_mround_index(ay + tm * dy, rows), _mround_index(ax + tm * dx, cols)]
            if min(az + t0 * dz, az + t1 * dz) < h + margin:
                return True
        if t1 >= 1.0:
            return False
        if tx == t1:
            xb += xs
            tx = (xb - ax) / dx
        if ty == t1:
            yb += ys
            ty = (yb - ay) / dy
        t0 = t1


@nb.njit(cache=True, inline="always")
def _clearance_violations_exact(px, py, za, N, H, rows, cols, p):  # noqa: ANN001, ANN202
    """Extended mode, the verdict: the segments of the decoded path with any point below the
    terrain + margin (:func:`_segment_below_terrain`)."""
    margin = p[P_CLEAR_MARGIN]
    n_bad = 0
    for j in range(N - 1):
        if _segment_below_terrain(px[j], py[j], za[j], px[j + 1], py[j + 1], za[j + 1], H, rows, cols, margin):
            n_bad += 1
    return n_bad


@nb.njit(cache=True, inline="always")
def _climb(dz: float, dn: float) -> float:
    return math.atan2(dz, dn) * RAD2DEG


@nb.njit(cache=True, error_model="numpy")
def _row_terms(x, H, start, goal, T, p, cos_turn, cos_climb, sc, qbuf, out4):
    """The four unweighted terms F1..F4 of one decision vector into ``out4``.

    ``sc`` is a scratch buffer ``[S_ROWS, >= n + 2]`` and ``qbuf`` one of length K.
    A row with a non-finite entry gets NaN terms.
    """
    n = x.shape[0] // 3
    N = n + 2
    rows, cols = H.shape
    px = sc[S_PX]
    py = sc[S_PY]
    pz = sc[S_PZ]
    za = sc[S_ZA]
    sdx = sc[S_DX]
    sdy = sc[S_DY]
    sdn = sc[S_DN]
    sl3 = sc[S_L3]
    if not decode_into(x, start, goal, p, px, py, pz):
        out4[0] = math.nan
        out4[1] = math.nan
        out4[2] = math.nan
        out4[3] = math.nan
        return
    for i in range(N):
        za[i] = pz[i] + H[_mround_index(py[i], rows), _mround_index(px[i], cols)]

    # F1: 3-D length with absolute altitudes; keep the projected segments for F2 and F4
    f1 = 0.0
    for i in range(N - 1):
        dx = px[i + 1] - px[i]
        dy = py[i + 1] - py[i]
        dz = za[i + 1] - za[i]
        sdx[i] = dx
        sdy[i] = dy
        sdn[i] = math.sqrt(dx * dx + dy * dy)
        seg = math.sqrt(dx * dx + dy * dy + dz * dz)
        sl3[i] = seg
        f1 += seg

    # F2: threats (DistP2S on the xy projection), summed over threats x segments
    jpen = p[P_JPEN]
    f2 = 0.0
    K = T.shape[1]
    tx_ = T[T_X]
    ty_ = T[T_Y]
    tin_ = T[T_IN]
    tout_ = T[T_OUT]
    tlim_ = T[T_LIM2]
    ttop_ = T[T_TOP]
    qk = qbuf
    for j in range(N - 1):
        ax = px[j]
        ay = py[j]
        bx = px[j + 1]
        by = py[j + 1]
        abx = sdx[j]
        aby = sdy[j]
        d2ab = abx * abx + aby * aby
        d_ab = sdn[j]
        seg_low = min(za[j], za[j + 1])
        # pass 1 (branch-free, vectorisable): q[k] <= 0 unless the pair is surely farther than
        # R + D + S (then its cost is exactly 0)
        for k in range(K):
            axx = tx_[k] - ax
            axy = ty_[k] - ay
            bxx = tx_[k] - bx
            bxy = ty_[k] - by
            lim2 = tlim_[k]
            det = abx * axy - aby * axx
            e_perp = det * det - lim2 * d2ab
            e_end = min(axx * axx + axy * axy, bxx * bxx + bxy * bxy) - lim2
            # foot of the perpendicular inside the segment: 0 <= ab.ax <= |ab|^2. Near the two
            # ends a rounding slip only swaps the line distance (a lower bound: still a safe
            # reject) and the end-point distance (equal there to ~1e-30 relative)
            t = abx * axx + aby * axy
            qk[k] = e_perp if (t >= 0.0) & (t <= d2ab) else e_end
        # pass 2: the reference's DistP2S and threat cost for the pairs that are left, with the
        # same operations (branch-free; a zero-length segment takes |xa|, which equals |xb|)
        d_div = d_ab if d2ab != 0.0 else 1.0
        use_perp = d2ab != 0.0
        for k in range(K):
            if not ((qk[k] <= 0.0) & (seg_low < ttop_[k])):
                continue
            axx = tx_[k] - ax
            axy = ty_[k] - ay
            bxx = tx_[k] - bx
            bxy = ty_[k] - by
            perp = ((-abx) * bxx + (-aby) * bxy) * (abx * axx + aby * axy) >= 0.0
            v_perp = abs(abx * axy - aby * axx) / d_div
            v_end = math.sqrt(min(axx * axx + axy * axy, bxx * bxx + bxy * bxy))
            dist = v_perp if (perp & use_perp) else v_end
            outer = tout_[k]
            c = outer - dist if dist <= outer else 0.0
            f2 += jpen if dist < tin_[k] else c

    # extended mode: terrain clearance along each segment (J_pen per offending segment)
    if p[P_CLEARANCE] != 0.0:
        for _ in range(_clearance_violations(px, py, za, N, H, rows, cols, p)):
            f2 += jpen  # one J_pen per offending segment, added in segment order

    # F3: altitude (waypoints only, relative z)
    zmid = 0.5 * (p[P_ZMAX] + p[P_ZMIN])
    f3 = 0.0
    for i in range(1, n + 1):
        if pz[i] < 0.0:
            f3 += jpen
        else:
            f3 += abs(pz[i] - zmid)

    # F4: smoothness (degrees)
    turn_max = p[P_TURN_MAX]
    climb_max = p[P_CLIMB_MAX]
    turn_skip = cos_turn + _MARGIN
    climb_skip = cos_climb + _MARGIN
    f4 = 0.0
    cached_seg = -1  # segment whose (non-fallback) climb angle is in cached_climb
    cached_climb = 0.0
    for i in range(N - 2):
        z1 = za[i + 1] - za[i]
        z2 = za[i + 2] - za[i + 1]
        nz1 = sdx[i] != 0.0 or sdy[i] != 0.0
        nz2 = sdx[i + 1] != 0.0 or sdy[i + 1] != 0.0
        if nz1 and nz2:
            s1x = sdx[i]
            s1y = sdy[i]
            s2x = sdx[i + 1]
            s2y = sdy[i + 1]
            n1 = sdn[i]
            n2 = sdn[i + 1]
            # turning angle: below the threshold for sure -> nothing to add, no atan2
            dot = s1x * s2x + s1y * s2y
            if not (dot > turn_skip * (n1 * n2)):
                turn = math.atan2(abs(s1x * s2y - s1y * s2x), dot) * RAD2DEG
                if abs(turn) > turn_max:
                    f4 += abs(turn)
            # change of climb angle: angle between (n1, z1) and (n2, z2)
            if not (n1 * n2 + z1 * z2 > climb_skip * (sl3[i] * sl3[i + 1])):
                if cached_seg == i:
                    climb1 = cached_climb
                else:
                    climb1 = _climb(z1, n1)
                climb2 = _climb(z2, n2)
                cached_seg = i + 1
                cached_climb = climb2
                dc = abs(climb2 - climb1)
                if dc > climb_max:
                    f4 += dc
            continue
        # a zero-length projection: the reference's backward / forward fallback
        s1x = 0.0
        s1y = 0.0
        for j in range(i, -1, -1):
            s1x = sdx[j]
            s1y = sdy[j]
            if s1x != 0.0 or s1y != 0.0:
                break
        s2x = 0.0
        s2y = 0.0
        for j in range(i + 1, N - 1):
            s2x = sdx[j]
            s2y = sdy[j]
            if s2x != 0.0 or s2y != 0.0:
                break
        climb1 = _climb(z1, math.sqrt(s1x * s1x + s1y * s1y))
        climb2 = _climb(z2, math.sqrt(s2x * s2x + s2y * s2y))
        turn = math.atan2(abs(s1x * s2y - s1y * s2x), s1x * s2x + s1y * s2y) * RAD2DEG
        if abs(turn) > turn_max:
            f4 += abs(turn)
        dc = abs(climb2 - climb1)
        if dc > climb_max:
            f4 += dc

    out4[0] = f1
    out4[1] = f2
    out4[2] = f3
    out4[3] = f4


@nb.njit(cache=True)
def _rows(lo, hi, X, H, start, goal, T, p, out, terms):
    """Rows ``lo..hi-1`` of the batch, in one scratch buffer."""
    N = X.shape[1] // 3 + 2
    sc = np.empty((S_ROWS, N))
    qbuf = np.empty(T.shape[1])
    t = np.empty(4)
    want = terms.shape[0] > 0
    w1, w2, w3, w4 = p[P_W1], p[P_W2], p[P_W3], p[P_W4]
    cos_turn = math.cos(p[P_TURN_MAX] * DEG2RAD)
    cos_climb = math.cos(p[P_CLIMB_MAX] * DEG2RAD)
    for r in range(lo, hi):
        _row_terms(X[r], H, start, goal, T, p, cos_turn, cos_climb, sc, qbuf, t)
        out[r] = w1 * t[0] + w2 * t[1] + w3 * t[2] + w4 * t[3]
        if want:
            terms[r, 0] = t[0]
            terms[r, 1] = t[1]
            terms[r, 2] = t[2]
            terms[r, 3] = t[3]


@nb.njit(cache=True)
def cost_batch_serial(X, H, start, goal, threats, heights, p, out, terms):
    """Total cost of every row of ``X`` into ``out`` (one thread).

    ``terms`` is ``[pop, 4]`` to receive the unweighted F1..F4 too, or ``[0, 4]`` for none.
    """
    T = prepare_threats(threats, heights, p)
    _rows(0, X.shape[0], X, H, start, goal, T, p, out, terms)


@nb.njit(cache=True, parallel=True)
def cost_batch_parallel(X, H, start, goal, threats, heights, p, out, terms):
    """As :func:`cost_batch_serial`, over all Numba threads (chunks of rows per thread)."""
    T = prepare_threats(threats, heights, p)
    pop = X.shape[0]
    nchunks = (pop + _CHUNK - 1) // _CHUNK
    for c in prange(nchunks):
        lo = c * pop // nchunks
        hi = (c + 1) * pop // nchunks
        _rows(lo, hi, X, H, start, goal, T, p, out, terms)


@nb.njit(cache=True)
def cost_one(x, H, start, goal, threats, heights, p):
    """Total cost of one decision vector (for per-point optimizers inside Numba).

    Called as ``cost_one(x, *problem.kernel_args)``. NaN for a non-finite ``x``.
    """
    T = prepare_threats(threats, heights, p)
    sc = np.empty((S_ROWS, x.shape[0] // 3 + 2))
    qbuf = np.empty(T.shape[1])
    t = np.empty(4)
    _row_terms(x, H, start, goal, T, p, math.cos(p[P_TURN_MAX] * DEG2RAD), math.cos(p[P_CLIMB_MAX] * DEG2RAD),
               sc, qbuf, t)
    return p[P_W1] * t[0] + p[P_W2] * t[1] + p[P_W3] * t[2] + p[P_W4] * t[3]


@nb.njit(cache=True, error_model="numpy")
def _row_collisions(x, H, start, goal, T, p, px, py, pz, za):
    """Collision count of one decision vector (the feasibility fact; see :func:`collisions_batch`)."""
    n = x.shape[0] // 3
    N = n + 2
    rows, cols = H.shape
    if not decode_into(x, start, goal, p, px, py, pz):
        return -1
    for i in range(N):
        za[i] = pz[i] + H[_mround_index(py[i], rows), _mround_index(px[i], cols)]
    count = 0
    K = T.shape[1]
    for j in range(N - 1):
        ax = px[j]
        ay = py[j]
        bx = px[j + 1]
        by = py[j + 1]
        abx = bx - ax
        aby = by - ay
        d2ab = abx * abx + aby * aby
        d_ab = math.sqrt(d2ab)
        d_div = d_ab if d2ab != 0.0 else 1.0
        use_perp = d2ab != 0.0
        seg_low = min(za[j], za[j + 1])
        for k in range(K):
            if not (seg_low < T[T_TOP, k]):  # finite-height mode: the segment passes above the top
                continue
            # DistP2S with the operations of the cost's second pass (same branch decisions)
            axx = T[T_X, k] - ax
            axy = T[T_Y, k] - ay
            bxx = T[T_X, k] - bx
            bxy = T[T_Y, k] - by
            perp = ((-abx) * bxx + (-aby) * bxy) * (abx * axx + aby * axy) >= 0.0
            if perp and use_perp:
                dist = abs(abx * axy - aby * axx) / d_div
            else:
                dist = math.sqrt(min(axx * axx + axy * axy, bxx * bxx + bxy * bxy))
            if dist < T[T_IN, k]:
                count += 1
    if p[P_CLEARANCE] != 0.0:  # the verdict checks every cell a segment passes over
        count += _clearance_violations_exact(px, py, za, N, H, rows, cols, p)
    return count


@nb.njit(cache=True)
def collisions_batch(X, H, start, goal, threats, heights, p, out):
    """Number of collisions of every row of ``X`` into the int64 array ``out`` (one thread).

    A collision is a (segment, threat) pair whose xy distance (``DistP2S``) is below
    ``R + D`` - in finite-height mode only where the segment's lower end point is below the
    threat's top - plus, with terrain clearance on, each segment that has any point below the
    terrain + margin (checked exactly, cell by cell: :func:`_segment_below_terrain`). The threat
    events are exactly those the cost charges ``J_pen`` for in F2; the cost's clearance term
    samples each segment (``clearance_samples`` points), so it charges a subset of the segments
    counted here. ``count == 0`` is the feasibility fact, independent of the size of the other terms.
    A row holding a NaN or an infinity gets ``-1`` (no meaningful path).
    """
    T = prepare_threats(threats, heights, p)
    N = X.shape[1] // 3 + 2
    px = np.empty(N)
    py = np.empty(N)
    pz = np.empty(N)
    za = np.empty(N)
    for r in range(X.shape[0]):
        out[r] = _row_collisions(X[r], H, start, goal, T, p, px, py, pz, za)


@nb.njit(cache=True)
def decode_batch(X, H, start, goal, p, out):
    """Full paths ``out[pop, n+2, 3]`` with **absolute** altitudes."""
    pop, dim = X.shape
    N = dim // 3 + 2
    rows, cols = H.shape
    px = np.empty(N)
    py = np.empty(N)
    pz = np.empty(N)
    for r in range(pop):
        decode_into(X[r], start, goal, p, px, py, pz)
        for i in range(N):
            out[r, i, 0] = px[i]
            out[r, i, 1] = py[i]
            out[r, i, 2] = pz[i] + H[_mround_index(py[i], rows), _mround_index(px[i], cols)]
