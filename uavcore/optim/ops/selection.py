"""Survivor selection and population reduction kernels."""

from __future__ import annotations

import numba as nb
import numpy as np

from uavcore.optim.ops.archive import archive_truncate

__all__ = ["keep_best", "reduce_population", "replace_rows", "replace_worst", "select_leq"]


@nb.njit(cache=True)
def keep_best(X, f, NP, new_np):
    """Population reduction in place: keep the ``new_np`` best of ``X[:NP], f[:NP]`` (stable
    ranking, ties by index) in their original order -> ``new_np``."""
    if new_np >= NP:
        return NP
    order = np.argsort(f[:NP], kind="mergesort")
    keep = np.sort(order[:new_np])
    for j in range(new_np):
        i = keep[j]
        if i != j:
            X[j] = X[i]
            f[j] = f[i]
    return new_np


@nb.njit(cache=True, inline="always")
def replace_rows(X, f, U, fu, sel, m):
    """Survivor replacement: rows ``sel[:m]`` of ``X``/``f`` take the children ``U``/``fu``."""
    for q in range(m):
        i = sel[q]
        X[i] = U[i]
        f[i] = fu[i]


@nb.njit(cache=True)
def select_leq(P, fP, U, fU):
    """Replace in place every row whose trial is not worse (``fU <= fP``, ties replace);
    returns the number replaced."""
    n, d = P.shape
    ns = 0
    for i in range(n):
        if fU[i] <= fP[i]:
            fP[i] = fU[i]
            for k in range(d):
                P[i, k] = U[i, k]
            ns += 1
    return ns


@nb.njit(cache=True)
def replace_worst(P, fP, S, fS):
    """EA4eig's CMA-ES replacement: for each sample in turn, if it beats the current worst
    of ``P`` (the first worst in index order) it replaces it, in place. Returns the count."""
    n, d = P.shape
    ns = 0
    for j in range(S.shape[0]):
        w = 0
        for i in range(1, n):
            if fP[i] > fP[w]:
                w = i
        if fS[j] < fP[w]:
            fP[w] = fS[j]
            for k in range(d):
                P[w, k] = S[j, k]
            ns += 1
    return ns


@nb.njit(cache=True)
def reduce_population(rng, X, f, NP, new_np, A, hA, nA, new_cap):
    """LPSR step: keep the ``new_np`` best of ``X[:NP]`` (:func:`keep_best`) and truncate the
    archive ``A[:nA]`` at random to the new capacity ``new_cap`` -> ``(NP, nA, cap)``."""
    NP = keep_best(X, f, NP, new_np)
    nA = archive_truncate(rng, A, hA, nA, new_cap)
    return NP, nA, new_cap
