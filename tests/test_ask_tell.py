"""``minimize`` on a plain function (scipy-style bounds) and ask/tell: the same runs as ``minimize``
on a :class:`FunctionProblem`, bit for bit, with every evaluation counted."""

from __future__ import annotations

import numpy as np
import pytest

import uavcore
from uavcore.optim import FunctionProblem, OptimizeResult, ask_tell
from uavcore.optim.result import StopReason

DIM = 4
BOUNDS = [(-5.0, 5.0), (-5.0, 5.0), (-2.0, 3.0), (0.0, 1.0)]


def batch_fun(X: np.ndarray) -> np.ndarray:
    return np.sum((X - 0.3) ** 2, axis=1) + np.sin(3.0 * X).sum(axis=1)


def point_fun(x: np.ndarray) -> float:
    return float(batch_fun(x[None, :])[0])


def _problem() -> FunctionProblem:
    lo, hi = np.array(BOUNDS).T
    return FunctionProblem(batch_fun, lo, hi)


def _same(a: OptimizeResult, b: OptimizeResult) -> None:
    assert a.f == b.f and np.array_equal(a.x, b.x)
    assert (a.nfev, a.evals_at_best, a.nit, a.stop_reason) == (b.nfev, b.evals_at_best, b.nit, b.stop_reason)
    assert np.array_equal(a.history, b.history)


@pytest.mark.parametrize("name", ["DE", "LSHADE", "EA4eig", "NM", "PSO"])
def test_ask_tell_is_minimize_bit_for_bit(name: str) -> None:
    budget = 611  # not a multiple of any population: the last batch is cut to the budget
    want = uavcore.minimize(_problem(), name, budget=budget, seed=5)
    opt = ask_tell(name, BOUNDS, budget, 5)
    told = 0
    while not opt.done:
        X = opt.ask()
        assert X.ndim == 2 and X.shape[1] == DIM and 1 <= len(X) <= budget - told
        opt.tell(X, batch_fun(X))
        told += len(X)
    got = opt.result
    _same(got, want)
    assert told == opt.nfev == got.nfev == budget


def test_ask_tell_options_and_the_unknown_ones() -> None:
    want = uavcore.minimize(_problem(), "DE", budget=300, seed=2, pop_size=20)
    opt = ask_tell("DE", BOUNDS, 300, 2, pop_size=20)
    assert len(opt.ask()) == 20
    opt.stop()
    with ask_tell("DE", BOUNDS, 300, 2, pop_size=20) as again:
        while not again.done:
            X = again.ask()
            again.tell(X, batch_fun(X))
        _same(again.result, want)
    with pytest.raises(uavcore.errors.InvalidOptionError, match="valid options"):
        ask_tell("DE", BOUNDS, 300, 2, popsize=20)
    with pytest.raises(uavcore.errors.BudgetError):
        ask_tell("DE", BOUNDS, 0, 2)


def test_ask_tell_misuse_is_named_and_stop_counts_only_what_was_told() -> None:
    opt = ask_tell("LSHADE", BOUNDS, 1000, 1)
    X = opt.ask()
    with pytest.raises(RuntimeError, match="not been told"):
        opt.ask()
    with pytest.raises(ValueError, match="not the batch"):
        opt.tell(X[::-1], batch_fun(X))
    with pytest.raises(ValueError, match="one value per row"):
        opt.tell(X, batch_fun(X)[:-1])
    with pytest.raises(RuntimeError, match="not over"):
        _ = opt.result
    opt.tell(X, batch_fun(X))
    opt.ask()  # asked, never told: not counted
    res = opt.stop()
    assert opt.done and res.stop_reason is StopReason.CANCELLED and res.nfev == opt.nfev == len(X)
    assert res.f == float(batch_fun(X).min())
    with pytest.raises(RuntimeError, match="run is over"):
        opt.ask()
    with pytest.raises(RuntimeError, match="nothing was asked"):
        opt.tell(X, batch_fun(X))


def test_minimize_takes_a_plain_function_with_bounds() -> None:
    want = uavcore.minimize(_problem(), "DE", budget=500, seed=4)
    _same(uavcore.minimize(point_fun, "DE", bounds=BOUNDS, budget=500, seed=4), want)
    _same(uavcore.minimize(batch_fun, optimizer="DE", bounds=BOUNDS, vectorized=True, budget=500, seed=4), want)
    scipy_optimize = pytest.importorskip("scipy.optimize")
    lo, hi = np.array(BOUNDS).T
    _same(uavcore.minimize(point_fun, "DE", bounds=scipy_optimize.Bounds(lo, hi), budget=500, seed=4), want)
    calls = []
    res = uavcore.minimize(lambda x: calls.append(1) or point_fun(x), "LSHADE", bounds=BOUNDS, budget=333, seed=1)
    assert res.nfev == len(calls) == 333  # the callable is counted by the one evaluator


def test_minimize_names_the_way_for_a_function() -> None:
    with pytest.raises(TypeError, match=r"bounds=\[\(low, high\)"):
        uavcore.minimize(point_fun, "DE", budget=100)
    with pytest.raises(TypeError, match="FunctionProblem"):
        uavcore.make_optimizer("DE").minimize(point_fun, 100, 1)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="own box"):
        uavcore.minimize(_problem(), "DE", bounds=BOUNDS, budget=100)
    with pytest.raises(ValueError, match="vectorized=True"):
        uavcore.minimize(lambda x: np.zeros(5), "DE", bounds=BOUNDS, budget=100)  # many values for one point
    with pytest.raises(ValueError, match="coordinate 1"):
        uavcore.minimize(point_fun, "DE", bounds=[(0, 1), (2, 1)], budget=100)
    with pytest.raises(ValueError, match="pairs"):
        uavcore.minimize(point_fun, "DE", bounds=[0, 1], budget=100)
