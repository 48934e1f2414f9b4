"""The compiled trial kernels against independent plain NumPy versions, in distribution.

Each kernel draws its random numbers in its own order, so it cannot be compared draw by draw
with a vectorised version; instead both produce many trials from the same population (fixed
seeds, so every test is deterministic) and the samples are compared with two-sample tests:
Kolmogorov-Smirnov on continuous quantities (trial coordinates, F, CR), chi-square on discrete
ones (operator choices, which parent a coordinate came from). The plain versions are written
from the reference formulas with the NumPy oracles of ``optim_oracles``; a deliberately wrong
oracle must be rejected (the tests have the power to fail).
"""

from __future__ import annotations

import numpy as np
import pytest
from optim_oracles import (
    assign_ops,
    binomial_crossover,
    distinct_indices,
    exponential_crossover,
    han_boun,
    midpoint_repair,
    mirror,
    sample_cauchy_f,
    sample_normal_cr,
)
from scipy import stats

from uavcore.optim.algorithms._ebo_kernels import ebo_trials
from uavcore.optim.algorithms.apgsk_imode import imode_trials
from uavcore.optim.algorithms.ea4eig import ea_cobide_trials, ea_ide_trials, ea_jso_trials
from uavcore.optim.ops.mutation import current_to_pbest_bin, de_rand1_bin
from uavcore.optim.ops.rng import generator_handle

P_MIN = 1e-4  # fixed seeds: each p-value is a fixed number; a real difference gives p << 1e-6
REPS = 1500


def _population(seed: int, n: int, d: int, lo: float = 0.0, hi: float = 1.0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(lo, hi, (n, d))


def _assert_same(a: np.ndarray, b: np.ndarray, what: str) -> None:
    """Two-sample KS on each column of ``a``, ``b`` (samples x columns)."""
    a = np.asarray(a, dtype=np.float64).reshape(a.shape[0], -1)
    b = np.asarray(b, dtype=np.float64).reshape(b.shape[0], -1)
    for c in range(a.shape[1]):
        p = stats.ks_2samp(a[:, c], b[:, c]).pvalue
        assert p > P_MIN, f"{what}, column {c}: KS p = {p:.3g}"


def _assert_same_counts(a: np.ndarray, b: np.ndarray, what: str) -> None:
    """Chi-square homogeneity of two samples of small integers."""
    cats = np.union1d(np.unique(a), np.unique(b))
    table = np.array([[np.sum(a == c) for c in cats], [np.sum(b == c) for c in cats]])
    table = table[:, table.sum(axis=0) > 0]
    p = stats.chi2_contingency(table)[1] if table.shape[1] > 1 else 1.0
    assert p > P_MIN, f"{what}: chi-square p = {p:.3g}, counts {table.tolist()}"


def _differs(a: np.ndarray, b: np.ndarray) -> bool:
    a = np.asarray(a, dtype=np.float64).reshape(a.shape[0], -1)
    b = np.asarray(b, dtype=np.float64).reshape(b.shape[0], -1)
    return min(stats.ks_2samp(a[:, c], b[:, c]).pvalue for c in range(a.shape[1])) < 1e-6


# ------------------------------------------------------------------ DE/rand/1/bin
def _de_rand1_bin_plain(rng, X, F, CR, lo, hi, *, allow_self: bool = False):
    n = X.shape[0]
    if allow_self:  # a wrong version: r3 may equal i
        R = distinct_indices(rng, n, (n, n), exclude_self=True)
        r3 = rng.integers(0, n, n)
        r1, r2 = R[:, 0], R[:, 1]
    else:
        R = distinct_indices(rng, n, (n, n, n))
        r1, r2, r3 = R[:, 0], R[:, 1], R[:, 2]
    V = midpoint_repair(X[r1] + F * (X[r2] - X[r3]), X, lo, hi)
    return binomial_crossover(rng, X, V, CR)


def test_de_rand1_bin_in_distribution() -> None:
    X = _population(1, 6, 3)
    lo, hi = np.zeros(3), np.ones(3)
    rk, rp = np.random.default_rng(10), np.random.default_rng(11)
    A = np.array([de_rand1_bin(rk, X, 0.8, 0.6, lo, hi) for _ in range(REPS)])
    B = np.array([_de_rand1_bin_plain(rp, X, 0.8, 0.6, lo, hi) for _ in range(REPS)])
    _assert_same(A, B, "de_rand1_bin trials")
    # the comparison has power: a version that lets r3 = i is told apart
    W = np.array([_de_rand1_bin_plain(rp, X, 0.8, 0.6, lo, hi, allow_self=True) for _ in range(REPS)])
    assert _differs(A, W)


# ------------------------------------------------------------------ current-to-pbest/1/bin
def _current_to_pbest_plain(rng, X, popAll, order, pnp, F, CR, lo, hi):
    n = X.shape[0]
    R = distinct_indices(rng, n, (n, popAll.shape[0]))
    pb = order[rng.integers(0, pnp, n)]
    V = X + F[:, None] * (X[pb] - X + X[R[:, 0]] - popAll[R[:, 1]])
    return binomial_crossover(rng, X, midpoint_repair(V, X, lo, hi), CR)


def test_current_to_pbest_bin_in_distribution() -> None:
    X = _population(2, 7, 3)
    arch = _population(3, 4, 3, -0.5, 1.5)
    popAll = np.vstack([X, arch])
    f = np.random.default_rng(4).random(7)
    order = np.argsort(f, kind="mergesort")
    lo, hi = np.zeros(3), np.ones(3)
    F, CR = np.linspace(0.3, 0.9, 7), np.linspace(0.1, 0.9, 7)
    none = np.zeros(7, dtype=np.bool_)
    rk, rp = np.random.default_rng(20), np.random.default_rng(21)
    A = np.array([current_to_pbest_bin(rk, X, popAll, order, 3, F, CR, lo, hi, X, none) for _ in range(REPS)])
    B = np.array([_current_to_pbest_plain(rp, X, popAll, order, 3, F, CR, lo, hi) for _ in range(REPS)])
    _assert_same(A, B, "current_to_pbest_bin trials")
    W = np.array([_current_to_pbest_plain(rp, X, popAll, order, 3, 0.7 * F, CR, lo, hi) for _ in range(REPS)])
    assert _differs(A, W)  # 30 % smaller scale factors are told apart


# ------------------------------------------------------------------ IMODE
def _imode_plain(rng, X, A, M_F, M_CR, probs, lo, hi):
    n = X.shape[0]
    s = rng.integers(0, M_F.size, n)
    F = sample_cauchy_f(rng, M_F[s])
    CR = np.sort(sample_normal_cr(rng, M_CR[s]))
    ops = assign_ops(rng, probs, n)
    R = distinct_indices(rng, n, (n, n + A.shape[0], n))
    r1, r2, r3 = R[:, 0], R[:, 1], R[:, 2]
    P = np.vstack([X, A])
    n25, n50 = max(int(np.floor(0.25 * n + 0.5)), 1), max(int(np.floor(0.5 * n + 0.5)), 2)
    pb25, pb50 = rng.integers(0, n25, n), rng.integers(0, n50, n)
    Fc = F[:, None]
    V0 = X + Fc * (X[pb25] - X + X[r1] - P[r2])
    V1 = X + Fc * (X[pb25] - X + X[r1] - X[r3])
    V2 = Fc * X[r1] + Fc * (X[pb50] - X[r3])
    V = np.where((ops == 0)[:, None], V0, np.where((ops == 1)[:, None], V1, V2))
    V = han_boun(rng, V, X, lo, hi)
    if rng.random() < 0.3:
        U = binomial_crossover(rng, X, V, CR)
    else:
        U = exponential_crossover(rng, X, V, CR)
    return U, F, CR, ops


def test_imode_trials_in_distribution() -> None:
    n, d = 8, 3
    X = _population(5, n, d)
    A = _population(6, 3, d)
    M_F, M_CR = np.array([0.3, 0.6, 0.9]), np.array([0.2, 0.5, 0.8])
    probs = np.array([0.5, 0.3, 0.2])
    lo, hi = np.zeros(d), np.ones(d)
    rk = np.random.default_rng(30)  # the handle is valid while rk lives
    h = generator_handle(rk)
    rp = np.random.default_rng(31)
    ka = [imode_trials(h, X, A, M_F, M_CR, probs, lo, hi, False) for _ in range(REPS)]
    pa = [_imode_plain(rp, X, A, M_F, M_CR, probs, lo, hi) for _ in range(REPS)]
    for j, what in ((0, "U"), (1, "F"), (2, "CR")):
        _assert_same(np.array([r[j] for r in ka]), np.array([r[j] for r in pa]), f"imode_trials {what}")
    _assert_same_counts(np.concatenate([r[3] for r in ka]), np.concatenate([r[3] for r in pa]), "imode_trials ops")
    wrong = np.array([_imode_plain(rp, X, A, M_F, np.clip(M_CR + 0.2, 0, 1), probs, lo, hi)[2] for _ in range(REPS)])
    assert _differs(np.array([r[2] for r in ka]), wrong)


# ------------------------------------------------------------------ EBO
def _asin_noise(rng, n):
    return np.sqrt(np.pi) * (np.arcsin(-rng.random(n)) + np.arcsin(rng.random(n)))


def _ebo_plain(rng, E, A, m_f, m_cr, m_t, m_freq, p0, lo, hi, n_phi):
    NP, d = E.shape
    s = rng.integers(0, m_f.size, NP)
    cr = np.where(m_cr[s] == -1.0, 0.0, np.clip(m_cr[s] + 0.1 * _asin_noise(rng, NP), 0.0, 1.0))
    F = sample_cauchy_f(rng, m_f[s])
    T = np.clip(m_t[s] + 0.05 * _asin_noise(rng, NP), 0.0, 0.5)
    start = rng.integers(0, d, NP)
    sample_cauchy_f(rng, m_freq[s])  # freq: only used while early
    ops = (rng.random(NP) > p0).astype(np.int64)
    R = distinct_indices(rng, NP, (NP, NP + A.shape[0], NP))
    r1, r2, r3 = R[:, 0], R[:, 1], R[:, 2]
    P = np.vstack([E, A])
    phi = rng.integers(0, n_phi, NP)
    Fc = F[:, None]
    V = np.where((ops == 0)[:, None], E + Fc * (E[r1] - E + E[r3] - P[r2]), E + Fc * (E[phi] - E + E[r1] - E[r3]))
    V = midpoint_repair(V, E, lo, hi)
    pos = (np.arange(d)[None, :] - start[:, None]) % d
    prof = cr[:, None] * np.exp(-T[:, None] / d * np.minimum(pos, d - 1 - pos))
    mask = rng.random((NP, d)) <= prof
    mask[np.arange(NP), rng.integers(0, d, NP)] = True
    return np.where(mask, V, E), F, cr, T, ops


def test_ebo_trials_in_distribution() -> None:
    NP, d = 8, 4
    E = _population(7, NP, d)
    A = _population(8, 3, d)
    m_f, m_cr = np.array([0.4, 0.7]), np.array([0.3, 0.8])
    m_t, m_freq = np.array([0.1, 0.3]), np.array([0.5, 0.5])
    p0 = np.array([0.6, 0.4])
    lo, hi = np.zeros(d), np.ones(d)
    rk = np.random.default_rng(40)  # the handle is valid while rk lives
    h = generator_handle(rk)
    rp = np.random.default_rng(41)
    ka = [ebo_trials(h, E, A, m_f, m_cr, m_t, m_freq, p0, lo, hi, 3.0, 100.0, False, 2) for _ in range(REPS)]
    pa = [_ebo_plain(rp, E, A, m_f, m_cr, m_t, m_freq, p0[0], lo, hi, 2) for _ in range(REPS)]
    for jk, jp, what in ((0, 0, "U"), (1, 1, "F"), (2, 2, "cr"), (3, 3, "T")):
        _assert_same(np.array([r[jk] for r in ka]), np.array([r[jp] for r in pa]), f"ebo_trials {what}")
    _assert_same_counts(np.concatenate([r[5] for r in ka]), np.concatenate([r[4] for r in pa]), "ebo_trials ops")
    wrong = np.array([_ebo_plain(rp, E, A, m_f * 0.5, m_cr, m_t, m_freq, p0[0], lo, hi, 2)[0] for _ in range(REPS)])
    assert _differs(np.array([r[0] for r in ka]), wrong)  # half the scale factor: told apart


# ------------------------------------------------------------------ EA4eig: CoBiDE and jSO
def _ea_binomial(rng, X, V, CR):
    """EA4eig's binomial crossover: ``V`` where ``U < CR``; a row that took nothing gets one
    random coordinate of ``V``."""
    n, d = X.shape
    take = rng.random((n, d)) < CR[:, None]
    none = ~take.any(axis=1)
    take[np.flatnonzero(none), rng.integers(0, d, int(none.sum()))] = True
    return np.where(take, V, X)


def _cobide_plain(rng, P, CBF, CBCR, lo, hi):
    n = P.shape[0]
    R = distinct_indices(rng, n, (n, n, n))
    V = mirror(P[R[:, 0]] + CBF[:, None] * (P[R[:, 1]] - P[R[:, 2]]), lo, hi)
    return mirror(_ea_binomial(rng, P, V, CBCR), lo, hi)


def test_ea_cobide_trials_in_distribution() -> None:
    n, d = 7, 3
    P = _population(9, n, d)
    CBF, CBCR = np.linspace(0.5, 1.0, n), np.linspace(0.1, 0.95, n)
    lo, hi = np.zeros(d), np.ones(d)
    no_basis = np.empty((0, 0))
    rk = np.random.default_rng(50)  # the handle is valid while rk lives
    h = generator_handle(rk)
    rp = np.random.default_rng(51)
    A = np.array([ea_cobide_trials(h, P, CBF, CBCR, no_basis, lo, hi, False) for _ in range(REPS)])
    B = np.array([_cobide_plain(rp, P, CBF, CBCR, lo, hi) for _ in range(REPS)])
    _assert_same(A, B, "ea_cobide_trials")
    W = np.array([_cobide_plain(rp, P, CBF * 0.5, CBCR, lo, hi) for _ in range(REPS)])
    assert _differs(A, W)


def _truncated_normal(rng, mu, lo_open: bool):
    """``N(mu, 0.1)`` redrawn until it lies in ``(0, 1]`` (``lo_open``) or ``[0, 1]``."""
    x = mu + 0.1 * rng.standard_normal(mu.shape)
    while True:
        bad = ~((x > 0.0) & (x <= 1.0)) if lo_open else ~((x >= 0.0) & (x <= 1.0))
        if not bad.any():
            return x
        x[bad] = mu[bad] + 0.1 * rng.standard_normal(int(bad.sum()))


def _ide_plain(rng, P, CBCR, B, lo, hi, ps, stage2, *, keep_inferior: bool = False, fo_rank_of_i: bool = False):
    """IDE's trials (Tang, Dong & Liu 2015, as EA4eig runs them) on the fitness-sorted ``P``:
    rank ``j`` is row ``j``. ``keep_inferior`` and ``fo_rank_of_i`` are wrong versions (no
    redraw of an inferior ``r1``; ``Fo`` centred on the rank of ``i`` instead of ``o``)."""
    n, d = P.shape
    rows = np.arange(n)
    if stage2:  # o, r1, r2, r3 distinct and != i
        R = distinct_indices(rng, n, (n, n, n, n))
        o, r1, r2, r3 = R[:, 0], R[:, 1], R[:, 2], R[:, 3]
    else:  # o = i; r1, r2, r3 distinct and != i
        R = distinct_indices(rng, n, (n, n, n))
        o, r1, r2, r3 = rows, R[:, 0], R[:, 1], R[:, 2]
    high = int(np.floor(ps * n))
    inferior = (o + 1 > high) & (r1 + 1 > high)
    if not keep_inferior:  # an inferior pair: r1 from the first high - 1 ranks
        r1 = np.where(inferior, rng.integers(0, max(high - 1, 1), n), r1)
    Fo = _truncated_normal(rng, ((rows if fo_rank_of_i else o) + 1.0) / n, lo_open=True)[:, None]
    base = np.where(stage2 & (rng.random(n) < 0.5), rows, o)
    X3 = np.where(rng.random((n, d)) < 0.1 * ps, lo + rng.random((n, d)) * (hi - lo), P[r3])
    V = P[base] + Fo * (P[r1] - P[o]) + Fo * (P[r2] - X3)
    if B.shape[0]:  # eigen crossover with CoBiDE's CR, then zrcad
        return mirror(_ea_binomial(rng, P @ B, V @ B, CBCR) @ B.T, lo, hi)
    CR = _truncated_normal(rng, (rows + 1.0) / n, lo_open=False)
    U = binomial_crossover(rng, P, V, CR)
    out = (U < lo) | (U > hi)
    return np.where(out, lo + rng.random((n, d)) * (hi - lo), U)  # random reset of what left the box


@pytest.mark.parametrize(("stage2", "ps", "eig"), [(False, 0.3, False), (True, 0.5, False), (True, 0.3, True)])
def test_ea_ide_trials_in_distribution(stage2: bool, ps: float, eig: bool) -> None:
    n, d = 8, 3
    P = _population(15, n, d)
    lo, hi = np.zeros(d), np.ones(d)
    CBCR = np.linspace(0.1, 0.9, n)
    B = np.linalg.qr(np.random.default_rng(16).standard_normal((d, d)))[0] if eig else np.empty((0, 0))
    rk = np.random.default_rng(70)  # the handle is valid while rk lives
    h = generator_handle(rk)
    rp = np.random.default_rng(71)
    A = np.array([ea_ide_trials(h, P, CBCR, B, lo, hi, False, ps, stage2) for _ in range(REPS)])
    Bp = np.array([_ide_plain(rp, P, CBCR, B, lo, hi, ps, stage2) for _ in range(REPS)])
    what = f"ea_ide_trials (stage {2 if stage2 else 1}, ps = {ps}, {'eigen' if eig else 'binomial'} crossover)"
    _assert_same(A, Bp, what)
    assert np.all((A >= lo) & (A <= hi))
    # the comparison has power: each wrong version is told apart
    if not stage2:  # with ps = 0.3 most pairs (i, r1) are inferior: r1 must come from rank 1
        W = np.array([_ide_plain(rp, P, CBCR, B, lo, hi, ps, stage2, keep_inferior=True) for _ in range(REPS)])
    else:
        W = np.array([_ide_plain(rp, P, CBCR, B, lo, hi, ps, stage2, fo_rank_of_i=True) for _ in range(REPS)])
    assert _differs(A, W)


def _jso_plain(rng, P, Arch, order, M_F, M_CR, t, lo, hi):
    n = P.shape[0]
    s = rng.integers(0, M_F.size, n)
    CR = np.where(M_CR[s] == -1.0, 0.0, np.clip(M_CR[s] + np.sqrt(0.1) * rng.standard_normal(n), 0.0, 1.0))
    CR = np.maximum(CR, 0.7) if t < 0.25 else (np.maximum(CR, 0.6) if t < 0.5 else CR)
    F = sample_cauchy_f(rng, M_F[s])
    F = np.minimum(F, 0.7) if t < 0.6 else F
    wf = 0.7 if t < 0.2 else (0.8 if t < 0.4 else 1.2)
    n_pb = min(max(2, int(np.ceil((0.25 - 0.125 * t) * n))), n)
    pb = order[rng.integers(0, n_pb, n)]
    R = distinct_indices(rng, n, (n, n + Arch.shape[0]))
    PA = np.vstack([P, Arch])
    V = P + wf * F[:, None] * (P[pb] - P) + F[:, None] * (P[R[:, 0]] - PA[R[:, 1]])
    return mirror(_ea_binomial(rng, P, V, CR), lo, hi), F, CR


@pytest.mark.parametrize("t", [0.1, 0.7])
def test_ea_jso_trials_in_distribution(t: float) -> None:
    n, d = 8, 3
    P = _population(12, n, d)
    Arch = _population(13, 3, d)
    order = np.argsort(np.random.default_rng(14).random(n), kind="mergesort")
    M_F, M_CR = np.array([0.3, 0.5, 0.9]), np.array([0.8, 0.4, -1.0])
    lo, hi = np.zeros(d), np.ones(d)
    no_basis, cbcr = np.empty((0, 0)), np.full(n, 0.5)
    rk = np.random.default_rng(60)  # the handle is valid while rk lives
    h = generator_handle(rk)
    rp = np.random.default_rng(61)
    ka = [ea_jso_trials(h, P, Arch, order, M_F, M_CR, t, cbcr, no_basis, lo, hi, False, False) for _ in range(REPS)]
    pa = [_jso_plain(rp, P, Arch, order, M_F, M_CR, t, lo, hi) for _ in range(REPS)]
    for j, what in ((0, "U"), (1, "F"), (2, "CR")):
        _assert_same(np.array([r[j] for r in ka]), np.array([r[j] for r in pa]), f"ea_jso_trials {what} (t = {t})")
    wrong = np.array([_jso_plain(rp, P, Arch, order, M_F * 0.8, M_CR, t, lo, hi)[1] for _ in range(REPS)])
    assert _differs(np.array([r[1] for r in ka]), wrong)
