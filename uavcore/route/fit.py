"""Fitting a route to the decision vector: ``n`` spherical steps ``[r, psi, phi]``.

A planar route (a polyline from start to goal) becomes ``n`` waypoints: every polyline segment
except the last one is cut into pieces no longer than ``r_max`` (the step bound), each piece
ending at a waypoint; the last segment ends at the goal, which is no waypoint, so only its
inner pieces are bounded. Spare waypoints go to the longest pieces. Each step is encoded with
``psi = 0`` (the altitude stays at the start's, F3 = 0), ``r`` = its length and the compass angle
``phi = atan2(dx, dy)`` (the decoding moves x by ``sin phi`` and y by ``cos phi``) brought into the
encoding's bounds by a multiple of 2 pi. A route needing a heading outside the bounds, or more than
``n`` waypoints, does not fit (:class:`RouteFitError`).
"""

from __future__ import annotations

import math

import numpy as np

from uavcore.errors import UavcoreError

__all__ = ["RouteFitError", "encode_steps", "fit_polyline", "phi_in_bounds"]

_TOL = 1e-9


class RouteFitError(UavcoreError, ValueError):
    """A route cannot be expressed in the problem's decision space."""


def phi_in_bounds(phi: float, lo: float, hi: float) -> float | None:
    """``phi + 2 pi k`` inside ``[lo, hi]`` (clamped by rounding), or ``None`` if there is none."""
    two_pi = 2.0 * math.pi
    a = phi + two_pi * math.ceil((lo - phi) / two_pi)  # smallest >= lo
    if a - two_pi >= lo - _TOL:
        a -= two_pi
    if a > hi + _TOL:
        return None
    return min(max(a, lo), hi)


def encode_steps(problem, steps: np.ndarray) -> np.ndarray:
    """Decision vector of ``n`` planar steps ``steps[n, 2]`` (``dx, dy`` before clipping).

    Raises:
        RouteFitError: a step longer than ``r_max`` or with a heading outside the bounds.
    """
    n = problem.n_waypoints
    steps = np.asarray(steps, dtype=np.float64).reshape(n, 2)
    lo, hi = np.asarray(problem.lower), np.asarray(problem.upper)
    x = np.empty(3 * n)
    for i, (dx, dy) in enumerate(steps):
        r = math.hypot(dx, dy)
        if r > hi[3 * i] * (1 + 1e-12):
            msg = f"step {i + 1} has length {r:.6g} > r_max {hi[3 * i]:.6g}"
            raise RouteFitError(msg)
        if r == 0.0:
            phi = 0.5 * (lo[3 * i + 2] + hi[3 * i + 2])
        else:
            p = phi_in_bounds(math.atan2(dx, dy), lo[3 * i + 2], hi[3 * i + 2])
            if p is None:
                msg = (f"step {i + 1} needs compass heading {math.degrees(math.atan2(dx, dy)):.1f} deg, outside "
                       f"[{math.degrees(lo[3 * i + 2]):.1f}, {math.degrees(hi[3 * i + 2]):.1f}] deg")
                raise RouteFitError(msg)
            phi = p
        x[3 * i] = min(max(r, lo[3 * i]), hi[3 * i])
        x[3 * i + 1] = 0.0
        x[3 * i + 2] = phi
    return x


def fit_polyline(problem, route: np.ndarray) -> np.ndarray:
    """Decision vector whose decoded path runs along ``route[m, 2]`` (start ... goal), using all
    ``n`` waypoints.

    Raises:
        RouteFitError: the route does not start at the start, needs more than ``n`` waypoints with
            steps ``<= r_max``, or a heading outside the encoding's bounds.
    """
    n = problem.n_waypoints
    P = np.asarray(route, dtype=np.float64)[:, :2]
    if P.shape[0] < 2 or np.hypot(*(P[0] - problem.instance.start[:2])) > 1e-6:
        msg = "the route must be a polyline of at least 2 points starting at the start"
        raise RouteFitError(msg)
    r_max = float(problem.upper[0])
    seg = np.diff(P, axis=0)
    keep = np.hypot(seg[:, 0], seg[:, 1]) > 0
    P = np.vstack([P[:1], P[1:][keep]])
    seg = np.diff(P, axis=0)
    L = np.hypot(seg[:, 0], seg[:, 1])
    m = len(L)
    if m == 0:
        return encode_steps(problem, np.zeros((n, 2)))
    # pieces per segment; the last segment's final piece (to the goal) is unbounded
    k = np.array([max(1, math.ceil(L[j] / r_max - 1e-12)) for j in range(m - 1)] + [1], dtype=np.int64)
    if int(k.sum()) > n + 1:
        msg = f"the route needs {int(k.sum()) - 1} waypoints with steps <= r_max = {r_max:.4g}, the problem has {n}"
        raise RouteFitError(msg)
    while int(k.sum()) < n + 1:
        j = int(np.argmax(L / k))
        k[j] += 1
    steps = []
    for j in range(m):
        kk = int(k[j])
        if j < m - 1:
            steps += [seg[j] / kk] * kk
        else:  # inner pieces of the last segment are bounded by r_max; the rest goes to the goal
            piece = min(L[j] / kk, r_max)
            steps += [seg[j] / L[j] * piece] * (kk - 1)
    return encode_steps(problem, np.array(steps))
