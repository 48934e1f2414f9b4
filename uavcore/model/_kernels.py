"""Numba kernels of the cost model (array in, array out; no Python objects).

The maths is SPEC §2 / ``reference/model-sources.md``; ``_reference.py`` holds the same
formulas in plain Python and the property tests check that the two agree.

Kernel arguments (all float64, C-contiguous):

* ``X[pop, 3n]``: decision vectors, interleaved ``[r1, psi1, phi1, r2, ...]``;
* ``H[rows, cols]``: terrain;
* ``start[3]``, ``goal[3]``: ``[x, y, z_rel]``;
* ``threats[K, 4]``: ``[x, y, z_base, R]``; ``heights[K]``: cylinder heights (inf = unbounded);
* ``p``: the packed parameters of :meth:`uavcore.model.options.ModelOptions.pack`.

The per-row function is written once and compiled twice (serial and ``parallel=True``
over the batch), following umap's pattern.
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

RAD2DEG = 180.0 / math.pi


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
    i = int(math.floor(v + 0.5)) - 1
    if i < 0:
        i = 0
    elif i > n - 1:
        i = n - 1
    return i


@nb.njit(cache=True)
def decode_into(x, start, goal, p, px, py, pz):
    """Decode one decision vector into the full path (start, waypoints, goal), relative z.

    ``px, py, pz`` have length n + 2. Each coordinate is clipped right after it is
    computed and the clipped value is the base of the next step (reference behaviour).
    """
    n = x.shape[0] // 3
    xmin, xmax, ymin, ymax = p[P_XMIN], p[P_XMAX], p[P_YMIN], p[P_YMAX]
    zmin, zmax = p[P_ZMIN], p[P_ZMAX]
    cx, cy, cz = start[0], start[1], start[2]
    px[0], py[0], pz[0] = cx, cy, cz
    for i in range(n):
        r = x[3 * i]
        psi = x[3 * i + 1]
        phi = x[3 * i + 2]
        rc = r * math.cos(psi)
        cx = _clip(cx + rc * math.sin(phi), xmin, xmax)
        cy = _clip(cy + rc * math.cos(phi), ymin, ymax)
        cz = _clip(cz + r * math.sin(psi), zmin, zmax)
        px[i + 1], py[i + 1], pz[i + 1] = cx, cy, cz
    px[n + 1], py[n + 1], pz[n + 1] = goal[0], goal[1], goal[2]


@nb.njit(cache=True)
def _row_terms(x, H, start, goal, threats, heights, p, px, py, pz, za, out4):
    """The four unweighted terms F1..F4 of one decision vector into ``out4``."""
    n = x.shape[0] // 3
    N = n + 2
    rows, cols = H.shape
    decode_into(x, start, goal, p, px, py, pz)
    for i in range(N):
        za[i] = pz[i] + H[_mround_index(py[i], rows), _mround_index(px[i], cols)]

    # F1: 3-D length with absolute altitudes
    f1 = 0.0
    for i in range(N - 1):
        dx = px[i + 1] - px[i]
        dy = py[i + 1] - py[i]
        dz = za[i + 1] - za[i]
        f1 += math.sqrt(dx * dx + dy * dy + dz * dz)

    # F2: threats (DistP2S on the xy projection), summed over threats x segments
    jpen = p[P_JPEN]
    D = p[P_DRONE]
    S = p[P_DANGER]
    finite = p[P_FINITE_THREATS] != 0.0
    f2 = 0.0
    K = threats.shape[0]
    for j in range(N - 1):
        ax, ay, bx, by = px[j], py[j], px[j + 1], py[j + 1]
        abx = bx - ax
        aby = by - ay
        d_ab = math.sqrt(abx * abx + aby * aby)
        seg_low = min(za[j], za[j + 1])
        for k in range(K):
            tx = threats[k, 0]
            ty = threats[k, 1]
            R = threats[k, 3]
            if finite and seg_low >= threats[k, 2] + heights[k]:
                continue
            outer = R + D + S
            # quick reject: the segment's bounding box is farther than R + D + S
            if (tx < min(ax, bx) - outer or tx > max(ax, bx) + outer
                    or ty < min(ay, by) - outer or ty > max(ay, by) + outer):
                continue
            axx = tx - ax
            axy = ty - ay
            if d_ab != 0.0:
                bxx = tx - bx
                bxy = ty - by
                # dot(a-b, x-b) * dot(b-a, x-a) >= 0  -> perpendicular foot inside
                if ((-abx) * bxx + (-aby) * bxy) * (abx * axx + aby * axy) >= 0.0:
                    dist = abs(abx * axy - aby * axx) / d_ab
                else:
                    dist = min(math.sqrt(axx * axx + axy * axy), math.sqrt(bxx * bxx + bxy * bxy))
            else:
                dist = math.sqrt(axx * axx + axy * axy)
            if dist > outer:
                pass
            elif dist < R + D:
                f2 += jpen
            else:
                f2 += outer - dist

    # extended mode: terrain clearance along each segment (J_pen per offending segment)
    if p[P_CLEARANCE] != 0.0:
        ns = int(p[P_CLEAR_SAMPLES])
        margin = p[P_CLEAR_MARGIN]
        for j in range(N - 1):
            for s in range(1, ns + 1):
                t = s / (ns + 1.0)
                sx = px[j] + t * (px[j + 1] - px[j])
                sy = py[j] + t * (py[j + 1] - py[j])
                sz = za[j] + t * (za[j + 1] - za[j])
                if sz < H[_mround_index(sy, rows), _mround_index(sx, cols)] + margin:
                    f2 += jpen
                    break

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
    f4 = 0.0
    for i in range(N - 2):
        s1x = 0.0
        s1y = 0.0
        for j in range(i, -1, -1):  # walk backward to a non-zero projected segment
            s1x = px[j + 1] - px[j]
            s1y = py[j + 1] - py[j]
            if s1x != 0.0 or s1y != 0.0:
                break
        s2x = 0.0
        s2y = 0.0
        for j in range(i, N - 2):  # walk forward
            s2x = px[j + 2] - px[j + 1]
            s2y = py[j + 2] - py[j + 1]
            if s2x != 0.0 or s2y != 0.0:
                break
        n1 = math.sqrt(s1x * s1x + s1y * s1y)
        n2 = math.sqrt(s2x * s2x + s2y * s2y)
        climb1 = math.atan2(za[i + 1] - za[i], n1) * RAD2DEG
        climb2 = math.atan2(za[i + 2] - za[i + 1], n2) * RAD2DEG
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


def _batch(X, H, start, goal, threats, heights, p, out, terms):
    """Total cost of every row of X into ``out``; the terms too when ``terms`` has rows."""
    pop, dim = X.shape
    N = dim // 3 + 2
    want = terms.shape[0] > 0
    w1, w2, w3, w4 = p[P_W1], p[P_W2], p[P_W3], p[P_W4]
    for r in prange(pop):
        px = np.empty(N)
        py = np.empty(N)
        pz = np.empty(N)
        za = np.empty(N)
        t = np.empty(4)
        _row_terms(X[r], H, start, goal, threats, heights, p, px, py, pz, za, t)
        out[r] = w1 * t[0] + w2 * t[1] + w3 * t[2] + w4 * t[3]
        if want:
            terms[r, 0] = t[0]
            terms[r, 1] = t[1]
            terms[r, 2] = t[2]
            terms[r, 3] = t[3]


cost_batch_serial = nb.njit(cache=True)(_batch)
cost_batch_parallel = nb.njit(cache=True, parallel=True)(_batch)


@nb.njit(cache=True)
def cost_one(x, H, start, goal, threats, heights, p):
    """Total cost of one decision vector (for per-point optimizers inside Numba)."""
    N = x.shape[0] // 3 + 2
    px = np.empty(N)
    py = np.empty(N)
    pz = np.empty(N)
    za = np.empty(N)
    t = np.empty(4)
    _row_terms(x, H, start, goal, threats, heights, p, px, py, pz, za, t)
    return p[P_W1] * t[0] + p[P_W2] * t[1] + p[P_W3] * t[2] + p[P_W4] * t[3]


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
