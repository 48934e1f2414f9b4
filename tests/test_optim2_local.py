"""The evaluation-capped scipy local search (uavcore.optim.local)."""

from __future__ import annotations

import numpy as np
import pytest

from uavcore.errors import InvalidOptionError
from uavcore.optim import Evaluator, FunctionProblem
from uavcore.optim.local import capped_local_search


def counting_problem(dim: int = 6) -> tuple[FunctionProblem, dict[str, int]]:
    count = {"rows": 0}

    def fun(X: np.ndarray) -> np.ndarray:
        count["rows"] += X.shape[0]
        return np.sum((X - 0.7) ** 2 * np.arange(1, dim + 1), axis=1) + 0.1 * np.sum(np.cos(5 * X), axis=1)

    return FunctionProblem(fun, np.full(dim, -2.0), np.full(dim, 3.0)), count


@pytest.mark.parametrize("method", ["trust-constr", "SLSQP"])
@pytest.mark.parametrize("batch", [True, False])
def test_cap_counts_every_call_including_finite_differences(method: str, batch: bool) -> None:
    prob, count = counting_problem()
    ev = Evaluator(prob, 10_000)
    r = capped_local_search(ev, np.full(6, 2.5), prob.lower, prob.upper, method=method, max_evals=40,
                            batch_gradient=batch, tol=1e-14, step_tol=1e-14)
    assert r.stopped == "cap"
    assert r.nfev == ev.nfev == count["rows"] <= 40
    assert r.nfev > 40 - 7  # stops only when the next call (or gradient batch) would not fit
    assert r.f == ev.best_f and np.all(r.x >= prob.lower) and np.all(r.x <= prob.upper)


@pytest.mark.parametrize("method", ["trust-constr", "SLSQP"])
def test_run_budget_stops_local_search_exactly(method: str) -> None:
    prob, count = counting_problem()
    ev = Evaluator(prob, 23)
    r = capped_local_search(ev, np.zeros(6), prob.lower, prob.upper, method=method, max_evals=3000)
    assert r.stopped == "budget"
    assert ev.nfev == 23 == count["rows"] == r.nfev


def test_converges_and_improves() -> None:
    prob, count = counting_problem(4)
    ev = Evaluator(prob, 10_000)
    x0 = np.full(4, -1.5)
    f0 = float(prob.evaluate(x0[None, :])[0])
    count["rows"] = 0
    r = capped_local_search(ev, x0, prob.lower, prob.upper, method="SLSQP", max_evals=3000)
    assert r.stopped == "converged" and r.f < f0 - 1.0 and r.nfev == count["rows"]


def test_points_stay_in_bounds_at_the_upper_bound() -> None:
    seen: list[np.ndarray] = []

    def fun(X: np.ndarray) -> np.ndarray:
        seen.append(X.copy())
        return -np.sum(X, axis=1)  # pushes to the upper bound, forward steps must go backwards

    prob = FunctionProblem(fun, np.zeros(3), np.ones(3))
    ev = Evaluator(prob, 500)
    r = capped_local_search(ev, np.full(3, 0.5), prob.lower, prob.upper, method="trust-constr", max_evals=300)
    pts = np.vstack(seen)
    assert np.all(pts >= 0) and np.all(pts <= 1)
    assert r.f < -2.9


def test_bad_arguments() -> None:
    prob, _ = counting_problem()
    ev = Evaluator(prob, 10)
    with pytest.raises(InvalidOptionError, match="method"):
        capped_local_search(ev, np.zeros(6), prob.lower, prob.upper, method="BFGS")
    with pytest.raises(InvalidOptionError, match="max_evals"):
        capped_local_search(ev, np.zeros(6), prob.lower, prob.upper, max_evals=0)
