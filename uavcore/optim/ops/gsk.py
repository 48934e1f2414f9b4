"""Gaining-sharing knowledge (GSK) kernels shared by AGSK and APGSK-IMODE.

Behaviour follows Kůdela's ``alg_AGSK.m`` / ``alg_APGSK_IMODE.m`` (Mohamed, Hadi & Mohamed,
CEC2020/2021): the junior and senior trial vectors, the coordinate mask and the adaptation of
the (KF, KR) pair probabilities ``KW``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from uavcore.optim.ops.bounds import midpoint
from uavcore.optim.ops.indices import uniform_index
from uavcore.optim.ops.rng import generator_from_handle

__all__ = ["KF_POOL", "KR_POOL", "KW_INIT", "gsk_select", "gsk_trials", "gsk_trials_h"]


KF_POOL = np.array([0.1, 1.0, 0.5, 1.0])


KR_POOL = np.array([0.2, 0.1, 0.9, 0.9])


KW_INIT = np.array([0.85, 0.05, 0.05, 0.05])


@nb.njit(cache=True)
def gsk_trials(W, X, f, K, t, dj_fixed, kw, kf_pool, kr_pool, kf_fixed, lo, hi, p_top, p_bottom):
    """The GSK trial vectors of the whole population.

    Per individual: the (KF, KR) pair by roulette on ``kw``,
    KF replaced by ``kf_fixed`` unless it is NaN (APGSK's ``kf_minus`` bug); junior partners
    (nearest better / worse in the stable ranking, ranks 2 and 3 for the best, the two
    before it for the worst, and ``R3`` uniform and distinct from ``i``, ``R1``, ``R2``);
    senior partners from the best ``round(p_top·NP)``, the middle and the worst
    ``round(p_bottom·NP)`` ranks (MATLAB rounding, each group at least 1); junior trial
    ``x + KF (x_R1 - x_R2 ± (x_R3 - x))`` (``+`` when ``f_i > f_R3``), senior trial
    ``x + KF (x_S1 - x_S2 ± (x_S2 - x_S3) ...)`` as the reference; midpoint repair against
    ``x``; coordinate ``k`` is junior w.p. ``dj_i / D``, else senior, and takes the trial
    value w.p. ``KR`` (``U <= KR``), else keeps ``x``.

    The kernel consumes a fixed number of uniforms, drawn by the caller in one block
    ``W = rng.random((NP, D + 5))`` (cheaper than handing the Generator to Numba at the
    small populations of the late generations): per row the pair, ``R3`` (uniform among the
    ``NP - 3`` allowed indices, which is the distribution of the reference's redraw loop),
    ``S1``, ``S2``, ``S3`` and one uniform per coordinate.

    Args:
        W: uniforms ``[NP, D + 5]``.
        X, f: population ``[NP, D]`` (NP >= 4) and costs.
        K, t, dj_fixed: the number of junior dimensions: ``dj_fixed`` for every individual
            when it is ``>= 0`` (APGSK), else AGSK's ``ceil(D (1 - t)^K_i)`` with the
            knowledge rates ``K [NP]`` and the budget fraction ``t``.
        kw, kf_pool, kr_pool: pair probabilities and the (KF, KR) pools.
        kf_fixed: KF for every individual, or NaN to use the pairs' KF.
        lo, hi: bounds of the midpoint repair.
        p_top, p_bottom: senior split.

    Returns:
        ``(U [NP, D], pair [NP])``.
    """
    n, d = X.shape
    m = kw.shape[0]
    order = np.argsort(f, kind="mergesort")
    rank = np.empty(n, dtype=np.int64)
    for r in range(n):
        rank[order[r]] = r
    c = np.cumsum(kw / kw.sum())
    nt = min(max(int(math.floor(p_top * n + 0.5)), 1), n - 2)
    mid_end = min(max(int(math.floor((1.0 - p_bottom) * n + 0.5)), nt + 1), n - 1)
    U = np.empty_like(X)
    pair = np.empty(n, dtype=np.int64)
    for i in range(n):
        w = W[i]
        p = 0
        while p < m and c[p] <= w[0]:  # searchsorted(c, u, side="right")
            p += 1
        p = min(p, m - 1)
        pair[i] = p
        kf = kf_pool[p] if math.isnan(kf_fixed) else kf_fixed
        kr = kr_pool[p]
        ri = rank[i]
        if ri == 0:
            a, b = 1, 2
        elif ri == n - 1:
            a, b = n - 3, n - 2
        else:
            a, b = ri - 1, ri + 1
        r1, r2 = order[a], order[b]
        # r3 uniform on range(n) minus {i, r1, r2} (three distinct indices): a rank among the
        # n - 3 allowed ones, shifted past the sorted excluded indices
        e0, e1, e2 = i, r1, r2
        if e0 > e1:
            e0, e1 = e1, e0
        if e1 > e2:
            e1, e2 = e2, e1
        if e0 > e1:
            e0, e1 = e1, e0
        r3 = uniform_index(w[1], n - 3)
        r3 += r3 >= e0
        r3 += r3 >= e1
        r3 += r3 >= e2
        s1 = order[uniform_index(w[2], nt)]
        s2 = order[nt + uniform_index(w[3], mid_end - nt)]
        s3 = order[mid_end + uniform_index(w[4], n - mid_end)]
        j_worse = f[i] > f[r3]
        s_worse = f[i] > f[s2]
        # coordinate k: junior and taken w.p. (dj/D)·KR, senior and taken w.p. (1 - dj/D)·KR,
        # else the parent's - the reference's two independent masks, from one uniform
        dj = dj_fixed if dj_fixed >= 0.0 else math.ceil(d * (1.0 - t) ** K[i])
        pjk = dj / d * kr
        # both trial values are computed and one is selected without branching on u (the
        # branches were unpredictable and cost more than the arithmetic)
        sj = 1.0 if j_worse else -1.0
        ss = 1.0 if s_worse else -1.0
        for k in range(d):
            x = X[i, k]
            u = w[5 + k]
            # junior: x + KF (x_R1 - x_R2 + x_R3 - x) if f > f_R3, else x + KF (x_R1 - x_R2 + x - x_R3)
            vj = x + kf * (X[r1, k] - X[r2, k] + sj * (X[r3, k] - x))
            # senior: x + KF (x_S1 - x + x_S2 - x_S3) if f > f_S2, else x + KF (x_S1 - x_S2 + x - x_S3)
            vs = x + kf * (X[s1, k] - X[s3, k] + ss * (X[s2, k] - x))
            vj = midpoint(vj, x, lo[k], hi[k])
            vs = midpoint(vs, x, lo[k], hi[k])
            x = vj if u <= pjk else (vs if u <= kr else x)
            U[i, k] = x
    return U, pair


@nb.njit(cache=True)
def gsk_trials_h(h, X, f, K, t, dj_fixed, kw, kf_pool, kr_pool, kf_fixed, lo, hi, p_top, p_bottom):
    """:func:`gsk_trials` with the uniforms ``W`` drawn inside from the run's generator
    handle ``h`` (saves a NumPy call per generation)."""
    rng = generator_from_handle(h)
    W = rng.random((X.shape[0], X.shape[1] + 5))
    return gsk_trials(W, X, f, K, t, dj_fixed, kw, kf_pool, kr_pool, kf_fixed, lo, hi, p_top, p_bottom)


@nb.njit(cache=True)
def gsk_select(X, f, U, fu, pair, kw, adapt):
    """Strict-improvement selection in place (ties keep the parent) and, when ``adapt``,
    the KW update of ``update_kw`` (NumPy oracle in ``tests/optim_oracles.py``) in place: each pair's share of the total
    improvement (non-finite gains count 0), all but the last largest floored at 0.05 and
    the largest getting the rest, equal shares when nothing improved; ``KW = 0.95 KW + 0.05
    Imp``, normalised. Returns the number of replaced individuals."""
    n, d = X.shape
    m = kw.shape[0]
    imp = np.zeros(m)
    nb_ = 0
    for i in range(n):
        if fu[i] < f[i]:
            g = f[i] - fu[i]
            if math.isfinite(g):
                imp[pair[i]] += g
            f[i] = fu[i]
            for k in range(d):
                X[i, k] = U[i, k]
            nb_ += 1
    if adapt:
        tot = imp.sum()
        if not tot > 0:
            for q in range(m):
                imp[q] = 1.0 / m
        else:
            top = 0
            for q in range(m):
                imp[q] /= tot
                if imp[q] >= imp[top]:
                    top = q  # the last maximum (MATLAB's stable sort)
            rest = 0.0
            for q in range(m):
                if q != top:
                    imp[q] = max(imp[q], 0.05)
                    rest += imp[q]
            imp[top] = 1.0 - rest
        s = 0.0
        for q in range(m):
            kw[q] = 0.95 * kw[q] + 0.05 * imp[q]
            s += kw[q]
        for q in range(m):
            kw[q] /= s
    return nb_
