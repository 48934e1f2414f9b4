"""DE mutation + repair + crossover kernels shared by several optimizers: DE/rand/1/bin and
current-to-pbest/1/bin with archive (L-SHADE, ELSHADE-SPACMA)."""

from __future__ import annotations

import numba as nb
import numpy as np

from uavcore.optim.ops.bounds import midpoint
from uavcore.optim.ops.indices import distinct_from_u, uniform_index

__all__ = ["current_to_pbest_bin", "de_rand1_bin"]


@nb.njit(cache=True)
def de_rand1_bin(rng, X, F, CR, lo, hi):
    """DE/rand/1/bin trial vectors: ``r1, r2, r3`` distinct and ``!= i``; ``v = x_r1 + F (x_r2 -
    x_r3)``; midpoint repair against ``x_i``; binomial crossover with ``CR`` -> ``U[NP, D]``.

    The uniforms are drawn in bulk (one ``(NP, D)`` block for the crossover, one ``(NP, 4)``
    block for the indices and ``jrand``); a colliding index is redrawn until distinct.
    """
    NP, D = X.shape
    U = np.empty_like(X)
    Uc = rng.random((NP, D))
    Ui = rng.random((NP, 4))
    for i in range(NP):
        r1 = distinct_from_u(Ui[i, 0], rng, NP, i, -1, -1, -1)
        r2 = distinct_from_u(Ui[i, 1], rng, NP, i, r1, -1, -1)
        r3 = distinct_from_u(Ui[i, 2], rng, NP, i, r1, r2, -1)
        jr = uniform_index(Ui[i, 3], D)
        for k in range(D):
            if k == jr or Uc[i, k] < CR:
                v = X[r1, k] + F * (X[r2, k] - X[r3, k])
                U[i, k] = midpoint(v, X[i, k], lo[k], hi[k])
            else:
                U[i, k] = X[i, k]
    return U


@nb.njit(cache=True)
def current_to_pbest_bin(rng, X, popAll, order, pnp, F, CR, lo, hi, V, given):
    """current-to-pbest/1 with archive, midpoint repair and binomial crossover -> ``U[NP, D]``.

    Row ``i`` with ``given[i]`` uses the supplied mutant ``V[i]`` instead (e.g. a CMA-ES
    sample in LSHADE-SPACMA); it is repaired and crossed over the same way. Otherwise
    ``v = x_i + F_i (x_pbest - x_i + x_r1 - a_r2)`` with ``r1 != i`` from P, ``r2 != i, r1``
    from P ∪ A (``popAll``), and pbest uniform among the ``pnp`` best (``order``).
    Uniforms are drawn in bulk as in :func:`de_rand1_bin`.
    """
    U = np.empty_like(X)
    n = popAll.shape[0]
    current_to_pbest_into(rng, X, X.shape[0], popAll, n, popAll[n:], order, pnp, F, CR, lo, hi, V, given, U)
    return U


@nb.njit(cache=True)
def current_to_pbest_into(rng, X, NP, Q1, n1, Q2, order, pnp, F, CR, lo, hi, V, given, U):
    """:func:`current_to_pbest_bin` on ``X[:NP]`` into ``U[:NP]``, with P ∪ A given as two
    buffers without concatenating them: row ``r`` of P ∪ A is ``Q1[r]`` for ``r < n1``, else
    ``Q2[r - n1]``; its size is ``n1 + len(Q2)`` (pass a ``Q2[:nA]`` view)."""
    D = X.shape[1]
    NA = n1 + Q2.shape[0]
    v = np.empty(D)
    Uc = rng.random((NP, D))
    Ui = rng.random((NP, 4))
    for i in range(NP):
        if given[i]:
            for k in range(D):
                v[k] = V[i, k]
        else:
            r1 = distinct_from_u(Ui[i, 0], rng, NP, i, -1, -1, -1)
            r2 = distinct_from_u(Ui[i, 1], rng, NA, i, r1, -1, -1)
            pb = order[uniform_index(Ui[i, 2], pnp)]
            Fi = F[i]
            if r2 < n1:
                for k in range(D):
                    v[k] = X[i, k] + Fi * (X[pb, k] - X[i, k] + X[r1, k] - Q1[r2, k])
            else:
                for k in range(D):
                    v[k] = X[i, k] + Fi * (X[pb, k] - X[i, k] + X[r1, k] - Q2[r2 - n1, k])
        jr = uniform_index(Ui[i, 3], D)
        cr = CR[i]
        for k in range(D):
            if k == jr or Uc[i, k] < cr:
                U[i, k] = midpoint(v[k], X[i, k], lo[k], hi[k])
            else:
                U[i, k] = X[i, k]
