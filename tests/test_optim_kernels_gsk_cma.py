"""The Numba kernels of AGSK, APGSK-IMODE, EA4eig and EBOwithCMAR against the NumPy
reference implementations of the same operators (``optim_oracles``)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from optim_oracles import mirror, update_kw, update_op_probs, zrcad_kudela

from uavcore.optim.algorithms._ebo_kernels import ebo_select, ebo_trials
from uavcore.optim.algorithms.apgsk_imode import imode_select, imode_trials
from uavcore.optim.algorithms.ea4eig import ea_jso_select, eig_basis
from uavcore.optim.ops.bounds import zrcad
from uavcore.optim.ops.gsk import KF_POOL, KR_POOL, gsk_select, gsk_trials
from uavcore.optim.ops.parameters import op_probs
from uavcore.optim.ops.rng import generator_handle
from uavcore.optim.ops.selection import replace_worst, select_leq


def _junior_expected(X, f, W, kf, lo, hi):
    """Junior trials when every coordinate is junior and taken (reference formulas)."""
    n, _d = X.shape
    order = np.argsort(f, kind="stable")
    rank = np.empty(n, dtype=int)
    rank[order] = np.arange(n)
    U = np.empty_like(X)
    for i in range(n):
        r = rank[i]
        a, b = (1, 2) if r == 0 else ((n - 3, n - 2) if r == n - 1 else (r - 1, r + 1))
        r1, r2 = order[a], order[b]
        allowed = sorted(set(range(n)) - {i, r1, r2})
        r3 = allowed[min(int(W[i, 1] * (n - 3)), n - 4)]
        x = X[i]
        v = x + kf * (X[r1] - X[r2] + X[r3] - x) if f[i] > f[r3] else x + kf * (X[r1] - X[r2] + x - X[r3])
        v = np.where(v < lo, (x + lo) / 2, v)
        U[i] = np.where(v > hi, (x + hi) / 2, v)
    return U


def test_gsk_trials_junior_phase_matches_the_reference_formulas() -> None:
    rng = np.random.default_rng(1)
    n, d = 9, 5
    lo, hi = np.zeros(d), np.ones(d)
    X, f = rng.random((n, d)), rng.random(n)
    W = rng.random((n, d + 5))
    W[:, 0] = 0.0  # pair 0 for everybody (KW roulette)
    W[:, 5:] = 0.0  # every coordinate junior and taken
    kw = np.array([0.85, 0.05, 0.05, 0.05])
    U, pair = gsk_trials(W, X, f, np.empty(0), 0.0, float(d), kw, KF_POOL, KR_POOL, 3.0, lo, hi, 0.05, 0.05)
    assert np.all(pair == 0)
    assert np.allclose(U, _junior_expected(X, f, W, 3.0, lo, hi))
    assert np.all((U >= lo) & (U <= hi))


def test_gsk_trials_coordinate_shares_and_pairs() -> None:
    """Junior / senior / parent shares per coordinate: (dj/D)·KR, (1 - dj/D)·KR, 1 - KR."""
    rng = np.random.default_rng(2)
    n, d = 400, 40
    X, f = rng.random((n, d)), rng.random(n)
    lo, hi = np.full(d, -10.0), np.full(d, 10.0)
    kw = np.array([0.1, 0.2, 0.3, 0.4])
    U, pair = gsk_trials(rng.random((n, d + 5)), X, f, np.empty(0), 0.0, 10.0, kw, KF_POOL, KR_POOL,
                            math.nan, lo, hi, 0.1, 0.1)
    assert np.allclose(np.bincount(pair, minlength=4) / n, kw, atol=0.06)
    changed = (U != X).mean(axis=1)
    for p in range(4):
        assert abs(changed[pair == p].mean() - KR_POOL[p]) < 0.05


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gsk_select_equals_update_kw(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n, d = 30, 4
    X, U = rng.random((n, d)), rng.random((n, d))
    f, fu = rng.random(n), rng.random(n)
    if seed == 2:
        fu[:] = f + 1.0  # nothing improves: equal shares
    f[0], fu[0] = math.inf, 1.0  # an infinite gain counts 0
    pair = rng.integers(0, 4, n)
    kw = np.array([0.7, 0.1, 0.1, 0.1])
    better = fu < f
    gain = np.where(better, f - fu, 0.0)
    gain[~np.isfinite(gain)] = 0.0
    want_kw = update_kw(kw.copy(), pair, gain)
    want_X = np.where(better[:, None], U, X)
    want_f = np.where(better, fu, f)
    nb = gsk_select(X, f, U, fu, pair, kw, True)
    assert nb == better.sum()
    assert np.allclose(kw, want_kw)
    assert np.array_equal(X, want_X) and np.array_equal(f, want_f)


def test_op_probs_equals_update_op_probs() -> None:
    rng = np.random.default_rng(3)
    probs = np.full(3, 1 / 3)
    for _ in range(20):
        n = 50
        f_old, f_new = rng.normal(size=n), rng.normal(size=n)
        f_old[:3] = [0.0, math.inf, 2.0]
        f_new[:3] = [-1.0, math.inf, -math.inf]
        ops = rng.integers(0, 3, n)
        assert np.allclose(op_probs(probs, ops, f_old, f_new), update_op_probs(probs, ops, f_old, f_new))
    ops = np.zeros(10, dtype=np.int64)  # operators 1, 2 unused: equal shares
    assert np.allclose(op_probs(probs, ops, np.ones(10), np.zeros(10)), 1 / 3)


def test_imode_trials_parameters_and_bounds() -> None:
    rng = np.random.default_rng(4)
    n, d = 300, 8
    lo, hi = np.zeros(d), np.ones(d)
    X = rng.random((n, d))
    A = rng.random((50, d))
    M_F, M_CR = np.full(6, 0.5), np.array([0.5, 0.5, 0.5, -1.0, 0.5, 0.5])
    probs = np.array([0.2, 0.3, 0.5])
    for bug in (False, True):
        U, F, CR, ops = imode_trials(generator_handle(rng), X, A, M_F, M_CR, probs, lo, hi, bug)
        assert np.all((U >= lo) & (U <= hi))
        assert np.all((F > 0) & (F <= 1)) and np.all(np.diff(CR) >= 0) and np.all((CR >= 0) & (CR <= 1))
        assert abs((CR == 0).mean() - 1 / 6) < 0.06  # the terminal slot
        assert np.allclose(np.bincount(ops, minlength=3) / n, probs, atol=0.07)
        assert np.all((U != X).sum(axis=1) >= 1)  # both crossovers take at least one mutant coordinate


def test_zrcad_kernel_equals_the_numpy_versions() -> None:
    rng = np.random.default_rng(5)
    lo, hi = np.array([0.0, -2.0, 1.0]), np.array([3.0, 0.0, 4.0])
    Y = rng.uniform(-20, 20, (500, 3))
    for modulo, ref in ((False, mirror(Y, lo, hi)), (True, zrcad_kudela(Y, lo, hi))):
        got = np.array([[zrcad(y[k], lo[k], hi[k], modulo) for k in range(3)] for y in Y])
        assert np.allclose(got, ref)
    assert np.all((mirror(Y, lo, hi) >= lo) & (mirror(Y, lo, hi) <= hi))


def test_eig_basis_diagonalises_the_covariance_of_the_best() -> None:
    rng = np.random.default_rng(6)
    P = rng.normal(size=(40, 5)) @ rng.normal(size=(5, 5))
    order = rng.permutation(40)
    B = eig_basis(P, order, 20)
    C = np.cov(P[order[:20]].T)
    assert np.allclose(B.T @ B, np.eye(5))
    M = B.T @ C @ B
    assert np.allclose(M, np.diag(np.diag(M)))
    P[order[0], 0] = math.inf
    assert eig_basis(P, order, 20).shape == (0, 0)


def test_replace_worst_and_select_leq() -> None:
    rng = np.random.default_rng(7)
    P, fP = rng.random((10, 3)), rng.random(10)
    S, fS = rng.random((6, 3)), rng.random(6) * 0.9
    P2, fP2 = P.copy(), fP.copy()
    count = 0
    for j in range(6):  # the reference loop
        w = int(np.argmax(fP2))
        if fS[j] < fP2[w]:
            P2[w], fP2[w] = S[j], fS[j]
            count += 1
    assert replace_worst(P, fP, S, fS) == count
    assert np.array_equal(P, P2) and np.array_equal(fP, fP2)
    U, fU = rng.random((10, 3)), fP.copy()
    fU[::2] += 1.0  # odd rows tie (and replace), even rows are worse
    assert select_leq(P, fP, U, fU) == 5
    assert np.array_equal(P[1::2], U[1::2])


def test_ebo_trials_parameters_and_bounds() -> None:
    rng = np.random.default_rng(8)
    NP, d = 200, 6
    lo, hi = np.zeros(d), np.ones(d)
    E = rng.random((NP, d))
    H = 6
    m_f, m_cr, m_t, m_freq = np.full(H, 0.7), np.full(H, 0.5), np.full(H, 0.1), np.full(H, 0.5)
    for early in (False, True):
        U, F, cr, T, freq, _ops = ebo_trials(generator_handle(rng), E, rng.random((30, d)), m_f, m_cr, m_t, m_freq,
                                               np.array([0.5, 0.5]), lo, hi, 7.0, 2163.0, early, 0)
        assert np.all((U >= lo) & (U <= hi))
        assert np.all((cr >= 0) & (cr <= 1)) and np.all((T >= 0) & (T <= 0.5)) and np.all(freq > 0)
        assert np.all((U != E).sum(axis=1) >= 1)
        if not early:
            assert np.all((F > 0) & (F <= 1))


def _cmar_update_numpy(st: dict, arx, arz, f_sorted, it, first, lo, hi):
    """The NumPy form of the CMAR update (EBOwithCMAR before the kernel), for comparison."""
    n, mu = st["mean"].size, st["mu"]
    w = f_sorted[:mu].copy()
    if not (0.0 < np.sum(w) <= 1e25):
        w = np.full(mu, 1.0 / mu)
    w = (w / w.sum())[::-1]
    xold = st["mean"]
    mean = w @ arx[:mu]
    below, above = mean < lo, mean > hi
    mean = np.where(below, np.minimum(hi, np.maximum(lo, 2 * lo - first)), mean)
    mean = np.where(above, np.maximum(lo, np.minimum(hi, 2 * hi - first)), mean)
    zmean = w @ arz[:mu]
    cs, cc, c1, cmu, me = st["cs"], st["cc"], st["c1"], st["cmu"], st["mueff"]
    ps = (1 - cs) * st["ps"] + math.sqrt(cs * (2 - cs) * me) * (st["B"] @ zmean)
    hsig = float(np.linalg.norm(ps) / math.sqrt(max(1 - (1 - cs) ** (2 * it), 1e-300)) / st["chiN"]
                 < 1.4 + 2 / (n + 1))
    pc = (1 - cc) * st["pc"] + hsig * (math.sqrt(cc * (2 - cc) * me) / st["sigma"]) * (mean - xold)
    arpos = (arx[:mu] - xold) / st["sigma"]
    C = (1 - c1 - cmu) * st["C"] + c1 * np.outer(pc, pc) + cmu * (arpos.T * w) @ arpos
    sigma = st["sigma"] * math.exp(min(1.0, (np.linalg.norm(ps) / st["chiN"] - 1) * cs / st["damps"]))
    C = np.triu(C) + np.triu(C, 1).T
    d, _ = np.linalg.eigh(C)
    return mean, sigma, ps, pc, C, d


def test_cmar_update_equals_the_numpy_update() -> None:
    from uavcore.optim.algorithms.ebowithcmar import _CMAR

    rng = np.random.default_rng(9)
    n, ps2 = 5, 8
    lo, hi = np.zeros(n), np.ones(n)
    cma = _CMAR(rng.random((ps2, n)), ps2)
    cma.sigma = 0.7
    arz = rng.normal(size=(ps2, n))
    arx = cma.mean + cma.sigma * arz
    f_sorted = np.sort(rng.random(ps2))
    first = rng.random(n)
    st = {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in vars(cma).items()}
    mean, sigma, ps, pc, C, d = _cmar_update_numpy(st, arx, arz, f_sorted, 3, first, lo, hi)
    cma.update(arx, arz, f_sorted, 3, first, lo, hi, False)
    assert np.allclose(cma.mean, mean) and math.isclose(cma.sigma, sigma)
    assert np.allclose(cma.ps, ps) and np.allclose(cma.pc, pc) and np.allclose(cma.C, C)
    assert np.allclose(cma.diagD ** 2, d)  # every generation decomposes at this size
    assert np.allclose(cma.BD @ cma.BD.T, cma.C)


@pytest.mark.parametrize("decompose", [False, True])
def test_purecmaes_update_equals_cmastate_update(decompose: bool) -> None:
    from optim_oracles import CMAState

    from uavcore.optim.algorithms.ea4eig import _cma_update

    rng = np.random.default_rng(10)
    N, lam = 6, 20
    a, b = CMAState(rng.random(N), 0.4, lam), CMAState(np.zeros(N), 0.4, lam)
    for _ in range(3):  # a few updates, so that C, B, D and invsqrtC are not the identity
        X = a.mean + a.sigma * rng.normal(size=(lam, N))
        a.update(X, n_evals=lam)
    for k in ("mean", "ps", "pc", "C", "B", "D", "invsqrtC"):
        setattr(b, k, np.ascontiguousarray(getattr(a, k)).copy())
    b.sigma, b.counteval, b.eigeneval = a.sigma, a.counteval, a.eigeneval
    if not decompose:
        a.eigeneval = b.eigeneval = a.counteval + 10**6  # the schedule says no
    X = a.mean + a.sigma * rng.normal(size=(lam, N))
    nfev = a.counteval + lam
    a.update(X, n_evals=lam)
    _cma_update(b, X[: b.mu], nfev)
    assert a.counteval == b.counteval and a.eigeneval == b.eigeneval
    assert np.allclose(a.mean, b.mean) and math.isclose(a.sigma, b.sigma)
    assert np.allclose(a.ps, b.ps) and np.allclose(a.pc, b.pc) and np.allclose(a.C, b.C)
    assert np.allclose(a.D, b.D) and np.allclose(a.invsqrtC, b.invsqrtC)
    assert np.allclose(np.abs(a.B), np.abs(b.B))  # eigenvectors up to sign


def test_imode_select_equals_archive_and_memory_updates() -> None:
    from optim_oracles import Archive, SuccessMemory

    rng = np.random.default_rng(11)
    n, d, cap = 40, 4, 100
    X, U = rng.random((n, d)), rng.random((n, d))
    f, fu = rng.random(n), rng.random(n)
    F, CR = rng.random(n), rng.random(n)
    better = fu < f
    arch, mem = Archive(d, cap), SuccessMemory(5, 0.5, 0.5)
    arch.add(X[better], f[better], rng)
    mem.update(F[better], CR[better], np.abs(f - fu)[better])
    A, hA = np.empty((cap + n, d)), np.empty(cap + n, dtype=np.uint64)
    M_F, M_CR = np.full(5, 0.5), np.full(5, 0.5)
    want_X = np.where(better[:, None], U, X)
    nA, k = imode_select(generator_handle(rng), X, f, U, fu, F, CR, A, hA, 0, cap, M_F, M_CR, 0, True)
    assert (nA, k) == (len(arch), mem.k)
    assert np.array_equal(A[:nA], arch.X)
    assert np.allclose(M_F, mem.M_F) and np.allclose(M_CR, mem.M_CR)
    assert np.array_equal(X, want_X) and np.array_equal(f, np.where(better, fu, f))
    # nothing improves: the slot gets 0.2 / 0.2 and the pointer stays
    nA2, k2 = imode_select(generator_handle(rng), X, f, U, f + 1.0, F, CR, A, hA, nA, cap, M_F, M_CR, k, True)
    assert (nA2, k2) == (nA, k) and M_F[k] == 0.2 and M_CR[k] == 0.2


def test_ebo_select_equals_the_reference_bookkeeping() -> None:
    from optim_oracles import Archive, weighted_lehmer_mean

    rng = np.random.default_rng(12)
    n, d, H, cap = 30, 4, 6, 80
    E, U = rng.random((n, d)), rng.random((n, d))
    f, fu = rng.random(n), rng.random(n)
    F, cr, T, freq = rng.random(n), rng.random(n), rng.random(n) * 0.5, rng.random(n)
    m_f, m_cr, m_t, m_freq = (np.full(H, v) for v in (0.7, 0.5, 0.1, 0.5))
    m_cr[2] = -1.0  # a terminal slot stays terminal
    pos = 2
    better = fu < f
    w = np.abs(f[better] - fu[better])
    want = [a.copy() for a in (m_f, m_cr, m_t, m_freq)]
    want[0][pos] = weighted_lehmer_mean(F[better], w)
    want[1][pos] = -1.0
    want[2][pos + 1] = weighted_lehmer_mean(T[better], w)
    want[3][pos + 1] = weighted_lehmer_mean(freq[better], w)
    arch = Archive(d, cap)
    arch.add(E[better], f[better], rng)
    want_E = np.where(better[:, None], U, E)
    A, hA = np.empty((cap + n, d)), np.empty(cap + n, dtype=np.uint64)
    nA, pos2 = ebo_select(generator_handle(rng), E, f, U, fu, F, cr, T, freq, A, hA, 0, cap,
                             m_f, m_cr, m_t, m_freq, pos)
    assert pos2 == pos + 1 and nA == len(arch) and np.array_equal(A[:nA], arch.X)
    for got, exp in zip((m_f, m_cr, m_t, m_freq), want):
        assert np.allclose(got, exp)
    assert np.array_equal(E, want_E)


def test_ea_jso_select_equals_archive_and_jso_memory() -> None:
    from optim_oracles import Archive, SuccessMemory

    rng = np.random.default_rng(13)
    n, d, cap = 25, 3, 200
    P, U = rng.random((n, d)), rng.random((n, d))
    fP, fU = rng.random(n), rng.random(n)
    fU[:3] = fP[:3]  # ties replace but are no success
    F, CR = rng.random(n), rng.random(n)
    better, ok = fU < fP, fU <= fP
    mem = SuccessMemory(5, 0.3, 0.8, terminal_cr=True, n_cycled=4, blend_with_old=True)
    mem.M_F[-1] = mem.M_CR[-1] = 0.9
    M_F, M_CR = mem.M_F.copy(), mem.M_CR.copy()
    arch = Archive(d, cap)
    arch.add(P[better], fP[better], rng, unique=False)
    mem.update(F[better], CR[better], np.abs(fP - fU)[better])
    want_P = np.where(ok[:, None], U, P)
    A, hA = np.empty((cap + n, d)), np.empty(cap + n, dtype=np.uint64)
    nA, k, ns = ea_jso_select(generator_handle(rng), P, fP, U, fU, F, CR, A, hA, 0, cap, M_F, M_CR, 0, 4)
    assert (nA, k, ns) == (len(arch), mem.k, ok.sum())
    assert np.array_equal(A[:nA], arch.X)
    assert np.allclose(M_F, mem.M_F) and np.allclose(M_CR, mem.M_CR)
    assert np.array_equal(P, want_P)
    nA2, _, _ = ea_jso_select(generator_handle(rng), P, fP, U, fU - 10.0, F, CR, A, hA, nA, 10, M_F, M_CR, k, 4)
    assert nA2 == 10  # random truncation to the capacity
