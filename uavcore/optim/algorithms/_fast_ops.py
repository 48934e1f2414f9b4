"""Numba kernels of the per-generation steps of AGSK, APGSK-IMODE, EA4eig and EBOwithCMAR.

The cost kernel takes about a microsecond per evaluation, so a generation of a few dozen
rows leaves only some tens of microseconds for the algorithm (SPEC §7). These kernels fuse
what the algorithms do to every row of a generation into one call before and one call after
the evaluation; the Python loops of the algorithm modules keep the orchestration
(evaluation through the :class:`~uavcore.optim.evaluator.Evaluator`, schedules, archives,
CMA-ES updates).

The operators are those of the reference codes, written once in :mod:`._gsk` and
:mod:`._de_ops` for behaviour (and documented there): the kernels reproduce their
distributions exactly, drawing from the run's :class:`numpy.random.Generator` (Numba
advances the same bit generator), so a seed still fixes a run, although the stream is
consumed in a different order than by the NumPy versions. Handing a Generator to Numba costs
several microseconds per call, so the kernels that draw take the run's
:func:`~uavcore.optim._pop_kernels.generator_handle` ``h`` instead (read once per run; the
draws advance the run's own bit generator), and the GSK kernel takes a block of uniforms.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from uavcore.optim._pop_kernels import (
    _handle_generator,
    _lehmer,
    archive_add,
    archive_truncate,
    memory_update,
    replace_rows,
)
from uavcore.optim._pop_kernels import _repair as _midpoint  # midpoint repair, written once

__all__ = [
    "gsk_trials",
    "gsk_trials_h",
    "gsk_select",
    "imode_trials",
    "op_probs",
    "imode_select",
    "ebo_select",
    "ea_jso_select",
]


@nb.njit(cache=True, inline="always")
def _index(u, n):  # noqa: ANN001, ANN202
    """Uniform integer on ``range(n)`` (``n >= 1``) from the uniform ``u``, guarded against ``u = 1``."""
    return min(int(math.floor(u * n)), n - 1)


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
            vj = _midpoint(vj, x, lo[k], hi[k])
            vs = _midpoint(vs, x, lo[k], hi[k])
            x = vj if u <= pjk else (vs if u <= kr else x)
            U[i, k] = x
    return U, pair


@nb.njit(cache=True)
def gsk_trials_h(h, X, f, K, t, dj_fixed, kw, kf_pool, kr_pool, kf_fixed, lo, hi, p_top, p_bottom):  # noqa: ANN001, ANN201, PLR0913
    """:func:`gsk_trials` with the uniforms ``W`` drawn inside from the run's generator
    handle ``h`` (saves a NumPy call per generation)."""
    rng = _handle_generator(h)
    W = rng.random((X.shape[0], X.shape[1] + 5))
    return gsk_trials(W, X, f, K, t, dj_fixed, kw, kf_pool, kr_pool, kf_fixed, lo, hi, p_top, p_bottom)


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
def imode_trials(h, X, A, M_F, M_CR, probs, blo, bhi, upper_bug):  # noqa: ANN001, ANN201, PLR0912, PLR0913, C901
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
      2 ``F x_r1 + F (x_φ50 - x_r3)``; ``r1 != i`` from P, ``r2 != i, r1`` from P then the
      archive ``A``, ``r3 != i, r1, r2`` from P (redrawn until distinct); φ25 / φ50
      uniform among the best ``max(round(0.25 NP), 1)`` / ``max(round(0.5 NP), 2)``;
    * :func:`._de_ops.han_boun` against ``blo``, ``bhi`` with the method drawn once per call
      (method 3: one uniform per call; ``upper_bug``: method 2 reflects upper violations
      with ``2 x_L - x``);
    * w.p. 0.3 binomial crossover (forced ``jrand``), else the non-cyclic exponential
      crossover of :func:`._de_ops.exponential_crossover`.

    Returns:
        ``(U [NP, D], F [NP], CR [NP], ops [NP])``.
    """
    rng = _handle_generator(h)
    n, d = X.shape
    na = n + A.shape[0]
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
                a2 = X[r2, k] if r2 < n else A[r2 - n, k]
                v[k] = X[i, k] + Fi * (X[pb, k] - X[i, k] + X[r1, k] - a2)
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
def imode_select(h, X, f, U, fu, F, CR, A, hA, nA, cap, M_F, M_CR, k, use_archive):  # noqa: ANN001, ANN201, PLR0913
    """IMODE's bookkeeping after the evaluation, in place: the parents replaced by strictly
    better children go to the archive ``A[:nA]`` (hashes ``hA``; exact duplicates dropped,
    random truncation to ``cap``, :func:`~uavcore.optim._pop_kernels.archive_add`) when
    ``use_archive``; the memory slot ``k`` gets the weighted Lehmer means of the successful
    F and CR (:func:`~uavcore.optim._pop_kernels.memory_update`, SHADE's terminal CR), or
    0.2 / 0.2 without advancing when nothing improved; then the replacement (ties keep the
    parent). Returns ``(nA, k)``."""
    rng = _handle_generator(h)
    n, d = X.shape
    sel = np.empty(n, dtype=np.int64)
    S_F = np.empty(n)
    S_CR = np.empty(n)
    W = np.empty(n)
    m = 0
    for i in range(n):
        if fu[i] < f[i]:
            sel[m], S_F[m], S_CR[m], W[m] = i, F[i], CR[i], abs(f[i] - fu[i])
            m += 1
    if m > 0:
        if use_archive and cap > 0:
            nA = archive_add(rng, A, hA, nA, cap, X, sel, m)
        k = memory_update(M_F, M_CR, k, S_F, S_CR, W, m)
    else:
        M_F[k] = 0.2
        M_CR[k] = 0.2
    replace_rows(X, f, U, fu, sel, m)
    return nA, k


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


# --------------------------------------------------------------------------- EA4eig
@nb.njit(cache=True, inline="always")
def _zrcad(y, a, b, modulo):  # noqa: ANN001, ANN202
    """EA4eig's ``zrcad`` of one coordinate: the repeated reflection into ``[a, b]`` (closed
    form, :func:`..ea4eig.mirror`; in-box values are returned unchanged), or with ``modulo``
    Kůdela's modulo rewrite (:func:`..ea4eig.zrcad_kudela`, the ``zrcad_modulo`` bug)."""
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
def _bin_one_rows(rng, X, V, CR):  # noqa: ANN001, ANN202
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
            k = _index(rng.random(), d)
            U[i, k] = V[i, k]
    return U


@nb.njit(cache=True)
def _ea_crossover(rng, P, V, CR, B):  # noqa: ANN001, ANN202
    """:func:`_bin_one_rows` in the eigenbasis ``B`` (``u = B bin(B^T x, B^T v)``) when
    ``B`` is not empty, else in the coordinates."""
    if B.shape[0] == 0:
        return _bin_one_rows(rng, P, V, CR)
    return _bin_one_rows(rng, P @ B, V @ B, CR) @ B.T


@nb.njit(cache=True)
def _zrcad_rows(U, lo, hi, modulo):  # noqa: ANN001, ANN202
    n, d = U.shape
    for i in range(n):
        for k in range(d):
            U[i, k] = _zrcad(U[i, k], lo[k], hi[k], modulo)


@nb.njit(cache=True, inline="always")
def _distinct(rng, n, i, a, b, c):  # noqa: ANN001, ANN202
    """Uniform on ``range(n)``, redrawn until it differs from ``i``, ``a``, ``b``, ``c``."""
    r = _index(rng.random(), n)
    while r == i or r == a or r == b or r == c:
        r = _index(rng.random(), n)
    return r


@nb.njit(cache=True)
def eig_basis(P, order, nb_):  # noqa: ANN001, ANN201
    """EA4eig's eigenbasis: eigenvectors (columns) of the sample covariance (``ddof = 1``) of
    the best ``nb_`` rows ``P[order[:nb_]]``, symmetrised; an empty ``(0, 0)`` array when the
    covariance is not finite (the generation then uses the ordinary crossover)."""
    d = P.shape[1]
    if d == 1:
        return np.ones((1, 1))
    m = np.zeros(d)
    for r in range(nb_):
        for k in range(d):
            m[k] += P[order[r], k]
    m /= nb_
    C = np.zeros((d, d))
    for r in range(nb_):
        x = P[order[r]]
        for a in range(d):
            da = x[a] - m[a]
            for b in range(a, d):
                C[a, b] += da * (x[b] - m[b])
    for a in range(d):
        for b in range(a, d):
            C[a, b] /= nb_ - 1
            C[b, a] = C[a, b]
            if not math.isfinite(C[a, b]):
                return np.empty((0, 0))
    _, B = np.linalg.eigh(C)
    return np.ascontiguousarray(B)


@nb.njit(cache=True)
def ea_cobide_trials(h, P, CBF, CBCR, B, lo, hi, modulo):  # noqa: ANN001, ANN201
    """CoBiDE's trials: DE/rand/1 with the individual ``F`` (``r1, r2, r3`` distinct and
    ``!= i``), ``zrcad`` of the mutant, EA4eig's crossover with the individual CR (in the
    eigenbasis ``B`` unless empty), ``zrcad`` of the trial."""
    rng = _handle_generator(h)
    n, d = P.shape
    V = np.empty_like(P)
    for i in range(n):
        r1 = _distinct(rng, n, i, -1, -1, -1)
        r2 = _distinct(rng, n, i, r1, -1, -1)
        r3 = _distinct(rng, n, i, r1, r2, -1)
        for k in range(d):
            V[i, k] = _zrcad(P[r1, k] + CBF[i] * (P[r2, k] - P[r3, k]), lo[k], hi[k], modulo)
    U = _ea_crossover(rng, P, V, CBCR, B)
    _zrcad_rows(U, lo, hi, modulo)
    return U


@nb.njit(cache=True)
def ea_cobide_select(h, P, fP, U, fU, CBF, CBCR):  # noqa: ANN001, ANN201
    """CoBiDE's selection in place (ties replace) and new parameters for each failed
    individual: ``F ~ Cauchy(0.65 or 1, 0.1)`` redrawn while negative, capped at 1, ``CR ~
    Cauchy(0.1 or 0.95, 0.1)`` clipped to [0, 1] (each location w.p. 0.5). Returns the
    number of successes."""
    rng = _handle_generator(h)
    n, d = P.shape
    ns = 0
    for i in range(n):
        if fU[i] <= fP[i]:
            fP[i] = fU[i]
            for k in range(d):
                P[i, k] = U[i, k]
            ns += 1
        else:
            fl = 0.65 if rng.random() < 0.5 else 1.0
            crl = 0.1 if rng.random() < 0.5 else 0.95
            fi = fl + 0.1 * math.tan(math.pi * (rng.random() - 0.5))
            while fi < 0.0:
                fi = fl + 0.1 * math.tan(math.pi * (rng.random() - 0.5))
            CBF[i] = min(fi, 1.0)
            CBCR[i] = min(max(crl + 0.1 * math.tan(math.pi * (rng.random() - 0.5)), 0.0), 1.0)
    return ns


@nb.njit(cache=True)
def ea_ide_trials(h, P, CBCR, B, lo, hi, modulo, ps, stage2):  # noqa: ANN001, ANN201, PLR0913
    """IDE's trials on the fitness-sorted ``P`` (see the EA4eig module docstring): ``o, r1,
    r2, r3`` distinct and ``!= i`` (``o = i`` in stage 1); an inferior ``r1`` (both ``o`` and
    ``r1`` beyond the superior ranks ``floor(ps N)``) redrawn among the first
    ``floor(ps N) - 1`` ranks; ``x_r3`` perturbed coordinate-wise w.p. ``0.1 ps``;
    ``Fo ~ N((o+1)/N, 0.1)`` redrawn into (0, 1]; the base is ``x_o`` or, in stage 2 w.p.
    0.5, the own vector; ``v = base + Fo (x_r1 - x_o) + Fo (x_r2 - x̃_r3)``. With an
    eigenbasis: EA4eig's eigen crossover with CoBiDE's CR and ``zrcad``; otherwise binomial
    crossover (forced ``jrand``) with ``CR ~ N((i+1)/N, 0.1)`` redrawn into [0, 1] and a
    random reset of out-of-box coordinates."""
    rng = _handle_generator(h)
    n, d = P.shape
    high = int(math.floor(ps * n))
    pd = 0.1 * ps
    V = np.empty_like(P)
    for i in range(n):
        ro = _distinct(rng, n, i, -1, -1, -1)
        r1 = _distinct(rng, n, i, ro, -1, -1)
        r2 = _distinct(rng, n, i, ro, r1, -1)
        r3 = _distinct(rng, n, i, ro, r1, r2)
        o = ro if stage2 else i
        if o + 1 > high and r1 + 1 > high:
            r1 = _index(rng.random(), high - 1) if high - 1 > 0 else 0
        mu = (o + 1) / n
        fo = mu + 0.1 * rng.standard_normal()
        while not (0.0 < fo <= 1.0):
            fo = mu + 0.1 * rng.standard_normal()
        base = i if (stage2 and rng.random() < 0.5) else o
        for k in range(d):
            x3 = P[r3, k]
            if rng.random() < pd:
                x3 = lo[k] + rng.random() * (hi[k] - lo[k])
            V[i, k] = P[base, k] + fo * (P[r1, k] - P[o, k]) + fo * (P[r2, k] - x3)
    if B.shape[0] != 0:
        U = _ea_crossover(rng, P, V, CBCR, B)
        _zrcad_rows(U, lo, hi, modulo)
        return U
    U = np.empty_like(P)
    for i in range(n):
        mu = (i + 1) / n
        cr = mu + 0.1 * rng.standard_normal()
        while not (0.0 <= cr <= 1.0):
            cr = mu + 0.1 * rng.standard_normal()
        jr = _index(rng.random(), d)
        for k in range(d):
            u = V[i, k] if (k == jr or rng.random() < cr) else P[i, k]
            if u < lo[k] or u > hi[k]:
                u = lo[k] + rng.random() * (hi[k] - lo[k])
            U[i, k] = u
    return U


@nb.njit(cache=True)
def ea_jso_trials(h, P, A, order, M_F, M_CR, t, CBCR, B, lo, hi, modulo, eig_unbounded):  # noqa: ANN001, ANN201, PLR0913
    """jSO's trials (see the EA4eig module docstring): a uniform memory slot; ``CR ~
    N(M_CR, √0.1)`` clipped to [0, 1] (0 for a terminal slot), floored at 0.7 before 25 % and
    0.6 before 50 % of the budget; ``F ~ Cauchy(M_F, 0.1)`` redrawn while ``<= 0``, capped at
    1, and at 0.7 before 60 %; weighted ``Fw = F·(0.7, 0.8 or 1.2)``; p-best among the best
    ``max(2, ceil((0.25 - 0.125 t) N))``; ``r1 != i`` from P, ``r2 != i, r1`` from P then the
    archive ``A``; ``v = x + Fw (x_pb - x) + F (x_r1 - a_r2)``; with an eigenbasis EA4eig's
    eigen crossover with CoBiDE's CR (``zrcad`` unless ``eig_unbounded``), else the crossover
    with CR and ``zrcad``. Returns ``(U, F, CR)``."""
    rng = _handle_generator(h)
    n, d = P.shape
    na = A.shape[0]
    H = M_F.shape[0]
    F = np.empty(n)
    CR = np.empty(n)
    sq = math.sqrt(0.1)
    wf = 0.7 if t < 0.2 else (0.8 if t < 0.4 else 1.2)
    n_pb = min(max(2, int(math.ceil((0.25 - 0.125 * t) * n))), n)
    V = np.empty_like(P)
    for i in range(n):
        s = _index(rng.random(), H)
        mcr = M_CR[s]
        cr = 0.0 if mcr == -1.0 else min(max(mcr + sq * rng.standard_normal(), 0.0), 1.0)
        if t < 0.25:
            cr = max(cr, 0.7)
        elif t < 0.5:
            cr = max(cr, 0.6)
        CR[i] = cr
        fi = M_F[s] + 0.1 * math.tan(math.pi * (rng.random() - 0.5))
        while fi <= 0.0:
            fi = M_F[s] + 0.1 * math.tan(math.pi * (rng.random() - 0.5))
        fi = min(fi, 1.0)
        if t < 0.6:
            fi = min(fi, 0.7)
        F[i] = fi
        pb = order[_index(rng.random(), n_pb)]
        r1 = _distinct(rng, n, i, -1, -1, -1)
        r2 = _distinct(rng, n + na, i, r1, -1, -1)
        for k in range(d):
            a2 = P[r2, k] if r2 < n else A[r2 - n, k]
            V[i, k] = P[i, k] + wf * fi * (P[pb, k] - P[i, k]) + fi * (P[r1, k] - a2)
    if B.shape[0] != 0:
        U = _ea_crossover(rng, P, V, CBCR, B)
        if not eig_unbounded:
            _zrcad_rows(U, lo, hi, modulo)
    else:
        U = _bin_one_rows(rng, P, V, CR)
        _zrcad_rows(U, lo, hi, modulo)
    return U, F, CR


@nb.njit(cache=True)
def ea_jso_select(h, P, fP, U, fU, F, CR, A, hA, nA, cap, M_F, M_CR, k, n_cycled):  # noqa: ANN001, ANN201, PLR0913
    """jSO's bookkeeping in EA4eig, in place: the parents of strictly better children are
    appended to the archive ``A[:nA]`` (no duplicate check, as ``Archive.add(...,
    unique=False)``) and the archive is truncated at random to ``cap`` (order kept); the
    memory slot ``k`` gets jSO's blended weighted Lehmer means (``(old + mean) / 2``; CR
    terminal -1 when its maximum is 0 or the slot is terminal) and the pointer cycles over
    the first ``n_cycled`` slots (:class:`~uavcore.optim.common.SuccessMemory` with
    ``blend_with_old``); then every child that is not worse replaces its parent (ties
    replace). ``hA`` is scratch of the archive's size. Returns ``(nA, k, successes)``."""
    rng = _handle_generator(h)
    n, d = P.shape
    S_F = np.empty(n)
    S_CR = np.empty(n)
    W = np.empty(n)
    m = 0
    for i in range(n):
        if fU[i] < fP[i]:
            for j in range(d):
                A[nA, j] = P[i, j]
            nA += 1
            S_F[m], S_CR[m], W[m] = F[i], CR[i], abs(fP[i] - fU[i])
            m += 1
    nA = archive_truncate(rng, A, hA, nA, cap)
    if m > 0:
        M_F[k] = 0.5 * (M_F[k] + _lehmer(S_F, W, m))
        if M_CR[k] == -1.0 or S_CR[:m].max() == 0.0:
            M_CR[k] = -1.0
        else:
            M_CR[k] = 0.5 * (M_CR[k] + _lehmer(S_CR, W, m))
        k = (k + 1) % max(1, min(n_cycled, M_F.shape[0]))
    return nA, k, select_leq(P, fP, U, fU)


@nb.njit(cache=True)
def select_leq(P, fP, U, fU):  # noqa: ANN001, ANN201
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
def replace_worst(P, fP, S, fS):  # noqa: ANN001, ANN201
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
def cma_sample_midpoint(h, n, mean, sigma, B, Dv, old, lo, hi):  # noqa: ANN001, ANN201, PLR0913
    """``n`` CMA-ES samples ``mean + sigma B (Dv ∘ z)``, ``z ~ N(0, I)``
    (:meth:`~uavcore.optim.common.CMAState.sample`), each coordinate outside the box repaired
    to the midpoint with the same coordinate of ``old[j]`` (EA4eig: the previous CMA
    generation's j-th sample)."""
    rng = _handle_generator(h)
    d = mean.shape[0]
    Z = np.empty((n, d))
    for j in range(n):
        for k in range(d):
            Z[j, k] = rng.standard_normal() * Dv[k]
    S = Z @ B.T
    for j in range(n):
        for k in range(d):
            v = mean[k] + sigma * S[j, k]
            if v < lo[k]:
                v = 0.5 * (old[j, k] + lo[k])
            elif v > hi[k]:
                v = 0.5 * (old[j, k] + hi[k])
            S[j, k] = v
    return S


# --------------------------------------------------------------------------- EBOwithCMAR
@nb.njit(cache=True, inline="always")
def _asin1(rng):  # noqa: ANN001, ANN202
    """One draw of EBOwithCMAR's noise ``√π (asin(-U) + asin(U'))``."""
    return math.sqrt(math.pi) * (math.asin(-rng.random()) + math.asin(rng.random()))


@nb.njit(cache=True, inline="always")
def _cauchy_f(rng, mu):  # noqa: ANN001, ANN202
    """``Cauchy(mu, 0.1)`` redrawn while ``<= 0``, capped at 1 (``sample_cauchy_f``)."""
    v = mu + 0.1 * math.tan(math.pi * (rng.random() - 0.5))
    while v <= 0.0:
        v = mu + 0.1 * math.tan(math.pi * (rng.random() - 0.5))
    return min(v, 1.0)


@nb.njit(cache=True)
def ebo_trials(h, E, A, m_f, m_cr, m_t, m_freq, prob_de, lo, hi, it, g_max, early, n_phi):  # noqa: ANN001, ANN201, PLR0913, PLR0915
    """EBO's trials of the fitness-sorted population ``E`` (see the EBOwithCMAR module
    docstring) in one pass: per row a uniform memory slot; ``cr = clip(M_CR + 0.1 η, 0, 1)``
    (0 for a terminal slot) and ``T = clip(M_T + 0.05 η, 0, 0.5)`` with the asin noise η;
    ``F`` and ``freq`` ``~ Cauchy(M, 0.1)`` (redrawn while ``<= 0``, capped at 1); the CR
    profile ``cr·exp(-T/D·min(k, D-1-k))`` placed cyclically from a random start; while
    ``early`` (the first half of the budget) F is replaced, w.p. 0.5 for the whole
    population, by ``0.5 (tan(π it + π)(G_max - it)/G_max + 1)``, else by ``0.5 (tan(2π
    freq it) it/G_max + 1)``; ``r1 != i`` and ``r3 != i, r1, r2`` from E, ``r2 != i, r1``
    from E then the archive ``A``; operator 0 ``x + F (x_r1 - x + x_r3 - a_r2)``, 1 ``x + F
    (x_φ - x + x_r1 - x_r3)`` with φ uniform among the best ``n_phi`` ranks when ``n_phi >
    0``, else the best of D distinct random ranks; midpoint repair; binomial crossover with
    the CR profile (``U <= CR``) and a forced ``jrand``.

    Returns:
        ``(U, F, cr, T, freq, ops)``.
    """
    rng = _handle_generator(h)
    NP, d = E.shape
    na = A.shape[0]
    H = m_f.shape[0]
    F = np.empty(NP)
    cr = np.empty(NP)
    T = np.empty(NP)
    freq = np.empty(NP)
    start = np.empty(NP, dtype=np.int64)
    for i in range(NP):
        s = _index(rng.random(), H)
        mcr = m_cr[s]
        c = min(max(mcr + 0.1 * _asin1(rng), 0.0), 1.0)
        cr[i] = 0.0 if mcr == -1.0 else c
        F[i] = _cauchy_f(rng, m_f[s])
        T[i] = min(max(m_t[s] + 0.05 * _asin1(rng), 0.0), 0.5)
        start[i] = _index(rng.random(), d)
        freq[i] = _cauchy_f(rng, m_freq[s])
    if early:
        if rng.random() < 0.5:
            fc = 0.5 * (math.tan(2 * math.pi * 0.5 * it + math.pi) * ((g_max - it) / g_max) + 1)
            for i in range(NP):
                F[i] = fc
        else:
            for i in range(NP):
                F[i] = 0.5 * (math.tan(2 * math.pi * freq[i] * it) * (it / g_max) + 1)
    ops = np.empty(NP, dtype=np.int64)
    for i in range(NP):
        u = rng.random()
        ops[i] = 1 if u > prob_de[0] else 0  # assign_ops with two operators
    U = np.empty_like(E)
    v = np.empty(d)
    half = (d + 1) // 2
    prof = np.empty(half)
    for i in range(NP):
        r1 = _distinct(rng, NP, i, -1, -1, -1)
        r2 = _distinct(rng, NP + na, i, r1, -1, -1)
        r3 = _distinct(rng, NP, i, r1, r2, -1)
        Fi = F[i]
        if ops[i] == 0:
            for k in range(d):
                a2 = E[r2, k] if r2 < NP else A[r2 - NP, k]
                v[k] = E[i, k] + Fi * (E[r1, k] - E[i, k] + E[r3, k] - a2)
        else:
            if n_phi > 0:
                phi = _index(rng.random(), n_phi)
            else:
                # the smallest of d distinct uniform ranks: P(min = m | min >= m) = d / (NP - m)
                phi = 0
                while rng.random() * (NP - phi) >= d:
                    phi += 1
            for k in range(d):
                v[k] = E[i, k] + Fi * (E[phi, k] - E[i, k] + E[r1, k] - E[r3, k])
        jr = _index(rng.random(), d)
        for m in range(half):  # the profile takes (D + 1) // 2 distinct values
            prof[m] = cr[i] * math.exp(-T[i] / d * m)
        for k in range(d):
            pos = k - start[i]
            if pos < 0:
                pos += d
            crk = prof[min(pos, d - 1 - pos)]
            vm = _midpoint(v[k], E[i, k], lo[k], hi[k])
            u = rng.random()
            U[i, k] = vm if (k == jr or not (u > crk)) else E[i, k]  # a select, not a branch
    return U, F, cr, T, freq, ops


@nb.njit(cache=True)
def ebo_select(h, E, f, U, fu, F, cr, T, freq, A, hA, nA, cap, m_f, m_cr, m_t, m_freq, pos):  # noqa: ANN001, ANN201, PLR0913
    """EBO's bookkeeping after the evaluation, in place (see the EBOwithCMAR module
    docstring): the parents replaced by strictly better children go to the archive
    ``A[:nA]`` (duplicates dropped, random truncation to ``cap``); with ``w = |f - f'|``
    the weighted Lehmer means of the successful F and cr go to slot ``pos`` (cr terminal
    -1 when its maximum is 0 or the slot is terminal), the position advances, then T and
    freq are written (freq terminal likewise), as the reference; then the replacement
    (ties keep the parent). Returns ``(nA, pos)``."""
    rng = _handle_generator(h)
    n, d = E.shape
    H = m_f.shape[0]
    sel = np.empty(n, dtype=np.int64)
    w = np.empty(n)
    SF, SC, ST, SQ = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    m = 0
    for i in range(n):
        if fu[i] < f[i]:
            sel[m], w[m] = i, abs(f[i] - fu[i])
            SF[m], SC[m], ST[m], SQ[m] = F[i], cr[i], T[i], freq[i]
            m += 1
    if m > 0:
        nA = archive_add(rng, A, hA, nA, cap, E, sel, m)
        m_f[pos] = _lehmer(SF, w, m)
        m_cr[pos] = -1.0 if (SC[:m].max() == 0.0 or m_cr[pos] == -1.0) else _lehmer(SC, w, m)
        pos = (pos + 1) % H
        m_t[pos] = _lehmer(ST, w, m)
        m_freq[pos] = -1.0 if (SQ[:m].max() == 0.0 or m_freq[pos] == -1.0) else _lehmer(SQ, w, m)
    replace_rows(E, f, U, fu, sel, m)
    return nA, pos


@nb.njit(cache=True)
def cmar_samples(h, ps2, mean, sigma, BD, E2, lo, hi, bounded, upper_bug, asin_pair):  # noqa: ANN001, ANN201, PLR0913
    """CMAR's samples: ``arz`` is ``√π (asin(-U) + asin(U'))`` when ``asin_pair`` else
    ``√π asin(2U - 1)``; ``arx = mean + sigma · arz BDᵀ``; when ``bounded``, ``han_boun``
    method 2 against the current CMAR rows ``E2`` (``2 x_L - x`` / ``2 x_U - x`` clipped into
    the box; ``upper_bug``: ``2 x_L - x`` for upper violations too). Returns ``(arz, arx,
    arxv)``, ``arxv`` the evaluated (repaired) points."""
    rng = _handle_generator(h)
    d = mean.shape[0]
    arz = np.empty((ps2, d))
    sp = math.sqrt(math.pi)
    for j in range(ps2):
        for k in range(d):
            if asin_pair:
                arz[j, k] = sp * (math.asin(-rng.random()) + math.asin(rng.random()))
            else:
                arz[j, k] = sp * math.asin(2.0 * rng.random() - 1.0)
    arx = arz @ BD.T
    for j in range(ps2):
        for k in range(d):
            arx[j, k] = mean[k] + sigma * arx[j, k]
    arxv = arx.copy()
    if bounded:
        for j in range(ps2):
            for k in range(d):
                x, l, h, p = arxv[j, k], lo[k], hi[k], E2[j, k]
                if x < l:
                    arxv[j, k] = min(h, max(l, 2.0 * l - p))
                elif x > h:
                    arxv[j, k] = max(l, min(h, (2.0 * l - p) if upper_bug else (2.0 * h - p)))
    return arz, arx, arxv


@nb.njit(cache=True)
def cmar_update(mean, ps, pc, C, B, diagD, BD, sigma, arx, arz, f_sorted, it, mu, mueff, cs, cc, c1, cmu,  # noqa: ANN001, ANN201, PLR0913, PLR0915
                damps, chi_n, decompose, repair, first, lo, hi, upper_bug):
    """One CMAR update (``_CMAR.update`` of EBOwithCMAR, the reference's scout CMA-ES).

    Recombination weights are the ``mu`` best raw costs normalised and flipped (equal when
    their sum is not in ``(0, 1e25]``); the new mean (``han_boun`` method 2 against ``first``
    when ``repair``); ``ps``, ``hsig``, ``pc``, rank-one and rank-μ update of ``C``; ``σ ·=
    exp(min(1, (|ps|/χ_N - 1) cs/damps))``; when ``decompose`` (the reference's ``fmod(it,
    1/(c1 + cμ)/n/10) < 1``) the
    eigendecomposition of the symmetrised ``C`` with the reference's eigenvalue floor and
    condition-number cap (skipped when ``C`` is not finite). ``ps``, ``pc``, ``C``, ``B``,
    ``diagD`` and ``BD`` are updated in place.

    Returns:
        ``(mean, sigma)``.
    """
    n = mean.shape[0]
    w = f_sorted[:mu].copy()
    s = w.sum()
    if not (0.0 < s <= 1e25):
        w[:] = 1.0 / mu
    else:
        w /= s
    w = w[::-1].copy()
    xold = mean
    new = np.zeros(n)
    zmean = np.zeros(n)
    for j in range(mu):
        for k in range(n):
            new[k] += w[j] * arx[j, k]
            zmean[k] += w[j] * arz[j, k]
    if repair:
        for k in range(n):
            x, l, h, p = new[k], lo[k], hi[k], first[k]
            if x < l:
                new[k] = min(h, max(l, 2.0 * l - p))
            elif x > h:
                new[k] = max(l, min(h, (2.0 * l - p) if upper_bug else (2.0 * h - p)))
    bz = B @ zmean
    a = math.sqrt(cs * (2.0 - cs) * mueff)
    nps = 0.0
    for k in range(n):
        ps[k] = (1.0 - cs) * ps[k] + a * bz[k]
        nps += ps[k] * ps[k]
    nps = math.sqrt(nps)
    hsig = 1.0 if nps / math.sqrt(max(1.0 - (1.0 - cs) ** (2 * it), 1e-300)) / chi_n < 1.4 + 2.0 / (n + 1) else 0.0
    b = hsig * (math.sqrt(cc * (2.0 - cc) * mueff) / sigma)
    for k in range(n):
        pc[k] = (1.0 - cc) * pc[k] + b * (new[k] - xold[k])
    arpos = np.empty((mu, n))
    for j in range(mu):
        for k in range(n):
            arpos[j, k] = (arx[j, k] - xold[k]) / sigma
    wa = arpos.copy()
    for j in range(mu):
        for k in range(n):
            wa[j, k] *= w[j]
    R = wa.T @ arpos
    for r in range(n):
        for q in range(n):
            C[r, q] = (1.0 - c1 - cmu) * C[r, q] + c1 * pc[r] * pc[q] + cmu * R[r, q]
    sigma *= math.exp(min(1.0, (nps / chi_n - 1.0) * cs / damps))
    if decompose:
        S = C.copy()
        for r in range(n):
            for q in range(r):
                S[r, q] = C[q, r]  # triu(C) + triu(C, 1)ᵀ
        for r in range(n):
            for q in range(n):
                if not math.isfinite(S[r, q]):
                    return new, sigma
        d, V = np.linalg.eigh(S)
        if d.min() <= 0.0:
            d = np.maximum(d, 0.0)
            t = d.max() / 1e14
            for r in range(n):
                S[r, r] += t
            d = d + t
        if d.max() > 1e14 * d.min():
            t = d.max() / 1e14 - d.min()
            for r in range(n):
                S[r, r] += t
            d = d + t
        C[:, :] = S
        B[:, :] = V
        for k in range(n):
            diagD[k] = math.sqrt(d[k])
        for r in range(n):
            for k in range(n):
                BD[r, k] = V[r, k] * diagD[k]
    return new, sigma


# --------------------------------------------------------------------------- purecmaes (EA4eig)
@nb.njit(cache=True)
def purecmaes_update(mean, ps, pc, C, B, Dv, invsqrtC, X_best, weights, sigma, cs, cc, c1, cmu, damps, mueff,  # noqa: ANN001, ANN201, PLR0913, PLR0915
                     chi_n, counteval, lam, decompose):
    """:meth:`uavcore.optim.common.CMAState.update` (``hsig_rule="purecmaes"``) as one kernel,
    for EA4eig's per-generation CMA-ES step: the new mean from the ``mu = len(weights)``
    best rows, ``ps`` via ``C^{-1/2}``, ``hsig``, ``pc``, the rank-one and rank-μ update of
    ``C`` and the step size; when ``decompose`` the eigendecomposition of the symmetrised
    ``C`` (refused, leaving ``B``, ``Dv``, ``invsqrtC`` and the unsymmetrised ``C`` as they
    are, when ``C`` or σ is not finite or ``C`` not positive definite). ``ps``, ``pc``,
    ``C``, ``B``, ``Dv`` and ``invsqrtC`` are updated in place.

    Returns:
        ``(mean, sigma, ok)``; ``ok`` is the outcome of the decomposition (True when none ran).
    """
    n = mean.shape[0]
    mu = weights.shape[0]
    xold = mean
    new = np.zeros(n)
    for j in range(mu):
        for k in range(n):
            new[k] += weights[j] * X_best[j, k]
    y = (new - xold) / sigma
    a = math.sqrt(cs * (2.0 - cs) * mueff)
    iy = invsqrtC @ y
    nps = 0.0
    for k in range(n):
        ps[k] = (1.0 - cs) * ps[k] + a * iy[k]
        nps += ps[k] * ps[k]
    nps = math.sqrt(nps)
    den2 = max(1.0 - (1.0 - cs) ** (2.0 * counteval / lam), 1e-300)
    hsig = 1.0 if nps / math.sqrt(den2) / chi_n < 1.4 + 2.0 / (n + 1.0) else 0.0
    b = hsig * math.sqrt(cc * (2.0 - cc) * mueff)
    for k in range(n):
        pc[k] = (1.0 - cc) * pc[k] + b * y[k]
    art = np.empty((mu, n))
    wa = np.empty((mu, n))
    for j in range(mu):
        for k in range(n):
            art[j, k] = (X_best[j, k] - xold[k]) / sigma
            wa[j, k] = art[j, k] * weights[j]
    R = wa.T @ art
    keep = (1.0 - hsig) * cc * (2.0 - cc)
    for r in range(n):
        for q in range(n):
            C[r, q] = ((1.0 - c1 - cmu) * C[r, q] + c1 * (pc[r] * pc[q] + keep * C[r, q]) + cmu * R[r, q])
    sigma *= math.exp((cs / damps) * (nps / chi_n - 1.0))
    if not decompose:
        return new, sigma, True
    S = C.copy()
    for r in range(n):
        for q in range(r):
            S[r, q] = C[q, r]
    for r in range(n):
        for q in range(n):
            if not math.isfinite(S[r, q]):
                return new, sigma, False
    if not math.isfinite(sigma):
        return new, sigma, False
    ev_, V = np.linalg.eigh(S)
    if not np.all(ev_ > 0):
        return new, sigma, False
    C[:, :] = S
    B[:, :] = V
    for k in range(n):
        Dv[k] = math.sqrt(ev_[k])
    BV = np.empty((n, n))
    for r in range(n):
        for k in range(n):
            BV[r, k] = V[r, k] / Dv[k]
    invsqrtC[:, :] = BV @ V.T
    return new, sigma, True
