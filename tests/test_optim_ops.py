"""Unit tests of the optimizer operators (``uavcore.optim.ops``) and of their NumPy oracles
(``optim_oracles``)."""

import math

import numpy as np
import optim_oracles as C
import pytest

from uavcore.optim.algorithms.pso import pso_move
from uavcore.optim.ops.mutation import current_to_pbest_bin, de_rand1_bin
from uavcore.optim.ops.parameters import shade_parameters
from uavcore.optim.ops.schedules import lpsr_agsk, lpsr_linear


def test_midpoint_repair_uses_parent_and_bound():
    lo, hi = np.array([0.0, -1.0]), np.array([1.0, 1.0])
    P = np.array([[0.5, 0.0], [0.2, 0.8]])
    V = np.array([[-3.0, 5.0], [0.3, 0.4]])
    R = C.midpoint_repair(V, P, lo, hi)
    assert np.allclose(R, [[0.25, 0.5], [0.3, 0.4]])
    assert np.all(R >= lo) and np.all(R <= hi)
    assert V[0, 0] == -3.0  # input untouched
    with pytest.raises(ValueError, match="shape"):
        C.midpoint_repair(V, P[:1], lo, hi)


def test_distinct_indices_are_distinct_and_in_pools():
    rng = np.random.default_rng(0)
    R = C.distinct_indices(rng, 50, (50, 70, 50))
    i = np.arange(50)
    assert np.all(R[:, 0] != i) and np.all(R[:, 1] != i) and np.all(R[:, 2] != i)
    assert np.all(R[:, 0] != R[:, 1]) and np.all(R[:, 2] != R[:, 0]) and np.all(R[:, 2] != R[:, 1])
    assert R[:, 0].max() < 50 and R[:, 1].max() < 70
    assert R[:, 1].max() >= 50  # the archive part of the pool is used
    r1, r2 = C.draw_r1r2(rng, 4, 0)
    assert np.all(r1 != r2)
    with pytest.raises(ValueError, match="pool"):
        C.distinct_indices(rng, 3, (3, 3, 3))


def test_pbest_choice_among_top():
    rng = np.random.default_rng(1)
    f = rng.random(100)
    order = np.argsort(f)
    idx = C.pbest_indices(rng, order, 0.11)
    assert set(idx) <= set(order[:11])
    idx2 = C.pbest_indices(rng, order, 0.0)  # at least 2
    assert set(idx2) <= set(order[:2]) and len(set(idx2)) == 2


def test_binomial_crossover_forces_one_gene():
    rng = np.random.default_rng(2)
    X, V = np.zeros((200, 5)), np.ones((200, 5))
    U = C.binomial_crossover(rng, X, V, 0.0)
    assert np.all(U.sum(axis=1) == 1)
    assert np.all(C.binomial_crossover(rng, X, V, 1.0) == 1)


def test_archive_dedup_truncation_resize():
    rng = np.random.default_rng(3)
    A = C.Archive(2, 5)
    A.add(np.array([[1.0, 2.0], [1.0, 2.0], [3.0, 4.0]]), np.array([1.0, 1.0, 2.0]), rng)
    assert len(A) == 2
    A.add(np.array([[3.0, 4.0], [5.0, 6.0]]), None, rng)  # [3, 4] is already stored
    assert len(A) == 3 and sorted(map(tuple, A.X)) == [(1.0, 2.0), (3.0, 4.0), (5.0, 6.0)]
    A.add(rng.random((10, 2)), None, rng)
    assert len(A) == 5
    A.resize(3, rng)
    assert len(A) == 3 and A.capacity == 3
    A.add(np.empty((0, 2)), None, rng)
    assert len(A) == 3


def test_lpsr_schedules():
    assert lpsr_linear(0, 1000, 180, 4) == 180
    assert lpsr_linear(1000, 1000, 180, 4) == 4
    assert lpsr_linear(500, 1000, 180, 4) == 92
    assert lpsr_agsk(0, 1000, 100, 12) == 100
    assert lpsr_agsk(1000, 1000, 100, 12) == 12
    t = 0.3
    assert lpsr_agsk(300, 1000, 100, 12) == round((12 - 100) * t ** (1 - t) + 100)


def test_weighted_lehmer_mean():
    v, w = np.array([0.2, 0.8]), np.array([1.0, 3.0])
    wn = w / w.sum()
    assert math.isclose(C.weighted_lehmer_mean(v, w), float(np.sum(wn * v**2) / np.sum(wn * v)))
    assert math.isclose(C.weighted_lehmer_mean(v, np.zeros(2)), (0.04 + 0.64) / 1.0)
    with pytest.raises(ValueError):
        C.weighted_lehmer_mean(np.array([]), np.array([]))


def test_cauchy_and_normal_sampling():
    rng = np.random.default_rng(4)
    F = C.sample_cauchy_f(rng, np.full(10_000, 0.5))
    assert np.all(F > 0) and np.all(F <= 1) and 0.45 < np.median(F) < 0.6
    CR = C.sample_normal_cr(rng, np.array([0.5] * 5 + [-1.0] * 5))
    assert np.all(CR >= 0) and np.all(CR <= 1) and np.all(CR[5:] == 0)


def test_success_memory_update_and_terminal():
    m = C.SuccessMemory(H=3)
    assert not m.update(np.array([]), np.array([]), np.array([]))
    assert m.k == 0
    assert m.update(np.array([0.6, 0.9]), np.array([0.0, 0.0]), np.array([1.0, 1.0]))
    assert m.M_CR[0] == -1.0 and m.k == 1
    assert math.isclose(m.M_F[0], (0.36 + 0.81) / 1.5)
    m.update(np.array([0.5]), np.array([0.4]), np.array([2.0]))
    m.update(np.array([0.5]), np.array([0.4]), np.array([2.0]))
    assert m.k == 0  # wrapped
    m.update(np.array([0.5]), np.array([0.4]), np.array([2.0]))
    assert m.M_CR[0] == -1.0  # terminal stays terminal
    j = C.SuccessMemory(H=5, n_cycled=4, blend_with_old=True, init_f=0.3, init_cr=0.8, cr_mean="arithmetic")
    for _ in range(4):
        j.update(np.array([0.5]), np.array([0.6]), np.array([1.0]))
    assert j.k == 0 and j.M_F[4] == 0.3 and math.isclose(j.M_F[0], 0.4) and math.isclose(j.M_CR[0], 0.7)


def test_cma_state_constants_and_convergence_on_sphere():
    N, lam = 10, 20
    s = C.CMAState(np.full(N, 3.0), 1.0, lam)
    assert s.mu == 10 and math.isclose(s.weights.sum(), 1.0)
    assert math.isclose(s.cs, (s.mueff + 2) / (N + s.mueff + 5))
    rng = np.random.default_rng(5)
    for _ in range(300):
        X = s.sample(rng, lam)
        f = np.sum(X**2, axis=1)
        assert s.update(X[np.argsort(f)])
    assert np.linalg.norm(s.mean) < 1e-6
    s.set_population_size(10)
    assert s.mu == 5 and len(s.weights) == 5
    with pytest.raises(ValueError):
        C.CMAState(np.zeros(3), -1.0, 10)


def test_compiled_repair_crossover_and_bounds():

    rng = np.random.default_rng(6)
    lo, hi = np.array([0.0, -1.0, 10.0]), np.array([1.0, 1.0, 20.0])
    X = lo + rng.random((40, 3)) * (hi - lo)
    U = de_rand1_bin(rng, X, 2.0, 1.0, lo, hi)  # large F: many repairs
    assert np.all(U >= lo) and np.all(U <= hi)
    # CR = 0: exactly one coordinate (jrand) changes per row
    U0 = de_rand1_bin(rng, X, 0.5, 0.0, lo, hi)
    assert np.all((U0 != X).sum(axis=1) <= 1)
    # given mutants are repaired against the parent: far below -> (parent + lo) / 2
    V = np.full_like(X, -1e9)
    Ug = current_to_pbest_bin(rng, X, X, np.argsort(X[:, 0]), 4, np.full(40, 0.5), np.ones(40), lo, hi,
                                 V, np.ones(40, dtype=np.bool_))
    np.testing.assert_allclose(Ug, (X + lo) / 2)
    slots, F, CR = shade_parameters(rng, np.full(5, 0.5), np.array([0.5, -1.0, 0.5, 0.5, 0.5]), 2000, 0.0, 0.0)
    assert np.all(F > 0) and np.all(F <= 1) and np.all((CR >= 0) & (CR <= 1))
    assert np.all(CR[slots == 1] == 0) and set(np.unique(slots)) == set(range(5))


def test_pso_move_resets_inside_band():

    rng = np.random.default_rng(7)
    lo, hi = np.zeros(4), np.full(4, 10.0)
    pos = np.full((50, 4), 9.9)
    vel = np.full((50, 4), 5.0)
    pso_move(rng, pos, vel, pos.copy(), np.full(4, 9.9), 1.0, 0.0, 0.0, np.full(4, 5.0), lo, hi, 0.25)
    assert np.all(pos <= 10.0) and np.all(pos >= 10.0 - 2.5)  # reset into ub - 0.25 range U


def test_cec_box_is_written_once_and_only_with_the_bug():
    from uavcore.optim.ops.bounds import CEC_BOX, repair_box

    lo, hi = np.zeros(3), np.ones(3)
    assert repair_box(lo, hi, False) == (lo, hi)
    blo, bhi = repair_box(lo, hi, True)
    assert CEC_BOX == 100.0 and blo.tolist() == [-100.0] * 3 and bhi.tolist() == [100.0] * 3
