"""The compiled bounded local search near and at its bounds, against SciPy's SLSQP and L-BFGS-B.

A search that ends ``"converged"`` must be at a first-order point: its projected gradient,
computed here independently by central differences, is small. Many random starts per case
(seeded), most a hair inside a bound (``hi - 3e-8``, a few ulps) or on it: the
configuration in which the search used to take a step of ~1e-17 into the bound, fail its
line search and report convergence far from the minimum.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
import pytest
from scipy.optimize import minimize
from threadpoolctl import threadpool_limits

from uavcore.optim import Evaluator
from uavcore.optim.local import capped_local_search, compiled_local_search
from uavcore.optim.problems import CompiledObjective, CompiledProblem

DIM = 6
N_STARTS = 60
TOL = 1e-8  # the searches' tolerance (OptimalityTolerance / SLSQP ftol)
MAX_EVALS = 3000  # the same per-search budget for all three
PG_TOL = 1e-6  # independent projected gradient of a "converged" result, relative to max(1, ||g(x0)||_inf)
F_TOL = 1e-7  # final f no worse than the better SciPy result by more than F_TOL * max(1, |f|)


# ---------------------------------------------------------------- one compiled kernel for every case
@nb.njit(cache=True)
def _cost(x, args):
    kind, A, c = args
    n = x.shape[0]
    s = 0.0
    if kind == 0:  # quadratic (x - c)' A (x - c)
        for i in range(n):
            t = 0.0
            for k in range(n):
                t += A[i, k] * (x[k] - c[k])
            s += (x[i] - c[i]) * t
    else:  # Rosenbrock, its minimum at c (unbounded)
        for i in range(n - 1):
            s += 100.0 * (x[i + 1] - x[i] ** 2) ** 2 + (c[i] - x[i]) ** 2
    return s


@nb.njit(cache=True)
def _cost_batch(X, args, out):
    for r in range(X.shape[0]):
        out[r] = _cost(X[r], args)


_rng = np.random.default_rng(7)
_Q, _ = np.linalg.qr(_rng.standard_normal((DIM, DIM)))
_ROT = _Q @ np.diag(np.logspace(0, 3, DIM)) @ _Q.T  # rotated ellipsoid, condition number 1e3
_SEP = np.diag(np.logspace(0, 2, DIM))
_ONES = np.ones(DIM)

CASES = {  # name: (kind, A, c, lower, upper); whether bounds are active at the minimum
    "ellipsoid_inside": (0, _ROT, np.linspace(-0.8, 0.9, DIM), -2.0, 2.0),  # inactive
    "ellipsoid_active": (0, _ROT, np.array([-2.6, -0.5, 0.4, 2.9, 1.2, 3.3]), -2.0, 2.0),  # active
    "separable_mixed": (0, _SEP, np.array([-3.0, 3.0, 0.5, -2.5, 2.2, 0.1]), -2.0, 2.0),  # 2 at lo, 2 at hi
    "corner": (0, np.diag(np.tile([1.0, 2.0], DIM // 2)), np.full(DIM, 2.0), -1.0, 1.0),  # all at hi
    "rosenbrock_inside": (1, np.zeros((1, 1)), _ONES, 0.0, 2.0),  # inactive
    "rosenbrock_active": (1, np.zeros((1, 1)), _ONES, 0.0, 0.8),  # active
}


def _problem(name: str) -> CompiledProblem:
    kind, A, c, lo, hi = CASES[name]
    obj = CompiledObjective(_cost, _cost_batch, (np.int64(kind), np.ascontiguousarray(A, dtype=np.float64),
                                                 np.asarray(c, dtype=np.float64)))
    return CompiledProblem(obj, np.full(DIM, lo), np.full(DIM, hi), name)


def _starts(lo: float, hi: float, seed: int) -> np.ndarray:
    """Uniform starts; in four of every five, one to three coordinates a hair inside a bound
    (3e-8, 1e-11, four ulps) or exactly on it."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(lo, hi, (N_STARTS, DIM))
    for k in range(N_STARTS):
        if k % 5 == 0:
            continue
        for j in rng.choice(DIM, int(rng.integers(1, 4)), replace=False):
            b, inward = (hi, -1.0) if rng.random() < 0.5 else (lo, 1.0)
            gap = [3e-8, 1e-11, 4 * np.spacing(max(abs(b), 1.0)), 0.0][k % 5 - 1]
            X[k, j] = b + inward * gap
    return X


# ---------------------------------------------------------------- independent checks and the oracles
def _grad(prob: CompiledProblem, x: np.ndarray) -> np.ndarray:
    """Central differences (one-sided at a bound), step 1e-6: a gradient independent of the searches'."""
    lo, hi = prob.lower, prob.upper
    X = np.repeat(x[None, :], 2 * DIM, axis=0)
    for i in range(DIM):
        h = 1e-6 * max(1.0, abs(x[i]))
        X[i, i] = min(x[i] + h, hi[i])
        X[DIM + i, i] = max(x[i] - h, lo[i])
    f = prob.evaluate(X)
    return (f[:DIM] - f[DIM:]) / (np.diag(X[:DIM]) - np.diag(X[DIM:]))


def _pg(prob: CompiledProblem, x: np.ndarray) -> float:
    """The projected gradient ``max |x - P(x - g)|`` (L-BFGS-B's measure; ``P`` the projection onto
    the box) with the independent gradient :func:`_grad`."""
    return float(np.max(np.abs(x - np.clip(x - _grad(prob, x), prob.lower, prob.upper))))


def _lbfgsb(prob: CompiledProblem, x0: np.ndarray, fd: str) -> float:
    """scipy's L-BFGS-B on the same budget, with the search's finite differences (each gradient
    one batch: forward, backwards at an upper bound; or central, one-sided at a bound); the
    best value it evaluated."""
    lo, hi = prob.lower, prob.upper
    seen = {"n": 0, "f": math.inf}

    class Cap(Exception):
        pass

    def values(X: np.ndarray) -> np.ndarray:
        if seen["n"] + X.shape[0] > MAX_EVALS:
            raise Cap
        seen["n"] += X.shape[0]
        f = prob.evaluate(np.clip(X, lo, hi))
        seen["f"] = min(seen["f"], float(f.min()))
        return f

    def fun_grad(x: np.ndarray) -> tuple[float, np.ndarray]:
        x = np.clip(x, lo, hi)
        central = fd == "central"
        h = (np.finfo(float).eps ** (1 / 3) if central else math.sqrt(np.finfo(float).eps)) * np.maximum(abs(x), 1.0)
        h = np.where(x + h <= hi, h, -h)
        pair = (x + h <= hi) & (x - h >= lo) if central else np.zeros(DIM, dtype=bool)
        X = np.vstack([x[None, :], x + np.diag(h), (x - np.diag(h))[pair]])
        f = values(X)
        g = (f[1:DIM + 1] - f[0]) / h
        g[pair] = (f[1:DIM + 1][pair] - f[DIM + 1:]) / (2 * h[pair])
        return float(f[0]), g

    try:
        minimize(fun_grad, x0, method="L-BFGS-B", jac=True, bounds=list(zip(lo, hi)),
                 options={"maxfun": MAX_EVALS, "maxiter": 1000, "ftol": 1e-15, "gtol": 1e-12})
    except Cap:
        pass
    return seen["f"]


def _slsqp(prob: CompiledProblem, x0: np.ndarray, fd: str) -> float:
    ev = Evaluator(prob, 10 * MAX_EVALS)
    return capped_local_search(ev, x0, prob.lower, prob.upper, method="SLSQP", max_evals=MAX_EVALS, max_iter=1000,
                               tol=TOL, step_tol=1e-14, fd=fd).f


@pytest.fixture(autouse=True)
def _one_blas_thread():
    """scipy's solvers call BLAS on 6-vectors: threads only cost time here."""
    with threadpool_limits(1):
        yield


@pytest.mark.parametrize("fd", ["forward", "central"])
@pytest.mark.parametrize("name", list(CASES))
def test_converged_means_stationary_and_no_worse_than_scipy(name: str, fd: str) -> None:
    prob = _problem(name)
    lo, hi = prob.lower, prob.upper
    starts = _starts(float(lo[0]), float(hi[0]), seed=list(CASES).index(name))
    false_converged, worse = [], []
    statuses: dict[str, int] = {}
    for k, x0 in enumerate(starts):
        ev = Evaluator(prob, 10 * MAX_EVALS)
        r = compiled_local_search(ev, x0, lo, hi, max_evals=MAX_EVALS, max_iter=1000, tol=TOL, step_tol=1e-14,
                                  fd=fd)
        statuses[r.stopped] = statuses.get(r.stopped, 0) + 1
        assert r.nfev == ev.nfev <= MAX_EVALS and r.f == ev.best_f
        assert np.all(r.x >= lo) and np.all(r.x <= hi)
        assert r.stopped in ("converged", "stalled", "line_search"), (k, r)  # not the budget nor max_iter
        scale = max(1.0, float(np.max(np.abs(_grad(prob, np.clip(x0, lo, hi))))))
        pg = _pg(prob, r.x) / scale
        if r.stopped == "converged" and pg > PG_TOL:
            false_converged.append((k, r.f, pg))
        f_ref = min(_slsqp(prob, x0, fd), _lbfgsb(prob, x0, fd))
        if r.f > f_ref + F_TOL * max(1.0, abs(f_ref)):
            worse.append((k, r.f, f_ref, r.stopped, pg))
    assert not false_converged, (statuses, false_converged)
    assert not worse, (statuses, worse)
