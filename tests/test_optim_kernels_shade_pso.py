"""The fused per-generation kernels of LSHADE, ELSHADE-SPACMA and PSO and the compiled SHADE
operators of ``uavcore.optim.ops`` (archive, memory, reduction, CMA update).

Each compiled operator is checked against its NumPy oracle in ``optim_oracles``, and the runs
against the run-level contract (same seed => same result, exact budget, points inside the box).
"""

from __future__ import annotations

import numpy as np
import optim_oracles as C
import pytest

from uavcore.optim.ops.archive import archive_add, archive_truncate
from uavcore.optim.ops.cma import cma_update
from uavcore.optim.ops.memory import memory_update
from uavcore.optim.ops.rng import generator_handle, handle_random
from uavcore.optim.ops.selection import keep_best
from uavcore.optim.registry import make_optimizer


def test_generator_handle_draws_from_the_run_generator():
    a, b = np.random.default_rng(11), np.random.default_rng(11)
    h = generator_handle(a)
    np.testing.assert_array_equal(handle_random(h, 17), b.random(17))
    # the handle advanced a's own state: both continue identically
    assert a.random() == b.random()
    np.testing.assert_array_equal(handle_random(h, 3), b.random(3))
    with pytest.raises(TypeError, match="Generator"):
        generator_handle(np.random.RandomState(1))  # type: ignore[arg-type]


@pytest.mark.parametrize("case", ["plain", "inf_weight", "zero_weights", "zero_cr", "terminal_slot"])
def test_memory_update_matches_success_memory(case):
    rng = np.random.default_rng(3)
    n = 9
    S_F, S_CR, W = rng.random(n), rng.random(n), rng.random(n) * 10
    if case == "inf_weight":
        W[[2, 5]] = np.inf
    elif case == "zero_weights":
        W[:] = 0.0
    elif case == "zero_cr":
        S_CR[:] = 0.0
    ref = C.SuccessMemory(4)
    ref.M_F[:] = rng.random(4)
    ref.M_CR[:] = rng.random(4)
    ref.k = 3
    if case == "terminal_slot":
        ref.M_CR[3] = -1.0
    M_F, M_CR = ref.M_F.copy(), ref.M_CR.copy()
    ref.update(S_F, S_CR, W)
    # padding beyond n must be ignored
    k = memory_update(M_F, M_CR, 3, np.r_[S_F, 7.0], np.r_[S_CR, 7.0], np.r_[W, 7.0], n)
    assert k == ref.k == 0
    np.testing.assert_allclose(M_F, ref.M_F, rtol=1e-12)
    np.testing.assert_allclose(M_CR, ref.M_CR, rtol=1e-12)
    assert memory_update(M_F, M_CR, 1, S_F, S_CR, W, 0) == 1  # no successes: nothing changes
    np.testing.assert_allclose(M_F, ref.M_F, rtol=1e-12)


def _rows(A: np.ndarray) -> list[bytes]:
    return [r.tobytes() for r in A]  # bitwise, so that -0.0 and 0.0 differ


def test_archive_add_drops_duplicates_keeps_order_and_truncates():
    rng = np.random.default_rng(4)
    D = 3
    base = rng.random((6, D))
    X = np.vstack([base[:4], base[1], base[4:], base[0], [[0.0, -0.0, 1.0]], [[0.0, 0.0, 1.0]]])
    A = np.empty((40, D))
    hA = np.empty(40, dtype=np.uint64)
    ref = C.Archive(D, 40)
    # first batch: rows 0..3 (unique)
    nA = archive_add(rng, A, hA, 0, 40, X, np.arange(4), 4)
    ref.add(X[:4], None, rng)
    assert nA == 4 and _rows(A[:nA]) == _rows(ref.X)
    # second batch repeats base[1] and base[0] (already stored) and has a -0.0 / 0.0 pair (distinct bits)
    sel = np.arange(4, X.shape[0])
    nA = archive_add(rng, A, hA, nA, 40, X, sel, sel.size)
    ref.add(X[sel], None, rng)
    assert nA == len(ref) == 8
    assert _rows(A[:nA]) == _rows(ref.X)
    # truncation keeps a uniform subset of the stored rows, in their order
    before = _rows(A[:nA])
    kept_counts = np.zeros(nA)
    for _ in range(400):
        A2, h2 = A.copy(), hA.copy()
        m = archive_truncate(rng, A2, h2, nA, 3)
        assert m == 3
        idx = [before.index(r) for r in _rows(A2[:m])]
        assert idx == sorted(idx) and len(set(idx)) == 3
        kept_counts[idx] += 1
        np.testing.assert_array_equal(h2[:m], hA[idx])
    np.testing.assert_allclose(kept_counts / 400, 3 / nA, atol=0.1)
    assert archive_truncate(rng, A, hA, nA, 100) == nA


def test_keep_best_is_a_stable_ranking_in_original_order():
    rng = np.random.default_rng(5)
    f = rng.integers(0, 5, 30).astype(float)  # many ties
    X = rng.random((30, 2))
    keep = np.sort(np.argsort(f, kind="stable")[:11])
    X2, f2 = X.copy(), f.copy()
    assert keep_best(X2, f2, 30, 11) == 11
    np.testing.assert_array_equal(X2[:11], X[keep])
    np.testing.assert_array_equal(f2[:11], f[keep])
    assert keep_best(X2, f2, 11, 20) == 11


@pytest.mark.parametrize("lam", [40, 17])
def test_cma_update_matches_cmastate_legacy(lam):
    rng = np.random.default_rng(8)
    N = 5
    ref = C.CMAState(rng.random(N), 0.5, 60, hsig_rule="legacy")
    mean, pc, ps, Cm = ref.mean.copy(), ref.pc.copy(), ref.ps.copy(), ref.C.copy()
    B, Dv, inv = ref.B.copy(), ref.D.copy(), ref.invsqrtC.copy()
    cm = np.array([ref.sigma, 0.0, 0.0])
    consts = np.array([ref.cc, ref.cs, ref.c1, ref.cmu, ref.damps, ref.chiN])
    counteval = 60
    for _ in range(6):
        Xs = ref.mean + 0.3 * rng.standard_normal((lam, N)) * np.arange(1, N + 1)
        ref.set_population_size(lam)
        ok_ref = ref.update(Xs, counteval=counteval)
        ok = cma_update(Xs, lam, counteval, (mean, pc, ps, Cm, B, Dv, inv, cm, consts))
        assert ok == ok_ref
        np.testing.assert_allclose(mean, ref.mean, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(ps, ref.ps, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(pc, ref.pc, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(Cm, ref.C, rtol=1e-9, atol=1e-12)
        assert cm[0] == pytest.approx(ref.sigma, rel=1e-10)
        assert cm[2] == ref.eigeneval
        # eigenvectors may differ in sign: compare the reconstructions
        np.testing.assert_allclose((B * Dv**2) @ B.T, (ref.B * ref.D**2) @ ref.B.T, rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(inv, ref.invsqrtC, rtol=1e-8, atol=1e-10)
        counteval += lam
    # a non-finite covariance switches the state off (like CMAState.decompose)
    Cm[0, 0] = np.nan
    cm[2] = -1e9
    assert not cma_update(Xs, lam, counteval, (mean, pc, ps, Cm, B, Dv, inv, cm, consts))


class _Recorder:
    """A box problem that records every evaluated row (sphere shifted off-centre)."""

    def __init__(self, dim: int) -> None:
        self.dim = dim
        self.lower = np.full(dim, -5.0)
        self.upper = np.full(dim, 5.0)
        self.rows: list[np.ndarray] = []

    def evaluate(self, X: np.ndarray) -> np.ndarray:
        self.rows.append(np.array(X, copy=True))
        return np.sum((X - 4.2) ** 2, axis=1)


@pytest.mark.parametrize("name,opts", [("LSHADE", {}), ("LSHADE", {"preset": "paper"}),
                                        ("ELSHADE-SPACMA", {}), ("ELSHADE-SPACMA", {"cma_init": "unit_cube"}),
                                        ("PSO", {"pop_size": 23})])
def test_fused_runs_contract(name, opts):
    budget = 3 * 1000 + 7  # LPSR down to the minimum and a truncated last batch
    p1, p2 = _Recorder(6), _Recorder(6)
    r1 = make_optimizer(name, **opts).minimize(p1, budget, 5)
    r2 = make_optimizer(name, **opts).minimize(p2, budget, 5)
    assert r1.nfev == budget and r1.f == r2.f and np.array_equal(r1.x, r2.x)
    pts = np.vstack(p1.rows)
    assert np.all(pts >= -5.0) and np.all(pts <= 5.0)
    assert r1.f < 1.0  # the optimum 0 at 4.2 (inside the box) is approached
    assert make_optimizer(name, **opts).minimize(_Recorder(6), budget, 6).f != r1.f
