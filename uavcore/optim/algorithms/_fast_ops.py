"""Numba kernels of the per-generation steps of AGSK, APGSK-IMODE, EA4eig and EBOwithCMAR.

The cost kernel takes about a microsecond per evaluation, so a generation of a few dozen
rows leaves only some tens of microseconds for the algorithm (SPEC §7). These kernels fuse
what the algorithms do to every row of a generation into one call before and one call after
the evaluation; the Python loops of the algorithm modules keep the orchestration
(evaluation through the :class:`~uavcore.optim.base.Evaluator`, schedules, archives,
CMA-ES updates).

The operators are those of the reference codes, written once in :mod:`._gsk` and
:mod:`._de_ops` for behaviour (and documented there): the kernels reproduce their
distributions exactly, drawing from the run's :class:`numpy.random.Generator` (Numba
advances the same bit generator), so a seed still fixes a run, although the stream is
consumed in a different order than by the NumPy versions. A Generator argument costs a few
microseconds per call, so each kernel takes it once and draws everything it needs.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

__all__ = [
    "gsk_trials",
    "gsk_select",
    "imode_trials",
    "op_probs",
]


@nb.njit(cache=True, inline="always")
def _index(u, n):  # noqa: ANN001, ANN202
    """Uniform integer on ``range(n)`` (``n >= 1``) from the uniform ``u``, guarded against ``u = 1``."""
    return min(int(math.floor(u * n)), n - 1)


@nb.njit(cache=True, inline="always")
def _midpoint(v, parent, lo, hi):  # noqa: ANN001, ANN202
    if v < lo:
        return 0.5 * (parent + lo)
    if v > hi:
        return 0.5 * (parent + hi)
    return v


# --------------------------------------------------------------------------- GSK
@nb.njit(cache=True)
def gsk_trials(W, X, f, K, t, dj_fixed, kw, kf_pool, kr_pool, kf_fixed, lo, hi, p_top, p_bottom):  # noqa: ANN001, ANN201, PLR0913
    """The GSK trial vectors of the whole population (see :func:`._gsk.gsk_trial`).

    Per individual: the (KF, KR) pair by roulette on ``kw`` (:func:`._gsk.draw_pairs`),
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
        r3 = _index(w[1], n - 3)
        r3 += r3 >= e0
        r3 += r3 >= e1
        r3 += r3 >= e2
        s1 = order[_index(w[2], nt)]
        s2 = order[nt + _index(w[3], mid_end - nt)]
        s3 = order[mid_end + _index(w[4], n - mid_end)]
        j_worse = f[i] > f[r3]
        s_worse = f[i] > f[s2]
        # coordinate k: junior and taken w.p. (dj/D)·KR, senior and taken w.p. (1 - dj/D)·KR,
        # else the parent's - the reference's two independent masks, from one uniform
        dj = dj_fixed if dj_fixed >= 0.0 else math.ceil(d * (1.0 - t) ** K[i])
        pjk = dj / d * kr
        for k in range(d):
            x = X[i, k]
            u = w[5 + k]
            if u <= pjk:
                if j_worse:
                    v = x + kf * (X[r1, k] - X[r2, k] + X[r3, k] - x)
                else:
                    v = x + kf * (X[r1, k] - X[r2, k] + x - X[r3, k])
                x = _midpoint(v, X[i, k], lo[k], hi[k])
            elif u <= kr:
                if s_worse:
                    v = x + kf * (X[s1, k] - x + X[s2, k] - X[s3, k])
                else:
                    v = x + kf * (X[s1, k] - X[s2, k] + x - X[s3, k])
                x = _midpoint(v, X[i, k], lo[k], hi[k])
            U[i, k] = x
    return U, pair


@nb.njit(cache=True)
def gsk_select(X, f, U, fu, pair, kw, adapt):  # noqa: ANN001, ANN201
    """Strict-improvement selection in place (ties keep the parent) and, when ``adapt``,
    the KW update of :func:`._gsk.update_kw` in place: each pair's share of the total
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


# --------------------------------------------------------------------------- IMODE
@nb.njit(cache=True)
def imode_trials(rng, X, PA, M_F, M_CR, probs, blo, bhi, upper_bug):  # noqa: ANN001, ANN201, PLR0912, PLR0913, C901
    """IMODE's trial vectors of the (fitness-sorted) population, as
    ``APGSKIMODE._imode_step`` of the reference: parameters, operators, ``han_boun`` and the
    crossover in one pass.

    * per row a uniform memory slot ``s``; ``F ~ Cauchy(M_F[s], 0.1)`` redrawn while
      ``<= 0`` and capped at 1 (:func:`~uavcore.optim.common.sample_cauchy_f`); ``CR ~
      N(M_CR[s], 0.1)`` clipped to [0, 1], 0 for a terminal slot (-1)
      (:func:`~uavcore.optim.common.sample_normal_cr`); the CRs are sorted ascending and
      given to the sorted rows;
    * operator by :func:`._de_ops.assign_ops` on ``probs``: 0 current-to-φbest/1 with the
      archive ``x + F (x_φ25 - x + x_r1 - a_r2)``, 1 the same without archive (``x_r3``),
      2 ``F x_r1 + F (x_φ50 - x_r3)``; ``r1 != i`` from P, ``r2 != i, r1`` from ``PA`` (P
      then the archive), ``r3 != i, r1, r2`` from P (redrawn until distinct); φ25 / φ50
      uniform among the best ``max(round(0.25 NP), 1)`` / ``max(round(0.5 NP), 2)``;
    * :func:`._de_ops.han_boun` against ``blo``, ``bhi`` with the method drawn once per call
      (method 3: one uniform per call; ``upper_bug``: method 2 reflects upper violations
      with ``2 x_L - x``);
    * w.p. 0.3 binomial crossover (forced ``jrand``), else the non-cyclic exponential
      crossover of :func:`._de_ops.exponential_crossover`.

    Returns:
        ``(U [NP, D], F [NP], CR [NP], ops [NP])``.
    """
    n, d = X.shape
    na = PA.shape[0]
    H = M_F.shape[0]
    F = np.empty(n)
    CR = np.empty(n)
    ops = np.empty(n, dtype=np.int64)
    for i in range(n):
        s = _index(rng.random(), H)
        fi = M_F[s] + 0.1 * math.tan(math.pi * (rng.random() - 0.5))
        while fi <= 0.0:
            fi = M_F[s] + 0.1 * math.tan(math.pi * (rng.random() - 0.5))
        F[i] = min(fi, 1.0)
        mcr = M_CR[s]
        CR[i] = 0.0 if mcr == -1.0 else min(max(mcr + 0.1 * rng.standard_normal(), 0.0), 1.0)
    CR.sort()
    n_ops = probs.shape[0]
    for i in range(n):
        u = rng.random()
        c = 0.0
        op = 0
        for q in range(n_ops - 1):  # searchsorted(cumsum(probs[:-1]), u, side="left")
            c += probs[q]
            if c < u:
                op = q + 1
        ops[i] = op
    n25 = max(int(math.floor(0.25 * n + 0.5)), 1)
    n50 = max(int(math.floor(0.5 * n + 0.5)), 2)
    method = 1 + _index(rng.random(), 3)
    u3 = rng.random() if method == 3 else 0.0
    binomial = rng.random() < 0.3
    U = np.empty_like(X)
    v = np.empty(d)
    for i in range(n):
        r1 = _index(rng.random(), n)
        while r1 == i:
            r1 = _index(rng.random(), n)
        r2 = _index(rng.random(), na)
        while r2 == i or r2 == r1:
            r2 = _index(rng.random(), na)
        r3 = _index(rng.random(), n)
        while r3 == i or r3 == r1 or r3 == r2:
            r3 = _index(rng.random(), n)
        Fi = F[i]
        op = ops[i]
        if op == 0:
            pb = _index(rng.random(), n25)
            for k in range(d):
                v[k] = X[i, k] + Fi * (X[pb, k] - X[i, k] + X[r1, k] - PA[r2, k])
        elif op == 1:
            pb = _index(rng.random(), n25)
            for k in range(d):
                v[k] = X[i, k] + Fi * (X[pb, k] - X[i, k] + X[r1, k] - X[r3, k])
        else:
            pb = _index(rng.random(), n50)
            for k in range(d):
                v[k] = Fi * X[r1, k] + Fi * (X[pb, k] - X[r3, k])
        for k in range(d):  # han_boun
            lo, hi, p = blo[k], bhi[k], X[i, k]
            if v[k] < lo:
                if method == 1:
                    v[k] = 0.5 * (p + lo)
                elif method == 2:
                    v[k] = min(hi, max(lo, 2.0 * lo - p))
                else:
                    v[k] = lo + u3 * (hi - lo)
            elif v[k] > hi:
                if method == 1:
                    v[k] = 0.5 * (p + hi)
                elif method == 2:
                    v[k] = max(lo, min(hi, (2.0 * lo - p) if upper_bug else (2.0 * hi - p)))
                else:
                    v[k] = lo + u3 * (hi - lo)
        cr = CR[i]
        if binomial:
            jr = _index(rng.random(), d)
            for k in range(d):
                U[i, k] = v[k] if (k == jr or rng.random() < cr) else X[i, k]
        else:
            length = 1
            while length < d and rng.random() < cr:
                length += 1
            start = _index(rng.random(), d)
            for k in range(d):
                U[i, k] = v[k] if start <= k < start + length else X[i, k]
    return U, F, CR, ops


@nb.njit(cache=True)
def op_probs(probs, ops, f_old, f_new):  # noqa: ANN001, ANN201
    """IMODE's operator-probability update (:func:`._de_ops.update_op_probs`): each
    operator's mean relative improvement ``max(0, f - f') / |f|`` (non-finite -> 0),
    shares clipped to [0.1, 0.9]; equal shares unless every operator improved something."""
    k = probs.shape[0]
    s = np.zeros(k)
    cnt = np.zeros(k)
    for i in range(ops.shape[0]):
        gain = f_old[i] - f_new[i]
        den = abs(f_old[i])
        rel = gain / den if (gain > 0.0 and den > 0.0) else 0.0
        if not math.isfinite(rel):
            rel = 0.0
        s[ops[i]] += rel
        cnt[ops[i]] += 1.0
    tot = 0.0
    for j in range(k):
        s[j] = s[j] / cnt[j] if cnt[j] > 0 else 0.0
        if not s[j] > 0:
            return np.full(k, 1.0 / k)
        tot += s[j]
    out = np.empty(k)
    for j in range(k):
        out[j] = min(max(s[j] / tot, 0.1), 0.9)
    return out
