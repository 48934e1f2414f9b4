"""Index draws: a uniform index from a uniform number, and distinct redraws.

Index draws follow the reference codes (``Gen_R`` / ``gnR1R2``): uniform, redrawn until
distinct from the individual and the earlier picks.
"""

from __future__ import annotations

import math

import numba as nb

__all__ = ["distinct_from", "uniform_index"]


@nb.njit(cache=True, inline="always")
def uniform_index(u, n):
    """``floor(u * n)`` as MATLAB's ``floor(rand * n) + 1`` (0-based), guarded against u = 1."""
    return min(int(math.floor(u * n)), n - 1)


@nb.njit(cache=True, inline="always")
def distinct_from_u(u, rng, n, i, a, b, c):
    """Uniform on ``range(n)`` from the uniform ``u``, redrawn from ``rng`` until it differs
    from ``i``, ``a``, ``b``, ``c`` (pass -1 for an unused exclusion)."""
    r = uniform_index(u, n)
    while r == i or r == a or r == b or r == c:
        r = uniform_index(rng.random(), n)
    return r


@nb.njit(cache=True, inline="always")
def distinct_from(rng, n, i, a, b, c):
    """:func:`distinct_from_u` with a fresh uniform from ``rng``."""
    return distinct_from_u(rng.random(), rng, n, i, a, b, c)
