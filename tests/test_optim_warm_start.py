"""Warm starts (``minimize(..., x0=...)``) for every registered optimizer.

Parametrised over the registry; how ``x0`` must show up follows each optimizer's
``warm_start`` class attribute ("population", "restart" or "evaluated").
"""

from __future__ import annotations

import numpy as np
import pytest
from test_optim_registry import Recorder

import uavcore
from uavcore.errors import InvalidOptionError
from uavcore.optim import OPTIMIZERS, minimize
from uavcore.optim.problems import sphere

ALL = list(OPTIMIZERS)


def _problem(dim: int = 6) -> Recorder:
    return Recorder(sphere(dim, shift=0.3, lo=-5.0, hi=5.0))


def _good_points(prob: Recorder, k: int) -> np.ndarray:
    # near the optimum (0.3, ...), far better than what a uniform start gives
    return np.clip(0.3 + 0.01 * np.arange(1, k + 1)[:, None] * np.ones(prob.dim), prob.lower, prob.upper)


def test_every_optimizer_declares_a_known_warm_start() -> None:
    for name in ALL:
        assert OPTIMIZERS[name].cls.warm_start in ("population", "restart", "evaluated"), name


@pytest.mark.parametrize("name", ALL)
def test_warm_start_is_used_counted_and_never_lost(name: str) -> None:
    prob = _problem()
    x0 = _good_points(prob, 2)
    f0 = prob.inner.evaluate(x0)
    res = minimize(prob, name, budget=400, seed=3, x0=x0)
    assert res.nfev == prob.count <= 400
    assert res.f <= float(f0.min()) + 1e-12  # the result is never worse than the start
    rows = np.vstack(prob.rows)
    mode = OPTIMIZERS[name].cls.warm_start
    if mode in ("population", "evaluated"):
        assert np.array_equal(rows[:2], x0), "x0 must be the first evaluated rows"
    else:  # restart: the first local run starts at x0[0]
        assert np.array_equal(rows[0], x0[0])
    again = _problem()
    res2 = minimize(again, name, budget=400, seed=3, x0=x0)
    assert res2.f == res.f and np.array_equal(res2.x, res.x)  # same seed and x0 => same result


@pytest.mark.parametrize("name", [n for n in ALL if OPTIMIZERS[n].cls.warm_start == "population"])
def test_population_optimizers_reject_more_points_than_their_population(name: str) -> None:
    prob = _problem(3)
    x0 = np.zeros((5000, 3))
    with pytest.raises(InvalidOptionError, match="initial population"):
        minimize(prob, name, budget=200, seed=0, x0=x0)


@pytest.mark.parametrize(("x0", "frag"), [
    (np.zeros(5), "6 values per point"),
    (np.zeros((2, 7)), "6 values per point"),
    (np.zeros((0, 6)), "6 values per point"),
    (np.array([0, 0, np.nan, 0, 0, 0.0]), "row 0, coordinate 2 is not finite"),
    (np.array([[0, 0, 0, 0, 0, 0.0], [0, 9.0, 0, 0, 0, 0]]), "row 1, coordinate 1 = 9.0 is above the upper bound 5.0"),
    (np.array([0, 0, 0, -6.0, 0, 0]), "row 0, coordinate 3 = -6.0 is below the lower bound -5.0"),
    ("abc", "array of numbers"),
    ([[0.0, 1.0], [2.0]], "array of numbers"),
])
def test_bad_start_points_are_named(x0: np.ndarray, frag: str) -> None:
    with pytest.raises(InvalidOptionError, match=frag):
        minimize(_problem(), "DE", budget=100, seed=0, x0=x0)


def test_warm_start_on_a_uav_problem_continues_an_earlier_run() -> None:
    prob = uavcore.Problem(uavcore.load_instance(2), 5)
    first = minimize(prob, "LSHADE", budget=3000, seed=0)
    cont = minimize(prob, "LSHADE", budget=3000, seed=1, x0=first.x)
    assert cont.f <= first.f
    assert cont.history[0, 1] <= first.f  # the first generation already holds the earlier best
