"""Compiled generation kernels of EBOwithCMAR (EBO trials and selection, CMAR sampling and
its CMA-ES update)."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from uavcore.optim.ops.archive import archive_add
from uavcore.optim.ops.bounds import midpoint, reflect_parent
from uavcore.optim.ops.indices import distinct_from, uniform_index
from uavcore.optim.ops.linalg import matmul_nt, matmul_tn, matvec, sym_eig
from uavcore.optim.ops.memory import lehmer_mean
from uavcore.optim.ops.parameters import asin_unit, cauchy_f
from uavcore.optim.ops.rng import generator_from_handle
from uavcore.optim.ops.selection import replace_rows

__all__ = ["cmar_samples", "cmar_update", "ebo_select", "ebo_trials"]




@nb.njit(cache=True)
def ebo_trials(h, E, A, m_f, m_cr, m_t, m_freq, prob_de, lo, hi, it, g_max, early, n_phi):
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
    rng = generator_from_handle(h)
    NP, d = E.shape
    na = A.shape[0]
    H = m_f.shape[0]
    F = np.empty(NP)
    cr = np.empty(NP)
    T = np.empty(NP)
    freq = np.empty(NP)
    start = np.empty(NP, dtype=np.int64)
    for i in range(NP):
        s = uniform_index(rng.random(), H)
        mcr = m_cr[s]
        c = min(max(mcr + 0.1 * asin_unit(rng), 0.0), 1.0)
        cr[i] = 0.0 if mcr == -1.0 else c
        F[i] = cauchy_f(rng, m_f[s], False)
        T[i] = min(max(m_t[s] + 0.05 * asin_unit(rng), 0.0), 0.5)
        start[i] = uniform_index(rng.random(), d)
        freq[i] = cauchy_f(rng, m_freq[s], False)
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
        r1 = distinct_from(rng, NP, i, -1, -1, -1)
        r2 = distinct_from(rng, NP + na, i, r1, -1, -1)
        r3 = distinct_from(rng, NP, i, r1, r2, -1)
        Fi = F[i]
        if ops[i] == 0:
            for k in range(d):
                a2 = E[r2, k] if r2 < NP else A[r2 - NP, k]
                v[k] = E[i, k] + Fi * (E[r1, k] - E[i, k] + E[r3, k] - a2)
        else:
            if n_phi > 0:
                phi = uniform_index(rng.random(), n_phi)
            else:
                # the smallest of d distinct uniform ranks: P(min = m | min >= m) = d / (NP - m)
                phi = 0
                while rng.random() * (NP - phi) >= d:
                    phi += 1
            for k in range(d):
                v[k] = E[i, k] + Fi * (E[phi, k] - E[i, k] + E[r1, k] - E[r3, k])
        jr = uniform_index(rng.random(), d)
        for m in range(half):  # the profile takes (D + 1) // 2 distinct values
            prof[m] = cr[i] * math.exp(-T[i] / d * m)
        for k in range(d):
            pos = k - start[i]
            if pos < 0:
                pos += d
            crk = prof[min(pos, d - 1 - pos)]
            vm = midpoint(v[k], E[i, k], lo[k], hi[k])
            u = rng.random()
            U[i, k] = vm if (k == jr or not (u > crk)) else E[i, k]  # a select, not a branch
    return U, F, cr, T, freq, ops


@nb.njit(cache=True)
def ebo_select(h, E, f, U, fu, F, cr, T, freq, A, hA, nA, cap, m_f, m_cr, m_t, m_freq, pos):
    """EBO's bookkeeping after the evaluation, in place (see the EBOwithCMAR module
    docstring): the parents replaced by strictly better children go to the archive
    ``A[:nA]`` (duplicates dropped, random truncation to ``cap``); with ``w = |f - f'|``
    the weighted Lehmer means of the successful F and cr go to slot ``pos`` (cr terminal
    -1 when its maximum is 0 or the slot is terminal), the position advances, then T and
    freq are written (freq terminal likewise), as the reference; then the replacement
    (ties keep the parent). Returns ``(nA, pos)``."""
    rng = generator_from_handle(h)
    n = E.shape[0]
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
        m_f[pos] = lehmer_mean(SF, w, m)
        m_cr[pos] = -1.0 if (SC[:m].max() == 0.0 or m_cr[pos] == -1.0) else lehmer_mean(SC, w, m)
        pos = (pos + 1) % H
        m_t[pos] = lehmer_mean(ST, w, m)
        m_freq[pos] = -1.0 if (SQ[:m].max() == 0.0 or m_freq[pos] == -1.0) else lehmer_mean(SQ, w, m)
    replace_rows(E, f, U, fu, sel, m)
    return nA, pos


@nb.njit(cache=True)
def cmar_samples(h, ps2, mean, sigma, BD, E2, lo, hi, bounded, upper_bug, asin_pair):
    """CMAR's samples: ``arz`` is ``√π (asin(-U) + asin(U'))`` when ``asin_pair`` else
    ``√π asin(2U - 1)``; ``arx = mean + sigma · arz BDᵀ``; when ``bounded``, ``han_boun``
    method 2 against the current CMAR rows ``E2`` (``2 x_L - x`` / ``2 x_U - x`` clipped into
    the box; ``upper_bug``: ``2 x_L - x`` for upper violations too). Returns ``(arz, arx,
    arxv)``, ``arxv`` the evaluated (repaired) points."""
    rng = generator_from_handle(h)
    d = mean.shape[0]
    arz = np.empty((ps2, d))
    sp = math.sqrt(math.pi)
    for j in range(ps2):
        for k in range(d):
            if asin_pair:
                arz[j, k] = sp * (math.asin(-rng.random()) + math.asin(rng.random()))
            else:
                arz[j, k] = sp * math.asin(2.0 * rng.random() - 1.0)
    arx = matmul_nt(arz, BD)
    for j in range(ps2):
        for k in range(d):
            arx[j, k] = mean[k] + sigma * arx[j, k]
    arxv = arx.copy()
    if bounded:
        for j in range(ps2):
            for k in range(d):
                arxv[j, k] = reflect_parent(arxv[j, k], E2[j, k], lo[k], hi[k], upper_bug)
    return arz, arx, arxv


@nb.njit(cache=True)
def _finite_state(mean, sigma, C):
    """Whether a CMAR state can still sample: ``0 < σ < inf`` and a finite mean and ``C``."""
    if not (0.0 < sigma < math.inf):
        return False
    for k in range(mean.shape[0]):
        if not math.isfinite(mean[k]):
            return False
    for r in range(C.shape[0]):
        for q in range(C.shape[1]):
            if not math.isfinite(C[r, q]):
                return False
    return True


@nb.njit(cache=True)
def cmar_update(mean, sigma, arrays, consts, samples, it, decompose, repair, first, lo, hi, upper_bug):
    """One CMAR update (``_CMAR.update`` of EBOwithCMAR, the reference's scout CMA-ES).

    Records (plain tuples, unpacked by name below): ``arrays = (ps, pc, C, B, diagD, BD)``,
    the state updated in place (``BD = B diag(diagD)``); ``consts = (mu, mueff, cs, cc, c1,
    cmu, damps, chi_n)``; ``samples = (arx, arz, f)``, the step's points, their standard-normal
    draws and costs, sorted by cost.

    Recombination weights are the ``mu`` best raw costs normalised and flipped (equal when
    their sum is not in ``(0, 1e25]``); the new mean (``han_boun`` method 2 against ``first``
    when ``repair``); ``ps``, ``hsig``, ``pc``, rank-one and rank-μ update of ``C``; ``σ ·=
    exp(min(1, (|ps|/χ_N - 1) cs/damps))``; when ``decompose`` (the reference's ``fmod(it,
    1/(c1 + cμ)/n/10) < 1``) the
    eigendecomposition of the symmetrised ``C`` with the reference's eigenvalue floor and
    condition-number cap (skipped when ``C`` is not finite). ``ps``, ``pc``, ``C``, ``B``,
    ``diagD`` and ``BD`` are updated in place.

    Returns:
        ``(mean, sigma, finite)``: ``finite`` is False once the state cannot sample any more
        (σ overflowed to inf or underflowed to 0, or the mean or ``C`` is not finite).
    """
    ps, pc, C, B, diagD, BD = arrays
    mu, mueff, cs, cc, c1, cmu, damps, chi_n = consts
    arx, arz, f_sorted = samples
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
            new[k] = reflect_parent(new[k], first[k], lo[k], hi[k], upper_bug)
    bz = matvec(B, zmean)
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
    R = matmul_tn(wa, arpos)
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
                    return new, sigma, False
        d, V = sym_eig(S)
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
    return new, sigma, _finite_state(new, sigma, C)
