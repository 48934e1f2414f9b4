"""Algorithm-specific tests of NM, DE, PSO, SPSO, LSHADE and ELSHADE-SPACMA."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize as sp_minimize

import uavcore
from uavcore.errors import InvalidOptionError
from uavcore.optim import make_optimizer, minimize
from uavcore.optim.algorithms._nm_core import fminsearch
from uavcore.optim.problems import FunctionProblem, sphere


def _rosen(x: np.ndarray) -> float:
    rosen = np.sum(100.0 * (x[1:] - x[:-1] ** 2) ** 2 + (1 - x[:-1]) ** 2)
    return float(rosen + 0.1 * np.sum(x * np.arange(1, x.size + 1)))


def test_nm_iterates_match_scipy_nelder_mead() -> None:
    """Same start, same smooth function: the evaluated points and the best-so-far values of
    our fminsearch clone equal scipy's Nelder-Mead (adaptive=False) step by step."""
    rng = np.random.default_rng(4)
    x0 = rng.uniform(-1.5, 1.5, 5)
    ours_x: list[np.ndarray] = []
    scipy_x: list[np.ndarray] = []

    def f_ours(x: np.ndarray, _args: object) -> float:
        ours_x.append(x.copy())
        return _rosen(x)

    def f_scipy(x: np.ndarray) -> float:
        scipy_x.append(np.array(x, dtype=float))
        return _rosen(x)

    n_steps = 600
    lo, hi = np.full(5, -1e6), np.full(5, 1e6)  # the clamp never binds
    fminsearch(f_ours, None, x0, lo, hi, 0.0, 0.0, n_steps, n_steps, n_steps, -np.inf,
               np.empty((0, 5)), np.empty(0), False)
    sp_minimize(f_scipy, x0, method="Nelder-Mead",
                options={"maxfev": n_steps, "maxiter": n_steps, "xatol": 0.0, "fatol": 0.0, "adaptive": False})
    m = min(len(ours_x), len(scipy_x))
    assert m >= 550
    A, B = np.array(ours_x[:m]), np.array(scipy_x[:m])
    np.testing.assert_allclose(A, B, rtol=1e-12, atol=1e-12)
    fa = np.minimum.accumulate([_rosen(x) for x in A])
    fb = np.minimum.accumulate([_rosen(x) for x in B])
    np.testing.assert_allclose(fa, fb, rtol=1e-12)


def test_nm_stops_on_tolerances_like_fminsearch() -> None:
    calls = []

    def f(x: np.ndarray, _a: object) -> float:
        calls.append(1)
        return float(np.sum((x - 0.5) ** 2))

    cnt, nit, x, fx = fminsearch(f, None, np.zeros(3), np.full(3, -9.0), np.full(3, 9.0), 1e-8, 1e-8, 3000, 3000,
                                 10**9, -np.inf, np.empty((0, 3)), np.empty(0), False)
    assert cnt == len(calls) < 3000 and nit < 3000
    assert fx < 1e-14 and np.allclose(x, 0.5, atol=1e-7)


@pytest.fixture(scope="module")
def uav() -> uavcore.Problem:
    return uavcore.Problem(uavcore.load_instance(3), 5)


@pytest.mark.parametrize("name", ["NM", "SPSO"])
def test_numba_path_equals_python_path(name: str, uav: uavcore.Problem) -> None:
    """The compiled per-point loop on the cost kernel and the Python loop through the
    evaluator give the same run (same points, same counts)."""
    a = minimize(uav, name, budget=2345, seed=9)
    b = minimize(uav, name, budget=2345, seed=9, use_numba=False)
    assert a.nfev == b.nfev == 2345
    assert a.f == b.f and np.array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.history, b.history)
    assert np.isclose(uav.cost(a.x), a.f)
    assert np.all(a.x >= uav.lower) and np.all(a.x <= uav.upper)


def test_nm_numba_path_honours_target(uav: uavcore.Problem) -> None:
    first = minimize(uav, "NM", budget=500, seed=2)
    res = minimize(uav, "NM", budget=50_000, seed=2, target=first.f)
    assert res.stop_reason.value == "target" and res.nfev <= first.evals_at_best


def test_spso_sync_mode_is_batched_and_differs(uav: uavcore.Problem) -> None:
    calls = []
    inner = uav.evaluate

    class P:
        lower, upper, dim, name = uav.lower, uav.upper, uav.dim, "proxy"

        def evaluate(self, X: np.ndarray) -> np.ndarray:
            calls.append(len(X))
            return inner(X)

    res = minimize(P(), "SPSO", budget=1000, seed=1, mode="sync", pop_size=50)
    assert res.nfev == 1000 and calls == [50] * 20
    assert minimize(uav, "SPSO", budget=1000, seed=1, pop_size=50).f != res.f


def test_de_ties_keep_parent() -> None:
    # a constant function: no child is ever strictly better, so the population (and the
    # best point = the first of the initial population) never changes
    prob = FunctionProblem(lambda X: np.zeros(len(X)), np.zeros(4), np.ones(4), "flat")
    res = minimize(prob, "DE", budget=1000, seed=3, pop_size=10)
    assert res.evals_at_best == 1 and res.history.shape == (1, 2)


def test_lshade_presets() -> None:
    m = make_optimizer("LSHADE")
    assert m._settings() == (5, 1.4, False)
    p = make_optimizer("LSHADE", preset="paper")
    assert p._settings() == (6, 2.6, True)
    assert make_optimizer("LSHADE", preset="paper", memory_size=3)._settings() == (3, 2.6, True)
    a = minimize(sphere(10), m, budget=5000, seed=1)
    b = minimize(sphere(10), p, budget=5000, seed=1)
    assert a.f != b.f and a.f < 1e-2 and b.f < 1e-2


def test_elshade_reference_cma_init_flag(uav: uavcore.Problem) -> None:
    a = minimize(uav, "ELSHADE-SPACMA", budget=3000, seed=1)
    b = minimize(uav, "ELSHADE-SPACMA", budget=3000, seed=1, cma_init="unit_cube")
    assert a.nfev == b.nfev == 3000 and a.f != b.f


@pytest.mark.parametrize(("name", "options", "fragment"), [
    ("DE", {"pop_size": 3}, "pop_size"),
    ("DE", {"F": 0.0}, "F"),
    ("DE", {"CR": 1.5}, "CR"),
    ("PSO", {"pop_size": 0}, "pop_size"),
    ("PSO", {"vmax_fraction": 0.0}, "vmax_fraction"),
    ("SPSO", {"mode": "parallel"}, "async, sync"),
    ("SPSO", {"w_damp": 1.5}, "w_damp"),
    ("LSHADE", {"preset": "cpp"}, "matlab, paper"),
    ("LSHADE", {"min_pop_size": 2}, "min_pop_size"),
    ("LSHADE", {"p_best_rate": -0.1}, "p_best_rate"),
    ("ELSHADE-SPACMA", {"cma_init": "zero"}, "population, unit_cube"),
    ("ELSHADE-SPACMA", {"p_best_min": 0.5}, "p_best_min"),
    ("NM", {"tol": -1.0}, "tol"),
    ("NM", {"maxfev_per_dim": 0}, "maxfev_per_dim"),
])
def test_bad_option_values(name: str, options: dict, fragment: str) -> None:
    with pytest.raises(InvalidOptionError, match=fragment):
        make_optimizer(name, **options)
