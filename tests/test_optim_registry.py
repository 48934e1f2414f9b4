"""Contract tests of every registered optimizer (parametrised over ``uavcore.OPTIMIZERS``).

Selections use the registry metadata (``deterministic``, ``batchable``, ``family``), never
names, so newly registered optimizers are covered automatically.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import uavcore
from uavcore.errors import InvalidOptionError, UnknownOptimizerError
from uavcore.optim import OPTIMIZERS, StopReason, make_optimizer, minimize
from uavcore.optim.problems import FunctionProblem, rotated_ellipsoid, sphere

ALL = list(OPTIMIZERS)
STOCHASTIC = OPTIMIZERS.select(deterministic=False)
SEARCHERS = [n for n in ALL if OPTIMIZERS[n].family != "baseline"]


class Recorder:
    """A counting, recording proxy of a box problem (no ``kernel_args``: every evaluation
    goes through ``evaluate``); fails on any row outside the box."""

    def __init__(self, inner: FunctionProblem) -> None:
        self.inner = inner
        self.lower, self.upper, self.dim, self.name = inner.lower, inner.upper, inner.dim, inner.name
        self.rows: list[np.ndarray] = []
        self.values: list[np.ndarray] = []

    def evaluate(self, X: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(np.asarray(X, dtype=np.float64))
        assert X.shape[1] == self.dim
        assert np.all(X >= self.lower) and np.all(X <= self.upper), "evaluated a point outside the box"
        assert np.all(np.isfinite(X))
        f = self.inner.evaluate(X)
        self.rows.append(X.copy())
        self.values.append(np.asarray(f).copy())
        return f

    @property
    def count(self) -> int:
        return int(sum(len(v) for v in self.values))

    @property
    def best(self) -> float:
        return float(min(v.min() for v in self.values))


def _small(dim: int = 6) -> FunctionProblem:
    return sphere(dim, shift=0.3, lo=-5.0, hi=5.0)


# ------------------------------------------------------------------ budget accounting
@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("budget", [1, 2, 99, 101, 107, 109, 250])
def test_nfev_never_exceeds_budget_and_matches_rows(name: str, budget: int) -> None:
    rec = Recorder(_small())
    res = minimize(rec, name, budget=budget, seed=11)
    assert res.nfev <= budget
    assert res.nfev == rec.count, f"{name}: nfev {res.nfev} != rows evaluated {rec.count}"
    if not OPTIMIZERS[name].deterministic:
        assert res.nfev == budget  # stochastic methods have no own termination here
    assert res.f == rec.best
    assert np.all(res.x >= rec.lower) and np.all(res.x <= rec.upper)
    assert np.isclose(rec.inner.evaluate(res.x[None])[0], res.f)
    assert 1 <= res.evals_at_best <= res.nfev
    h = res.history
    assert h.shape[1] == 2 and np.all(np.diff(h[:, 0]) > 0) and np.all(np.diff(h[:, 1]) < 0)
    assert h[-1, 0] == res.evals_at_best and h[-1, 1] == res.f


@pytest.mark.parametrize("name", ALL)
def test_same_seed_same_result(name: str) -> None:
    a = minimize(_small(), name, budget=700, seed=5)
    b = minimize(_small(), name, budget=700, seed=5)
    assert a.f == b.f and np.array_equal(a.x, b.x) and a.nfev == b.nfev
    assert np.array_equal(a.history, b.history)


@pytest.mark.parametrize("name", STOCHASTIC)
def test_different_seeds_differ(name: str) -> None:
    a = minimize(_small(), name, budget=700, seed=1)
    b = minimize(_small(), name, budget=700, seed=2)
    assert not np.array_equal(a.x, b.x)


@pytest.mark.parametrize("name", ALL)
def test_points_stay_inside_asymmetric_box(name: str) -> None:
    # a box far from 0 with very different ranges (like the UAV encoding) and the optimum
    # on a bound, so that mutants leave the box and repairs are exercised
    lo = np.array([0.0, -0.8, 2.0, 100.0, -1e-3])
    hi = np.array([300.0, 0.8, 3.5, 101.0, 1e-3])
    prob = FunctionProblem(lambda X: np.sum(((X - lo) / (hi - lo)) ** 2, axis=1), lo, hi, "corner")
    rec = Recorder(prob)
    res = minimize(rec, name, budget=1500, seed=3)
    assert res.nfev == rec.count


@pytest.mark.parametrize("name", ALL)
def test_boundary_optima_flat_and_infinite_costs_keep_every_point_finite(name: str) -> None:
    # on [0, 1]²: a linear cost (optimum at a corner), a corner-seeking one, a flat one, and two
    # with +inf regions (an infeasible half; everything but a disc at a corner). Step sizes,
    # success-based parameters and partitions are driven to their extremes; the run must end
    # normally, and no point may become non-finite or leave the box (the Recorder checks every row)
    funs = (lambda X: X.sum(axis=1), lambda X: -np.abs(X - 0.5).sum(axis=1), lambda X: np.zeros(len(X)),
            lambda X: np.where(X[:, 0] > 0.5, np.inf, X.sum(axis=1)),
            lambda X: np.where((X ** 2).sum(axis=1) > 0.01, np.inf, 1.0))
    for fun in funs:
        rec = Recorder(FunctionProblem(fun, np.zeros(2), np.ones(2), "edge"))
        res = minimize(rec, name, budget=20_000, seed=2)
        assert res.nfev == rec.count
        assert np.isfinite(res.x).all() and np.all(res.x >= 0) and np.all(res.x <= 1)
        assert res.f == min(float(v.min()) for v in rec.values)  # +inf when no finite cost was found


# ------------------------------------------------------------------ stop reasons
@pytest.mark.parametrize("name", ALL)
def test_should_stop_cancels(name: str) -> None:
    calls = {"n": 0}

    def stop() -> bool:
        calls["n"] += 1
        return calls["n"] > 3

    res = minimize(_small(), name, budget=100_000, seed=1, should_stop=stop)
    assert res.stop_reason is StopReason.CANCELLED
    assert res.nfev < 100_000


@pytest.mark.parametrize("name", ALL)
def test_time_limit_stops(name: str) -> None:
    res = minimize(_small(), name, budget=10_000_000, seed=1, time_limit=0.05)
    assert res.stop_reason is StopReason.TIME_LIMIT
    assert res.nfev < 10_000_000


@pytest.mark.parametrize("name", ALL)
def test_target_stops(name: str) -> None:
    res = minimize(_small(), name, budget=100_000, seed=1, target=1e9)
    assert res.stop_reason is StopReason.TARGET
    assert res.f <= 1e9 and res.nfev < 100_000


# ------------------------------------------------------------------ convergence
# Tolerances per family, measured with margin (dimension 15, budget 2000 D); they are
# honest about each family: PSO-type swarms and restarted simplex searches do not reach
# high precision on an ill-conditioned (cond 1e4) rotated ellipsoid in this budget, and
# DIRECT-type (deterministic, space-partitioning) methods converge more slowly.
_SPHERE_TOL = {"DE": 1e-4, "CMA-hybrid": 1e-4, "GSK": 1e-2, "PSO": 1e-2, "simplex": 1e-6, "DIRECT": 1.0}
_ELLIPSOID_TOL = {"DE": 50.0, "CMA-hybrid": 1e-3, "GSK": 100.0, "PSO": 2000.0, "simplex": 2000.0, "DIRECT": 5000.0}
_DEFAULT_TOL = (1.0, 5000.0)


def _tol(name: str, table: dict[str, float], default: float) -> float:
    return table.get(OPTIMIZERS[name].family, default)


@pytest.mark.parametrize("name", SEARCHERS)
def test_converges_on_sphere15(name: str) -> None:
    res = minimize(sphere(15), name, budget=30_000, seed=1)
    assert res.f <= _tol(name, _SPHERE_TOL, _DEFAULT_TOL[0]), f"{name}: f = {res.f:.3g}"


@pytest.mark.parametrize("name", SEARCHERS)
def test_converges_on_rotated_ellipsoid15(name: str) -> None:
    prob = rotated_ellipsoid(15)
    f0 = float(np.median(prob.evaluate(np.random.default_rng(0).uniform(prob.lower, prob.upper, (200, 15)))))
    res = minimize(prob, name, budget=30_000, seed=1)
    assert res.f <= _tol(name, _ELLIPSOID_TOL, _DEFAULT_TOL[1]), f"{name}: f = {res.f:.3g}"
    assert res.f < 1e-2 * f0


# ------------------------------------------------------------------ UAV: better than RS
# Budget: the study's smallest, B = 1e3 at DV 5 (3 * 5 * 1000 = 15 000 evaluations).
# Local searches ("simplex" family: NM, whose first fminsearch run alone may use 1000 D =
# 15 000 evaluations from one uniform start) do NOT beat uniform sampling on the penalised
# UAV landscape at this budget (measured: NM mean ~3x RS on instance 20; scipy's
# Nelder-Mead from the same starts behaves the same). That is a property of the faithful
# algorithm, recorded in docs/optimizers.md; NM is checked for local improvement instead.
_LOCAL_FAMILIES = {"simplex"}
_RS_BUDGET = 3 * 5 * 1000


@pytest.fixture(scope="module")
def uav_dv5() -> uavcore.Problem:
    return uavcore.Problem(uavcore.load_instance(20), 5)


@pytest.fixture(scope="module")
def rs_mean(uav_dv5: uavcore.Problem) -> float:
    return float(np.mean([minimize(uav_dv5, "RS", budget=_RS_BUDGET, seed=s).f for s in range(5)]))


@pytest.mark.parametrize("name", [n for n in SEARCHERS if OPTIMIZERS[n].family not in _LOCAL_FAMILIES])
def test_beats_random_search_on_uav_dv5(name: str, uav_dv5: uavcore.Problem, rs_mean: float) -> None:
    fs = [minimize(uav_dv5, name, budget=_RS_BUDGET, seed=s).f for s in range(5)]
    assert np.mean(fs) < rs_mean, f"{name}: mean {np.mean(fs):.1f} vs RS {rs_mean:.1f}"


@pytest.mark.parametrize("name", [n for n in SEARCHERS if OPTIMIZERS[n].family in _LOCAL_FAMILIES])
def test_local_search_improves_on_uav_dv5(name: str, uav_dv5: uavcore.Problem) -> None:
    res = minimize(uav_dv5, name, budget=3000, seed=0)
    assert res.history.shape[0] > 1 and res.f < res.history[0, 1]


@pytest.mark.slow
@pytest.mark.parametrize("name", [n for n in SEARCHERS if OPTIMIZERS[n].family in _LOCAL_FAMILIES])
def test_local_search_beats_random_search_at_the_largest_budget(name: str) -> None:
    # With the study's largest budget (B = 1e5: 1.5e6 evaluations at DV 5) NM's restarts make
    # it competitive: measured mean 6289 vs RS 6383 on instance 0 over seeds 0-4 (a thin
    # margin; on instances 2 and 20 it stays slightly behind RS). ~40 s, so marked slow.
    prob = uavcore.Problem(uavcore.load_instance(0), 5)
    budget = 3 * 5 * 100_000
    fs = [minimize(prob, name, budget=budget, seed=s).f for s in range(5)]
    rs = [minimize(prob, "RS", budget=budget, seed=s).f for s in range(5)]
    assert np.mean(fs) < np.mean(rs), f"{name}: mean {np.mean(fs):.1f} vs RS {np.mean(rs):.1f}"


# ------------------------------------------------------------------ errors
def test_unknown_name_lists_valid_names() -> None:
    with pytest.raises(UnknownOptimizerError) as e:
        make_optimizer("NOPE")
    for n in ALL:
        assert n in str(e.value)


def test_name_lookup_is_case_and_dash_insensitive() -> None:
    for n in ALL:
        assert OPTIMIZERS[n.lower().replace("-", "_")].name == n


@pytest.mark.parametrize("name", ALL)
def test_unknown_option_lists_valid_options(name: str) -> None:
    with pytest.raises(InvalidOptionError) as e:
        make_optimizer(name, no_such_option=1)
    msg = str(e.value)
    assert "no_such_option" in msg
    for opt in OPTIMIZERS[name].cls.option_names():
        assert opt in msg


@pytest.mark.parametrize("name", ALL)
def test_wrongly_typed_option_values_are_rejected(name: str) -> None:
    cls = OPTIMIZERS[name].cls
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        default = getattr(cls(), f.name)
        if isinstance(default, (bool, np.bool_)) or not isinstance(default, (int, float)):
            continue
        with pytest.raises(InvalidOptionError, match=f.name):
            make_optimizer(name, **{f.name: "not-a-number"})


@pytest.mark.parametrize("name", ALL)
def test_options_round_trip(name: str) -> None:
    opt = make_optimizer(name)
    again = make_optimizer(name, **opt.options())
    assert again == opt
    assert list(opt.options()) == type(opt).option_names()
    info = OPTIMIZERS[name]
    # every optimizer names what it follows and says in one line what it is
    assert isinstance(info.reference, str) and len(info.reference.strip()) >= 10, info.reference
    assert info.summary.strip() and "\n" not in info.summary


@pytest.mark.parametrize("name", ALL)
def test_infinite_costs_are_handled(name: str) -> None:
    # +inf on most of the box (an infeasible region) and everywhere: no crash, budget kept
    part = FunctionProblem(lambda X: np.where(X[:, 0] > 0.3, np.inf, X.sum(axis=1)), np.zeros(4), np.ones(4), "part")
    res = minimize(part, name, budget=1200, seed=0)
    assert res.nfev <= 1200 and np.isfinite(res.f)
    flat = FunctionProblem(lambda X: np.full(len(X), np.inf), np.zeros(4), np.ones(4), "inf")
    res = minimize(flat, name, budget=300, seed=0)
    assert res.nfev <= 300 and res.f == math.inf


def test_docs_new_optimizer_example_runs() -> None:
    """The worked example of docs/optimizers.md ("a new optimizer is one module plus one
    registry entry") registers and runs (in a subprocess: the registry here stays as it is)."""
    import re
    import subprocess
    import sys
    from pathlib import Path

    doc = (Path(__file__).parents[1] / "docs" / "optimizers.md").read_text()
    section = doc[doc.index("### A new optimizer"):]
    code = re.search(r"```python\n(.*?)```", section, flags=re.S).group(1)
    check = (
        "\nimport uavcore\nfrom uavcore.optim import OPTIMIZERS\nfrom uavcore.optim.problems import sphere\n"
        "assert 'MyDE' in OPTIMIZERS\n"
        "res = uavcore.minimize(sphere(4), 'MyDE', budget=600, seed=1)\n"
        "assert res.nfev == 600 and res.f < 1.0, res\n"
        "print('ok', res.f)\n"
    )
    out = subprocess.run([sys.executable, "-c", code + check], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.startswith("ok")
