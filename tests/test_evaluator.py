"""The evaluator's fast path (``evaluate_min``): the same values, counts, best points and
histories as the plain path (``evaluate`` copied and reduced by the evaluator)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import uavcore
from uavcore.errors import NonFiniteCostWarning
from uavcore.optim import OPTIMIZERS, make_optimizer
from uavcore.optim.evaluator import Evaluator
from uavcore.optim.problems import FunctionProblem, SupportsEvaluateMin


class PlainPath:
    """``problem`` without ``evaluate_min``: everything else (compiled objective, waypoints,
    description) forwarded, so the optimizers take the same paths except the evaluator's."""

    def __init__(self, problem: uavcore.Problem) -> None:
        self._p = problem
        self.lower, self.upper, self.dim = problem.lower, problem.upper, problem.dim
        self.name, self.n_waypoints = problem.name, problem.n_waypoints

    def evaluate(self, X: np.ndarray) -> np.ndarray:
        return self._p.evaluate(X)

    def compiled_objective(self):  # noqa: ANN201 - forwarded
        return self._p.compiled_objective()

    def describe(self, x: np.ndarray):  # noqa: ANN201 - forwarded
        return self._p.describe(x)


@pytest.fixture(scope="module")
def uav() -> uavcore.Problem:
    return uavcore.Problem(uavcore.load_instance(3), 5, parallel=False)


def test_problem_has_the_fast_path_and_the_plain_wrapper_not(uav: uavcore.Problem) -> None:
    assert isinstance(uav, SupportsEvaluateMin)
    assert not isinstance(PlainPath(uav), SupportsEvaluateMin)
    assert Evaluator(uav, 10)._evaluate_min is not None
    assert Evaluator(PlainPath(uav), 10)._evaluate_min is None


@pytest.mark.parametrize("name", list(OPTIMIZERS))
def test_fast_and_plain_paths_give_the_same_run(name: str, uav: uavcore.Problem) -> None:
    opt = make_optimizer(name)
    budget = 1507  # not a multiple of any population: the last batch is truncated
    a = opt.minimize(uav, budget, seed=11)
    b = opt.minimize(PlainPath(uav), budget, seed=11)
    assert a.nfev == b.nfev <= budget
    assert a.f == b.f
    assert np.array_equal(a.x, b.x)
    assert a.evals_at_best == b.evals_at_best
    assert np.array_equal(a.history, b.history)
    assert a.stop_reason == b.stop_reason


def test_evaluate_min_is_evaluate_and_its_minimum(uav: uavcore.Problem) -> None:
    X = uav.random(40, np.random.default_rng(2))
    f, fmin = uav.evaluate_min(X)
    assert np.array_equal(f, uav.evaluate(X))
    assert fmin == f.min()
    f0, m0 = uav.evaluate_min(np.empty((0, uav.dim)))
    assert f0.shape == (0,) and m0 == math.inf
    f2, _ = uav.evaluate_min(X)
    assert f2 is not f  # a fresh array every call: the evaluator hands it out


def test_fast_path_maps_nan_rows_once_and_keeps_the_best_finite(uav: uavcore.Problem) -> None:
    X = uav.random(6, np.random.default_rng(4))
    X[1, 0] = np.nan
    X[4, 2] = np.inf
    ev = Evaluator(uav, 100)
    with pytest.warns(NonFiniteCostWarning, match="2 cost value"):
        f = ev(X)
    assert f[1] == f[4] == math.inf
    finite = np.delete(f, [1, 4])
    assert np.isfinite(finite).all()
    assert ev.best_f == finite.min() and ev.nfev == 6
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ev(np.delete(X, [1, 4], axis=0))


@pytest.mark.parametrize("fast", [True, False])
def test_truncated_batch_and_spent_budget(uav: uavcore.Problem, fast: bool) -> None:
    prob = uav if fast else PlainPath(uav)
    X = uav.random(10, np.random.default_rng(5))
    ev = Evaluator(prob, 7)
    f, fmin = ev.evaluate_min(X)
    assert ev.nfev == 7
    assert np.isinf(f[7:]).all() and np.isfinite(f[:7]).all()
    assert fmin == f[:7].min() == ev.best_f
    f2, m2 = ev.evaluate_min(X)
    assert np.isinf(f2).all() and m2 == math.inf and ev.nfev == 7
    assert ev.done


def test_generic_problem_nan_is_mapped_by_the_evaluator() -> None:
    prob = FunctionProblem(lambda X: np.where(X[:, 0] > 0, np.nan, X[:, 0] ** 2), [-1.0], [1.0])
    ev = Evaluator(prob, 10)
    f, fmin = ev.evaluate_min(np.array([[0.5], [-0.5], [0.2]]))
    assert f.tolist() == [math.inf, 0.25, math.inf] and fmin == 0.25 == ev.best_f


def test_all_infinite_costs_keep_the_first_point_as_best() -> None:
    """While every cost is +inf, all tie and the best point is the first evaluated (never NaN),
    with no record in the history; the first finite cost then replaces it as usual."""
    prob = FunctionProblem(lambda X: np.where(X[:, 0] > 0, X[:, 0], np.inf), [-1.0], [1.0])
    ev = Evaluator(prob, 10)
    ev(np.array([[-0.5], [-0.2]]))
    assert ev.best_x.tolist() == [-0.5] and ev.best_f == math.inf and ev.evals_at_best == 1
    assert ev.history.shape == (0, 2)
    ev(np.array([[-0.1], [0.3]]))
    assert ev.best_x.tolist() == [0.3] and ev.best_f == 0.3 and ev.evals_at_best == 4
    assert ev.history.tolist() == [[4.0, 0.3]]
    res = uavcore.minimize(FunctionProblem(lambda X: np.full(len(X), np.inf), [-1.0], [1.0]), "DE", budget=50, seed=1)
    assert math.isinf(res.f) and np.isfinite(res.x).all() and res.evals_at_best == 1


def test_numba_compilation_is_measured_apart_from_the_run() -> None:
    """A first call that compiles: its time is the result's ``compile_time`` (inside ``wall_time``),
    never ``kernel_time``; a record keeps it, and an older record without it reads as ``None``."""
    import json

    import numba

    from uavcore.records import RunRecord

    @numba.njit  # a new function object: compiled on its first call, in this run
    def shifted_sphere(X):  # noqa: ANN001, ANN202 - a Numba kernel
        return ((X - 0.25) ** 2).sum(axis=1)

    prob = FunctionProblem(lambda X: shifted_sphere(np.ascontiguousarray(X)), np.full(3, -1.0), np.full(3, 1.0))
    res = uavcore.minimize(prob, "RS", budget=200, seed=1)
    assert res.compile_time > 0.01 and res.wall_time >= res.compile_time
    assert res.kernel_time < res.compile_time  # the cost itself is microseconds
    again = uavcore.minimize(prob, "RS", budget=200, seed=1)  # compiled now: nothing to compile
    assert again.compile_time < res.compile_time / 10 and again.f == res.f
    rec = RunRecord.from_result(uavcore.Problem(uavcore.load_instance(0), 2),
                                uavcore.minimize(uavcore.Problem(uavcore.load_instance(0), 2), "RS", budget=50,
                                                 seed=1))
    assert RunRecord.from_json(rec.to_json()).compile_time == rec.compile_time is not None
    old = json.loads(rec.to_json())
    del old["compile_time"]
    assert RunRecord.from_json(old).compile_time is None
