"""Numba kernels of the ELA features (no orchestration here).

* :func:`nn_tour` - the greedy nearest-neighbour tour of the information-content features;
* :func:`ic_entropy` - entropy ``H(eps)`` and partial information ``M(eps)`` of the
  symbol sequences ``psi_eps`` for a whole grid of ``eps`` values.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["ic_entropy", "nn_tour"]


@njit(cache=True)
def _dist(X: np.ndarray, i: int, j: int) -> float:
    s = 0.0
    for c in range(X.shape[1]):
        t = X[i, c] - X[j, c]
        s += t * t
    return math.sqrt(s)


@njit(cache=True)
def nn_tour(X: np.ndarray, knn: np.ndarray, start: int, order: np.ndarray, steps: np.ndarray) -> None:
    """Greedy tour: from ``start`` always move to the nearest not yet visited point.

    The candidate lists ``knn[i]`` (indices sorted by distance, ``i`` itself included) are
    tried first; when all of them are visited the nearest unvisited point is found by a
    full scan (ties: lowest index). Equivalent to flacco's ``ic.sorting = "nn"``.

    Args:
        X: ``(n, d)`` sample.
        knn: ``(n, k)`` nearest-neighbour lists, nearest first.
        start: index of the first point.
        order: output ``(n,)``: the visiting order.
        steps: output ``(n - 1,)``: the distance of each move.
    """
    n = X.shape[0]
    visited = np.zeros(n, dtype=np.bool_)
    cur = start
    visited[cur] = True
    order[0] = cur
    for s in range(1, n):
        nxt = -1
        for c in range(knn.shape[1]):
            j = knn[cur, c]
            if not visited[j]:
                nxt = j
                break
        if nxt < 0:
            best = math.inf
            for j in range(n):
                if not visited[j]:
                    dj = _dist(X, cur, j)
                    if dj < best:
                        best = dj
                        nxt = j
        steps[s - 1] = _dist(X, cur, nxt)
        visited[nxt] = True
        order[s] = nxt
        cur = nxt


@njit(cache=True)
def ic_entropy(ratio: np.ndarray, eps: np.ndarray, H: np.ndarray, M: np.ndarray) -> None:
    """Information content ``H(eps)`` and partial information ``M(eps)`` (Muñoz et al. 2015).

    ``psi_eps[t] = 0`` if ``|ratio[t]| < eps`` else ``sign(ratio[t])``; ``H`` is the base-6
    entropy of the six unequal consecutive symbol pairs, ``M`` the number of sign changes
    between consecutive non-zero symbols divided by ``len(ratio) - 1``.

    Args:
        ratio: ``(m,)`` slopes ``diff(y) / step`` along the tour.
        eps: ``(e,)`` thresholds.
        H, M: outputs ``(e,)``.
    """
    m = ratio.shape[0]
    log6 = math.log(6.0)
    for k in range(eps.shape[0]):
        e = eps[k]
        counts = np.zeros(9, dtype=np.int64)  # (a + 1) * 3 + (b + 1)
        prev = 0
        last_nz = 0
        changes = 0
        for t in range(m):
            r = ratio[t]
            if abs(r) < e:
                s = 0
            elif r > 0:
                s = 1
            elif r < 0:
                s = -1
            else:
                s = 0
            if t > 0:
                counts[(prev + 1) * 3 + (s + 1)] += 1
            if s != 0:
                if last_nz != 0 and s != last_nz:
                    changes += 1
                last_nz = s
            prev = s
        h = 0.0
        npairs = m - 1
        if npairs > 0:
            for a in range(3):
                for b in range(3):
                    if a != b:
                        c = counts[a * 3 + b]
                        if c > 0:
                            p = c / npairs
                            h -= p * math.log(p) / log6
        H[k] = h
        M[k] = changes / (m - 1) if m > 1 else math.nan
