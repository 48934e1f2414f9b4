"""Plain-Python reference implementation of the cost model (tests and benchmarks only).

A line-by-line restatement of the MATLAB ``SphericalToCart_vec.m`` / ``SphCost.m`` /
``DistP2S.m`` formulas (docs/cost-model.md), deliberately written without Numba, without
vectorisation and without the kernel's shortcuts (no bounding-box reject), so that the
property tests compare two independent codings of the same maths.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from uavcore.model.options import ModelOptions


def matlab_round(v: float) -> int:
    """MATLAB ``round``: halves away from zero."""
    return int(math.floor(v + 0.5)) if v >= 0 else -int(math.floor(-v + 0.5))


def _norm2(u: float, v: float) -> float:
    # plain sqrt(u^2 + v^2) (not math.hypot, whose last-bit rounding differs)
    return math.sqrt(u * u + v * v)


def dist_p2s(x: Sequence[float], a: Sequence[float], b: Sequence[float]) -> float:
    """``DistP2S``: 2-D distance from point ``x`` to segment ``a``-``b``."""
    d_ab = _norm2(a[0] - b[0], a[1] - b[1])
    d_ax = _norm2(a[0] - x[0], a[1] - x[1])
    d_bx = _norm2(b[0] - x[0], b[1] - x[1])
    if d_ab != 0:
        dot1 = (a[0] - b[0]) * (x[0] - b[0]) + (a[1] - b[1]) * (x[1] - b[1])
        dot2 = (b[0] - a[0]) * (x[0] - a[0]) + (b[1] - a[1]) * (x[1] - a[1])
        if dot1 * dot2 >= 0:
            det = (b[0] - a[0]) * (x[1] - a[1]) - (b[1] - a[1]) * (x[0] - a[0])
            return abs(det) / d_ab
        return min(d_ax, d_bx)
    return d_ax


def decode(x: Sequence[float], start: Sequence[float], goal: Sequence[float],
           limits: tuple[float, float, float, float], zmin: float, zmax: float) -> list[list[float]]:
    """Full path [start, waypoints, goal] with relative z (reference ``SphericalToCart``)."""
    xmin, xmax, ymin, ymax = limits
    x = [float(v) for v in x]  # plain Python floats throughout (no NumPy scalar semantics)
    n = len(x) // 3
    pts = [[float(start[0]), float(start[1]), float(start[2])]]
    for i in range(n):
        r, psi, phi = x[3 * i], x[3 * i + 1], x[3 * i + 2]
        px = pts[-1][0] + r * math.cos(psi) * math.sin(phi)
        px = min(xmax, max(xmin, px))
        py = pts[-1][1] + r * math.cos(psi) * math.cos(phi)
        py = min(ymax, max(ymin, py))
        pz = pts[-1][2] + r * math.sin(psi)
        pz = min(zmax, max(zmin, pz))
        pts.append([px, py, pz])
    pts.append([float(goal[0]), float(goal[1]), float(goal[2])])
    return pts


def _ground(H, px: float, py: float) -> float:  # noqa: ANN001
    """Terrain height at the MATLAB-rounded cell of ``(px, py)``, clamped to the map."""
    rows, cols = H.shape
    r = min(max(matlab_round(py), 1), rows)
    c = min(max(matlab_round(px), 1), cols)
    return float(H[r - 1, c - 1])


def _below_terrain(H, pts, z_abs, j: int, opt: ModelOptions) -> bool:  # noqa: ANN001
    """True when one of segment ``j``'s ``clearance_samples`` interior points (linear in x, y and
    absolute z) is below the terrain plus ``clearance_margin``."""
    ns = opt.clearance_samples
    for s in range(1, ns + 1):
        t = s / (ns + 1.0)
        sx = pts[j][0] + t * (pts[j + 1][0] - pts[j][0])
        sy = pts[j][1] + t * (pts[j + 1][1] - pts[j][1])
        sz = z_abs[j] + t * (z_abs[j + 1] - z_abs[j])
        if sz < _ground(H, sx, sy) + opt.clearance_margin:
            return True
    return False


def _cell_breaks(a: float, d: float) -> list[float]:
    """Parameters ``t`` in ``[0, 1)`` where ``a + t d`` crosses a cell boundary (a half-integer)."""
    if d == 0:
        return []
    step = 1.0 if d > 0 else -1.0
    b = math.floor(a + 0.5) + 0.5 * step
    out = []
    while (b - a) / d < 1.0:
        out.append((b - a) / d)
        b += step
    return out


def segment_below_terrain(H, a, b, za: float, zb: float, margin: float) -> bool:  # noqa: ANN001
    """True when any point of the segment from ``a`` to ``b`` (cell x, y; absolute altitudes ``za``,
    ``zb``, linear in between) is below the terrain plus ``margin``: the segment is cut at every
    cell boundary it crosses, each piece is compared (its lower end) with the cell under its
    midpoint. Exact for the model's cell-wise constant terrain."""
    ax, ay, dx, dy, dz = float(a[0]), float(a[1]), float(b[0]) - float(a[0]), float(b[1]) - float(a[1]), zb - za
    ts = sorted({0.0, 1.0, *_cell_breaks(ax, dx), *_cell_breaks(ay, dy)})
    for t0, t1 in zip(ts[:-1], ts[1:]):
        tm = 0.5 * (t0 + t1)
        if min(za + t0 * dz, za + t1 * dz) < _ground(H, ax + tm * dx, ay + tm * dy) + margin:
            return True
    return False


def terms(x: Sequence[float], instance, options: ModelOptions | None = None) -> list[float]:
    """The four unweighted terms [F1, F2, F3, F4] of one decision vector."""
    opt = options or ModelOptions()
    H = instance.H
    rows, cols = H.shape
    jpen = instance.j_pen if opt.j_pen is None else opt.j_pen
    D, S = instance.drone_size, instance.danger_dist
    zmin, zmax = instance.zmin, instance.zmax
    pts = decode(x, instance.start, instance.goal, (1.0, float(cols), 1.0, float(rows)), zmin, zmax)
    N = len(pts)

    z_abs = [p[2] + _ground(H, p[0], p[1]) for p in pts]

    J1 = 0.0
    for i in range(N - 1):
        J1 += math.sqrt((pts[i + 1][0] - pts[i][0]) ** 2 + (pts[i + 1][1] - pts[i][1]) ** 2
                        + (z_abs[i + 1] - z_abs[i]) ** 2)

    J2 = 0.0
    for k in range(instance.threats.shape[0]):
        tx, ty, tz, R = (float(v) for v in instance.threats[k])
        top = tz + float(instance.threat_heights[k])
        for j in range(N - 1):
            if opt.finite_height_threats and min(z_abs[j], z_abs[j + 1]) >= top:
                continue
            d = dist_p2s((tx, ty), pts[j][:2], pts[j + 1][:2])
            if d > R + D + S:
                c = 0.0
            elif d < R + D:
                c = jpen
            else:
                c = (R + D + S) - d
            J2 += c
    if opt.terrain_clearance:
        for j in range(N - 1):
            if _below_terrain(H, pts, z_abs, j, opt):
                J2 += jpen

    J3 = 0.0
    for i in range(1, N - 1):
        z = pts[i][2]
        J3 += jpen if z < 0 else abs(z - (zmax + zmin) / 2)

    J4 = 0.0
    for i in range(N - 2):
        seg1 = (0.0, 0.0)
        for j in range(i, -1, -1):
            seg1 = (pts[j + 1][0] - pts[j][0], pts[j + 1][1] - pts[j][1])
            if seg1[0] != 0 or seg1[1] != 0:
                break
        seg2 = (0.0, 0.0)
        for j in range(i, N - 2):
            seg2 = (pts[j + 2][0] - pts[j + 1][0], pts[j + 2][1] - pts[j + 1][1])
            if seg2[0] != 0 or seg2[1] != 0:
                break
        climb1 = math.degrees(math.atan2(z_abs[i + 1] - z_abs[i], _norm2(*seg1)))
        climb2 = math.degrees(math.atan2(z_abs[i + 2] - z_abs[i + 1], _norm2(*seg2)))
        cross = abs(seg1[0] * seg2[1] - seg1[1] * seg2[0])
        dot = seg1[0] * seg2[0] + seg1[1] * seg2[1]
        turn = math.degrees(math.atan2(cross, dot))
        if abs(turn) > opt.turning_max:
            J4 += abs(turn)
        if abs(climb2 - climb1) > opt.climb_max:
            J4 += abs(climb2 - climb1)
    return [J1, J2, J3, J4]


def collisions(x: Sequence[float], instance, options: ModelOptions | None = None) -> int:
    """Number of collisions of one decision vector: (segment, threat) pairs closer than
    ``R + D`` (in finite-height mode only below the threat's top) plus, with terrain
    clearance on, the segments with any point below terrain + margin (:func:`segment_below_terrain`:
    exact, cell by cell, where the cost samples). ``-1`` for a vector
    holding a NaN or an infinity. Written independently of :func:`terms`."""
    opt = options or ModelOptions()
    if not all(math.isfinite(float(v)) for v in x):
        return -1
    H = instance.H
    rows, cols = H.shape
    pts = decode(x, instance.start, instance.goal, (1.0, float(cols), 1.0, float(rows)), instance.zmin, instance.zmax)

    z_abs = [q[2] + _ground(H, q[0], q[1]) for q in pts]
    n = 0
    for j in range(len(pts) - 1):
        low = min(z_abs[j], z_abs[j + 1])
        for k in range(instance.threats.shape[0]):
            tx, ty, tz, R = (float(v) for v in instance.threats[k])
            if opt.finite_height_threats and low >= tz + float(instance.threat_heights[k]):
                continue
            if dist_p2s((tx, ty), pts[j][:2], pts[j + 1][:2]) < R + instance.drone_size:
                n += 1
        if opt.terrain_clearance and segment_below_terrain(H, pts[j], pts[j + 1], z_abs[j], z_abs[j + 1],
                                                           opt.clearance_margin):
            n += 1
    return n


def cost(x: Sequence[float], instance, options: ModelOptions | None = None) -> float:
    """Weighted total ``b1 F1 + b2 F2 + b3 F3 + b4 F4``."""
    opt = options or ModelOptions()
    t = terms(x, instance, opt)
    return sum(w * v for w, v in zip(opt.weights, t))
