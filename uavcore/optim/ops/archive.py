"""The external archive of L-SHADE-type methods: add replaced parents (exact duplicates
dropped through a row hash), random truncation to the capacity."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from uavcore.optim.ops.indices import uniform_index

__all__ = ["archive_add", "archive_truncate", "row_hash"]


@nb.njit(cache=True, inline="always")
def row_hash(x):
    b = x.view(np.uint64)
    hsh = np.uint64(0)
    for j in range(b.shape[0]):
        m = (np.uint64(j + 1) * np.uint64(0x9E3779B97F4A7C15)) | np.uint64(1)
        hsh += b[j] * m
    return hsh


@nb.njit(cache=True)
def archive_truncate(rng, A, hA, nA, cap):
    """Drop ``nA - cap`` uniformly chosen rows of the archive ``A[:nA]`` (order kept) -> new size.

    The kept rows are a uniform random subset, as ``sort(permutation(nA)[:cap])`` in
    the NumPy ``Archive.resize`` oracle (``tests/optim_oracles.py``) (a partial Fisher-Yates over the removals).
    """
    if nA <= cap:
        return nA
    cap = max(cap, 0)
    n_rm = nA - cap
    idx = np.arange(nA)
    for t in range(n_rm):
        j = t + uniform_index(rng.random(), nA - t)
        idx[t], idx[j] = idx[j], idx[t]
    drop = np.zeros(nA, dtype=np.bool_)
    for t in range(n_rm):
        drop[idx[t]] = True
    m = 0
    for i in range(nA):
        if not drop[i]:
            if m != i:
                A[m] = A[i]
                hA[m] = hA[i]
            m += 1
    return m


@nb.njit(cache=True)
def archive_add(rng, A, hA, nA, cap, X, sel, nsel):
    """Append rows ``X[sel[:nsel]]`` to the archive ``A[:nA]`` (hashes ``hA``), skipping exact
    (bitwise) duplicates of rows already there or added before, then truncate at random to
    ``cap`` -> new size. Same semantics as the NumPy ``Archive.add`` oracle (``tests/optim_oracles.py``).

    ``A`` needs room for ``nA + nsel`` rows before the truncation.
    """
    D = A.shape[1]
    tsize = 1
    while tsize < 2 * (nA + nsel) + 2:
        tsize *= 2
    table = np.zeros(tsize, dtype=np.int64)  # row index + 1; 0 = empty
    mask = np.uint64(tsize - 1)
    for r in range(nA):
        s = hA[r] & mask
        while table[s] != 0:
            s = (s + np.uint64(1)) & mask
        table[s] = r + 1
    for q in range(nsel):
        x = X[sel[q]]
        hx = row_hash(x)
        s = hx & mask
        dup = False
        while table[s] != 0:
            r = table[s] - 1
            if hA[r] == hx:
                same = True
                for j in range(D):
                    if A[r, j] != x[j] or (A[r, j] == 0.0 and math.copysign(1.0, A[r, j]) != math.copysign(1.0, x[j])):
                        same = False
                        break
                if same:
                    dup = True
                    break
            s = (s + np.uint64(1)) & mask
        if dup:
            continue
        A[nA] = x
        hA[nA] = hx
        table[s] = nA + 1
        nA += 1
    return archive_truncate(rng, A, hA, nA, cap)
