"""A straightforward Numba port of the MATLAB cost: the baseline of ``uav-bench bench``.

This is what a first port of ``SphericalToCart_vec.m`` / ``SphCost.m`` / ``DistP2S.m``
to Numba looks like: the MATLAB structure kept loop for loop, small NumPy arrays
allocated per call (the waypoint coordinates, the concatenated path, the absolute
altitudes), ``DistP2S`` called on 2-vectors for every threat x segment pair with no
bounding-box reject, two ``atan2`` for the climb angles and one for the turning angle
of every interior point, one row at a time.
It computes the same numbers as :mod:`uavcore.model._kernels` (the benchmark checks it)
and exists only so that the speed-up of the optimised kernel is measured against a
fair, compiled baseline in the same run (docs/requirements.md: Performance). ``vector_dist=False`` gives a
second, tougher baseline (``DistP2S`` on scalars). Not used by the library.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from uavcore.model.options import (
    P_CLIMB_MAX,
    P_DANGER,
    P_DRONE,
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

__all__ = ["naive_cost", "naive_cost_batch"]


@nb.njit(cache=True)
def _spherical_to_cart(x, start, goal, p):
    n = x.shape[0] // 3
    r = x[0::3]
    psi = x[1::3]
    phi = x[2::3]
    xs = np.zeros(n)
    ys = np.zeros(n)
    zs = np.zeros(n)
    xs[0] = start[0] + r[0] * math.cos(psi[0]) * math.sin(phi[0])
    xs[0] = min(max(xs[0], p[P_XMIN]), p[P_XMAX])
    ys[0] = start[1] + r[0] * math.cos(psi[0]) * math.cos(phi[0])
    ys[0] = min(max(ys[0], p[P_YMIN]), p[P_YMAX])
    zs[0] = start[2] + r[0] * math.sin(psi[0])
    zs[0] = min(max(zs[0], p[P_ZMIN]), p[P_ZMAX])
    for i in range(1, n):
        xs[i] = xs[i - 1] + r[i] * math.cos(psi[i]) * math.sin(phi[i])
        xs[i] = min(max(xs[i], p[P_XMIN]), p[P_XMAX])
        ys[i] = ys[i - 1] + r[i] * math.cos(psi[i]) * math.cos(phi[i])
        ys[i] = min(max(ys[i], p[P_YMIN]), p[P_YMAX])
        zs[i] = zs[i - 1] + r[i] * math.sin(psi[i])
        zs[i] = min(max(zs[i], p[P_ZMIN]), p[P_ZMAX])
    return xs, ys, zs


@nb.njit(cache=True)
def _norm(v):
    # MATLAB norm of a small vector
    s = 0.0
    for i in range(v.shape[0]):
        s += v[i] * v[i]
    return math.sqrt(s)


@nb.njit(cache=True)
def _dot(u, v):
    s = 0.0
    for i in range(u.shape[0]):
        s += u[i] * v[i]
    return s


@nb.njit(cache=True)
def _dist_p2s_vec(x, a, b):
    # DistP2S.m literally: 2-vectors in, norm/dot/det on vector differences
    d_ab = _norm(a - b)
    d_ax = _norm(a - x)
    d_bx = _norm(b - x)
    if d_ab != 0:
        if _dot(a - b, x - b) * _dot(b - a, x - a) >= 0:
            u = b - a
            v = x - a
            return abs(u[0] * v[1] - u[1] * v[0]) / d_ab
        return min(d_ax, d_bx)
    return d_ax


@nb.njit(cache=True)
def _dist_p2s(x0, x1, a0, a1, b0, b1):
    # DistP2S.m on scalars: distance from point x to segment a-b in the plane
    d_ab = math.sqrt((a0 - b0) ** 2 + (a1 - b1) ** 2)
    d_ax = math.sqrt((a0 - x0) ** 2 + (a1 - x1) ** 2)
    d_bx = math.sqrt((b0 - x0) ** 2 + (b1 - x1) ** 2)
    if d_ab != 0:
        dot1 = (a0 - b0) * (x0 - b0) + (a1 - b1) * (x1 - b1)
        dot2 = (b0 - a0) * (x0 - a0) + (b1 - a1) * (x1 - a1)
        if dot1 * dot2 >= 0:
            return abs((b0 - a0) * (x1 - a1) - (b1 - a1) * (x0 - a0)) / d_ab
        return min(d_ax, d_bx)
    return d_ax


@nb.njit(cache=True)
def naive_cost(x, H, start, goal, threats, p, vector_dist=True):
    """Faithful total cost of one decision vector, written the MATLAB way.

    ``vector_dist=True`` calls ``DistP2S`` on 2-vectors as the MATLAB code does (three
    small arrays per threat x segment pair); ``False`` passes scalars (the tougher,
    "scalar port" baseline: still no reject, still per-call path arrays).
    """
    xs, ys, zs = _spherical_to_cart(x, start, goal, p)
    n = xs.shape[0]
    x_all = np.concatenate((np.array([start[0]]), xs, np.array([goal[0]])))
    y_all = np.concatenate((np.array([start[1]]), ys, np.array([goal[1]])))
    z_rel = np.concatenate((np.array([start[2]]), zs, np.array([goal[2]])))
    N = x_all.shape[0]
    z_abs = np.zeros(N)
    for i in range(N):
        z_abs[i] = z_rel[i] + H[int(math.floor(y_all[i] + 0.5)) - 1, int(math.floor(x_all[i] + 0.5)) - 1]

    J1 = 0.0
    for i in range(N - 1):
        J1 += math.sqrt((x_all[i + 1] - x_all[i]) ** 2 + (y_all[i + 1] - y_all[i]) ** 2
                        + (z_abs[i + 1] - z_abs[i]) ** 2)

    J2 = 0.0
    D = p[P_DRONE]
    S = p[P_DANGER]
    for k in range(threats.shape[0]):
        R = threats[k, 3]
        for j in range(N - 1):
            if vector_dist:
                dist = _dist_p2s_vec(threats[k, :2], np.array([x_all[j], y_all[j]]),
                                     np.array([x_all[j + 1], y_all[j + 1]]))
            else:
                dist = _dist_p2s(threats[k, 0], threats[k, 1], x_all[j], y_all[j], x_all[j + 1], y_all[j + 1])
            if dist > R + D + S:
                cost = 0.0
            elif dist < R + D:
                cost = p[P_JPEN]
            else:
                cost = (R + D + S) - dist
            J2 += cost

    J3 = 0.0
    for i in range(n):
        if zs[i] < 0:
            J3 += p[P_JPEN]
        else:
            J3 += abs(zs[i] - (p[P_ZMAX] + p[P_ZMIN]) / 2)

    J4 = 0.0
    for i in range(N - 2):
        s1x = 0.0
        s1y = 0.0
        for j in range(i, -1, -1):
            s1x = x_all[j + 1] - x_all[j]
            s1y = y_all[j + 1] - y_all[j]
            if s1x != 0.0 or s1y != 0.0:
                break
        s2x = 0.0
        s2y = 0.0
        for j in range(i, N - 2):
            s2x = x_all[j + 2] - x_all[j + 1]
            s2y = y_all[j + 2] - y_all[j + 1]
            if s2x != 0.0 or s2y != 0.0:
                break
        climb1 = math.degrees(math.atan2(z_abs[i + 1] - z_abs[i], math.sqrt(s1x ** 2 + s1y ** 2)))
        climb2 = math.degrees(math.atan2(z_abs[i + 2] - z_abs[i + 1], math.sqrt(s2x ** 2 + s2y ** 2)))
        turn = math.degrees(math.atan2(abs(s1x * s2y - s1y * s2x), s1x * s2x + s1y * s2y))
        if abs(turn) > p[P_TURN_MAX]:
            J4 += abs(turn)
        if abs(climb2 - climb1) > p[P_CLIMB_MAX]:
            J4 += abs(climb2 - climb1)
    return p[P_W1] * J1 + p[P_W2] * J2 + p[P_W3] * J3 + p[P_W4] * J4


@nb.njit(cache=True)
def naive_cost_batch(X, H, start, goal, threats, p, out, vector_dist=True):
    """``out[i] = naive_cost(X[i])``, one row at a time (faithful options only)."""
    for i in range(X.shape[0]):
        out[i] = naive_cost(X[i], H, start, goal, threats, p, vector_dist)
