"""Bound handling of mutants: midpoint repair, IMODE's ``han_boun`` and EA4eig's ``zrcad``.

Midpoint repair (the L-SHADE family's ``boundConstraint``): a coordinate below ``lo``
becomes ``(parent + lo) / 2``, one above ``hi`` becomes ``(parent + hi) / 2``. IMODE's
``han_boun`` (midpoint, reflection of the parent, or a uniform reset) is :func:`han_boun`;
its reflection alone (:func:`reflect_parent`) is EBOwithCMAR's CMA bound handling.

Some reference codes hard-wire the CEC competitions' search box ``[-100, 100]^D`` into their
repair and feasibility checks (the ``cec_box`` reference bug); :func:`repair_box` is that box,
written once, for the algorithms that reproduce it.
"""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["CEC_BOX", "midpoint", "repair_box"]

CEC_BOX = 100.0
"""Half-width of the CEC competitions' box ``[-100, 100]^D`` (the ``cec_box`` reference bug)."""


def repair_box(lo: np.ndarray, hi: np.ndarray, cec_box: bool) -> tuple[np.ndarray, np.ndarray]:
    """The box a reference code repairs into and checks feasibility against: the problem's
    ``(lo, hi)``, or with ``cec_box`` the CEC box ``[-100, 100]^D`` its authors hard-wired
    (whatever the problem's bounds)."""
    if not cec_box:
        return lo, hi
    n = lo.shape[0]
    return np.full(n, -CEC_BOX), np.full(n, CEC_BOX)


@nb.njit(cache=True, inline="always")
def midpoint(v, parent, lo, hi):
    if v < lo:
        return 0.5 * (parent + lo)
    if v > hi:
        return 0.5 * (parent + hi)
    return v


@nb.njit(cache=True, inline="always")
def reflect_parent(v, parent, lo, hi, upper_bug):
    """``han_boun`` method 2: a coordinate below ``lo`` becomes ``2 lo - parent``, one above
    ``hi`` becomes ``2 hi - parent`` (``2 lo - parent`` with ``upper_bug``, the reference's
    formula), clipped into ``[lo, hi]``."""
    if v < lo:
        return min(hi, max(lo, 2.0 * lo - parent))
    if v > hi:
        return max(lo, min(hi, (2.0 * lo - parent) if upper_bug else (2.0 * hi - parent)))
    return v


@nb.njit(cache=True, inline="always")
def han_boun(v, parent, lo, hi, method, u3, upper_bug):
    """IMODE's ``han_boun`` of one coordinate: method 1 :func:`midpoint`, 2
    :func:`reflect_parent`, 3 reset to ``lo + u3 (hi - lo)`` (one ``u3`` per call)."""
    if method == 1:
        return midpoint(v, parent, lo, hi)
    if method == 2:
        return reflect_parent(v, parent, lo, hi, upper_bug)
    if v < lo or v > hi:
        return lo + u3 * (hi - lo)
    return v


@nb.njit(cache=True, inline="always")
def zrcad(y, a, b, modulo):
    """EA4eig's ``zrcad`` of one coordinate: the repeated reflection into ``[a, b]`` (closed
    form, the NumPy ``mirror`` oracle; in-box values are returned unchanged), or with ``modulo``
    Kůdela's modulo rewrite (the ``zrcad_modulo`` bug; NumPy oracle ``zrcad_kudela``)."""
    if a <= y <= b:
        return y
    if not modulo:
        w = b - a
        t = (y - a) % (2.0 * w)
        return a + (t if t <= w else 2.0 * w - t)
    if y > b:
        if b != 0.0:
            y = y % (1.5 * b) + 1.5 * b
    elif a != 0.0:
        y = y % (1.5 * a) + 1.5 * a
    a2 = -1.0 if a == 0.0 else a
    b2 = 1.0 if b == 0.0 else b
    for _ in range(1000):
        if y > b2:
            y = 2.0 * b2 - y
        elif y < a2:
            y = 2.0 * a2 - y
        else:
            break
    return y


@nb.njit(cache=True)
def zrcad_rows(U, lo, hi, modulo):
    n, d = U.shape
    for i in range(n):
        for k in range(d):
            U[i, k] = zrcad(U[i, k], lo[k], hi[k], modulo)
