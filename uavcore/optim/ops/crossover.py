"""Crossover: binomial crossover with a forced ``jrand`` (with or without midpoint repair)
and EA4eig's crossover in an eigenbasis."""

from __future__ import annotations

import numba as nb
import numpy as np

from uavcore.optim.ops.bounds import midpoint
from uavcore.optim.ops.indices import uniform_index
from uavcore.optim.ops.linalg import matmul, matmul_nt

__all__ = ["repair_crossover"]


@nb.njit(cache=True)
def repair_crossover(rng, X, V, CR, lo, hi):
    """Midpoint repair of mutants ``V`` against ``X`` and binomial crossover with per-row ``CR``."""
    NP, D = X.shape
    U = np.empty_like(X)
    Uc = rng.random((NP, D))
    Uj = rng.random(NP)
    for i in range(NP):
        jr = uniform_index(Uj[i], D)
        for k in range(D):
            if k == jr or Uc[i, k] < CR[i]:
                U[i, k] = midpoint(V[i, k], X[i, k], lo[k], hi[k])
            else:
                U[i, k] = X[i, k]
    return U


@nb.njit(cache=True)
def binomial_rows(rng, X, V, CR):
    """EA4eig's binomial crossover (the reference's, no forced ``jrand``): ``V`` where ``U < CR``;
    a row where nothing was taken gets one random coordinate from ``V``."""
    n, d = X.shape
    U = np.empty_like(X)
    for i in range(n):
        took = False
        for k in range(d):
            if rng.random() < CR[i]:
                U[i, k] = V[i, k]
                took = True
            else:
                U[i, k] = X[i, k]
        if not took:
            k = uniform_index(rng.random(), d)
            U[i, k] = V[i, k]
    return U


@nb.njit(cache=True)
def eig_crossover(rng, P, V, CR, B):
    """:func:`binomial_rows` in the eigenbasis ``B`` (``u = B bin(B^T x, B^T v)``) when
    ``B`` is not empty, else in the coordinates."""
    if B.shape[0] == 0:
        return binomial_rows(rng, P, V, CR)
    return matmul_nt(binomial_rows(rng, matmul(P, B), matmul(V, B), CR), B)
