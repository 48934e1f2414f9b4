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
    # (SLSQP's success is a test on the change of f: "stalled" where the projected gradient is above tol)
    assert r.stopped in ("converged", "stalled") and r.f < f0 - 1.0 and r.nfev == count["rows"]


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
    with pytest.raises(InvalidOptionError, match="finite-difference"):
        capped_local_search(ev, np.zeros(6), prob.lower, prob.upper, fd="complex")


class GradientProbe:
    """A quadratic whose batches are recorded, to inspect the finite-difference batches."""

    def __init__(self, dim: int, lower: float, upper: float) -> None:
        self.batches: list[np.ndarray] = []
        self.c = np.linspace(-0.5, 0.5, dim)
        self.w = np.arange(1.0, dim + 1.0)
        self.prob = FunctionProblem(self.fun, np.full(dim, lower), np.full(dim, upper))

    def fun(self, X: np.ndarray) -> np.ndarray:
        self.batches.append(X.copy())
        return np.sum(self.w * (X - self.c) ** 2, axis=1)


@pytest.mark.parametrize("method", ["trust-constr", "SLSQP"])
def test_central_differences_batch_and_accuracy(method: str) -> None:
    dim = 5
    g = GradientProbe(dim, -2.0, 2.0)
    ev = Evaluator(g.prob, 10_000)
    x0 = np.full(dim, 1.0)
    r = capped_local_search(ev, x0, g.prob.lower, g.prob.upper, method=method, fd="central", max_evals=2000)
    grad_batches = [b for b in g.batches if b.shape[0] > 1]
    assert grad_batches and all(b.shape[0] == 2 * dim for b in grad_batches)  # interior: x ± h e_i
    first = grad_batches[0]
    h = first[:dim] - x0
    assert np.allclose(np.diag(h), np.finfo(float).eps ** (1 / 3) * np.maximum(np.abs(x0), 1.0))
    assert np.allclose(first[dim:] - x0, -np.diag(np.diag(h)))
    assert r.stopped in ("converged", "stalled") and r.nfev == ev.nfev == sum(b.shape[0] for b in g.batches)
    assert np.allclose(r.x, g.c, atol=1e-3)


def test_central_differences_go_one_sided_at_the_bounds() -> None:
    dim = 3
    g = GradientProbe(dim, 0.0, 1.0)
    ev = Evaluator(g.prob, 10_000)
    x0 = np.array([0.0, 0.5, 1.0])  # at the lower bound, inside, at the upper bound
    capped_local_search(ev, x0, g.prob.lower, g.prob.upper, method="SLSQP", fd="central", max_evals=2000)
    first = next(b for b in g.batches if b.shape[0] > 1)
    assert first.shape[0] == dim + 1  # only the interior coordinate gets the second point
    assert first[0, 0] > 0 and first[2, 2] < 1  # forward at the lower bound, backward at the upper one
    pts = np.vstack(g.batches)
    assert np.all(pts >= 0) and np.all(pts <= 1)


def test_central_differences_respect_the_cap() -> None:
    prob, count = counting_problem()
    ev = Evaluator(prob, 10_000)
    r = capped_local_search(ev, np.full(6, 2.5), prob.lower, prob.upper, method="SLSQP", fd="central",
                            max_evals=50, tol=1e-14)
    assert r.stopped == "cap" and r.nfev == ev.nfev == count["rows"] <= 50
