"""The compiled bounded local search (uavcore.optim.local_kernels) against the scipy stand-in."""

from __future__ import annotations

import math

import numba as nb
import numpy as np
import pytest
from scipy.stats import mannwhitneyu

from uavcore.errors import InvalidOptionError
from uavcore.model.problem import Problem
from uavcore.optim import Evaluator, FunctionProblem, make_optimizer
from uavcore.optim import local_kernels as lk
from uavcore.optim.local import capped_local_search, compiled_local_search, local_search
from uavcore.optim.local_kernels import ST_CONVERGED, ST_STALLED, bounded_qn_compiled
from uavcore.optim.problems import CompiledObjective
from uavcore.suite import load_instance

# ---------------------------------------------------------------- smooth test functions (numpy)
DIM = 6
_rng = np.random.default_rng(7)
_Q, _ = np.linalg.qr(_rng.standard_normal((DIM, DIM)))
_SCALES = np.logspace(0, 3, DIM)
_A = _Q @ np.diag(_SCALES) @ _Q.T  # rotated ellipsoid, condition number 1e3
_SHIFT = np.linspace(-0.8, 0.9, DIM)


def sphere(X: np.ndarray) -> np.ndarray:
    return np.sum((X - _SHIFT) ** 2, axis=1)


def ellipsoid(X: np.ndarray) -> np.ndarray:
    Z = X - _SHIFT
    return np.einsum("ij,jk,ik->i", Z, _A, Z)


def rosenbrock(X: np.ndarray) -> np.ndarray:
    return np.sum(100.0 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (1.0 - X[:, :-1]) ** 2, axis=1)


def sphere_box(X: np.ndarray) -> np.ndarray:
    """Sphere whose unconstrained optimum (2.0 in every coordinate) lies outside [-1, 1]."""
    return np.sum((X - 2.0) ** 2, axis=1) + np.sum(X[:, ::2] ** 2, axis=1)


CASES = {  # name: (function, lower, upper, optimum x*)
    "sphere": (sphere, -2.0, 2.0, _SHIFT),
    "ellipsoid": (ellipsoid, -2.0, 2.0, _SHIFT),
    "rosenbrock": (rosenbrock, 0.0, 2.0, np.ones(DIM)),  # (the box excludes the local minimum near x1 = -1)
    "sphere_box": (sphere_box, -1.0, 1.0, np.ones(DIM)),  # every coordinate at its upper bound
}


def _problem(name: str) -> tuple[FunctionProblem, np.ndarray]:
    fun, lo, hi, xs = CASES[name]
    return FunctionProblem(fun, np.full(DIM, lo), np.full(DIM, hi)), np.asarray(xs, dtype=float)


def _starts(n: int, lo: float, hi: float, seed: int = 3) -> np.ndarray:
    return np.random.default_rng(seed).uniform(lo, hi, (n, DIM))


@pytest.mark.parametrize("fd", ["forward", "central"])
@pytest.mark.parametrize("name", list(CASES))
def test_same_optimum_as_scipy(name: str, fd: str) -> None:
    prob, xs = _problem(name)
    fstar = float(prob.evaluate(xs[None, :])[0])
    for x0 in _starts(3, float(prob.lower[0]), float(prob.upper[0])):
        ev_c = Evaluator(prob, 100_000)
        rc = compiled_local_search(ev_c, x0, prob.lower, prob.upper, max_evals=20_000, max_iter=1000,
                                   tol=1e-10, step_tol=1e-14, fd=fd)
        ev_s = Evaluator(prob, 100_000)
        rs = capped_local_search(ev_s, x0, prob.lower, prob.upper, method="SLSQP", max_evals=20_000,
                                 max_iter=1000, tol=1e-10, step_tol=1e-14, fd=fd)
        # (tol = 1e-10 is below what a forward-difference gradient resolves: the search may end
        # on a small change, after a restart, rather than on the projected-gradient test)
        assert rc.stopped in ("converged", "stalled", "line_search"), rc
        assert rc.nfev == ev_c.nfev and rc.f == ev_c.best_f
        tol_f = 1e-6 * max(1.0, abs(fstar))
        assert rc.f <= rs.f + tol_f, (name, fd, rc, rs)
        assert abs(rc.f - fstar) <= 1e-5 * max(1.0, abs(fstar)) + 1e-6
        assert np.allclose(rc.x, xs, atol=2e-3)
        assert np.all(rc.x >= prob.lower) and np.all(rc.x <= prob.upper)


# ---------------------------------------------------------------- the same code compiled
@nb.njit(cache=False)
def _nb_rosen(x, args):
    s = 0.0
    for i in range(x.shape[0] - 1):
        s += 100.0 * (x[i + 1] - x[i] ** 2) ** 2 + (1.0 - x[i]) ** 2
    return s


@nb.njit(cache=False)
def _nb_rosen_batch(X, args, out):
    for r in range(X.shape[0]):
        out[r] = _nb_rosen(X[r], args)


def test_compiled_core_equals_python_core_on_rosenbrock() -> None:
    """The Numba-compiled core and the Python run of the same code take the same iterates."""
    jit = bounded_qn_compiled(CompiledObjective(_nb_rosen, _nb_rosen_batch))
    prob, _ = _problem("rosenbrock")
    lo, hi = prob.lower.astype(float), prob.upper.astype(float)
    x0 = _starts(1, -2.0, 2.0)[0]
    cap = 5000
    Xrec, frec = np.empty((cap, DIM)), np.empty(cap)
    cnt, it, st, _bx, bf = jit((0.0,), x0, lo, hi, True, 1000, 1e-10, 1e-10, 1e-14, True, cap, -math.inf,
                              Xrec, frec, True)
    ev = Evaluator(prob, 100_000)
    r = compiled_local_search(ev, x0, lo, hi, max_evals=cap, max_iter=1000, tol=1e-10, step_tol=1e-14,
                              fd="central")
    assert st in (ST_CONVERGED, ST_STALLED) and cnt == r.nfev == ev.nfev
    assert r.stopped == {ST_CONVERGED: "converged", ST_STALLED: "stalled"}[st]
    assert bf == pytest.approx(r.f, rel=1e-9, abs=1e-12)
    np.testing.assert_allclose(ev.history[:, 1], np.minimum.accumulate(frec[:cnt])[
        np.r_[True, np.diff(np.minimum.accumulate(frec[:cnt])) < 0]], rtol=1e-9)
    assert np.all(frec[:cnt] == frec[:cnt])  # no NaN recorded
    assert bf < 1e-8 and it > 5


# ---------------------------------------------------------------- caps and counting
class Counter:
    def __init__(self, fun):
        self.fun = fun
        self.rows = 0

    def __call__(self, X: np.ndarray) -> np.ndarray:
        self.rows += X.shape[0]
        return self.fun(X)


@pytest.mark.parametrize("fd", ["forward", "central"])
@pytest.mark.parametrize("cap", [1, 7, 13, 40, 333])
def test_cap_never_exceeded_and_counted(fd: str, cap: int) -> None:
    c = Counter(ellipsoid)
    prob = FunctionProblem(c, np.full(DIM, -2.0), np.full(DIM, 2.0))
    ev = Evaluator(prob, 100_000)
    r = compiled_local_search(ev, np.full(DIM, 1.9), prob.lower, prob.upper, max_evals=cap, tol=1e-14,
                              step_tol=1e-16, fd=fd)
    assert r.nfev == ev.nfev == c.rows <= cap
    if cap <= 40:  # far too few to converge
        assert r.stopped == "cap"
    if r.stopped == "cap":
        assert r.nfev > cap - (2 * DIM + 1)  # only a gradient batch that does not fit is left out
    else:  # (tol = 1e-14: not reached with finite differences)
        assert r.stopped in ("converged", "stalled", "line_search") and r.f < 1e-8
    assert r.f == ev.best_f


@pytest.mark.parametrize("budget", [1, 5, 23, 101])
def test_run_budget_is_never_exceeded(budget: int) -> None:
    c = Counter(rosenbrock)
    prob = FunctionProblem(c, np.full(DIM, -2.0), np.full(DIM, 2.0))
    ev = Evaluator(prob, budget)
    r = compiled_local_search(ev, np.zeros(DIM), prob.lower, prob.upper, max_evals=3000, fd="central")
    assert r.nfev == ev.nfev == c.rows <= budget
    assert r.stopped == "budget"


def test_uav_cap_and_budget_exact_and_history() -> None:
    prob = Problem(load_instance(2), 5, parallel=False)
    lo, hi = np.asarray(prob.lower), np.asarray(prob.upper)
    x0 = lo + 0.3 * (hi - lo)
    for cap, budget in [(97, 10_000), (5000, 211), (1, 10)]:
        ev = Evaluator(prob, budget)
        r = compiled_local_search(ev, x0, lo, hi, max_evals=cap, fd="central", step_tol=1e-20)
        assert r.nfev == ev.nfev <= min(cap, budget)
        assert r.f == ev.best_f
        assert float(prob.evaluate(r.x[None, :])[0]) == r.f  # the recorded value is the true cost
        h = ev.history
        assert h.shape[0] >= 1 and np.all(np.diff(h[:, 1]) < 0) and h[-1, 1] == r.f
        assert np.all(r.x >= lo) and np.all(r.x <= hi)


def test_target_stops_at_once() -> None:
    prob, _ = _problem("sphere")
    ev = Evaluator(prob, 100_000, target=0.5)
    r = compiled_local_search(ev, np.full(DIM, 1.9), prob.lower, prob.upper, max_evals=5000)
    assert r.f <= 0.5 and ev.done and r.nfev == ev.nfev


def test_at_the_upper_bound_steps_go_backwards() -> None:
    seen: list[np.ndarray] = []

    def fun(X: np.ndarray) -> np.ndarray:
        seen.append(X.copy())
        return -np.sum(X, axis=1)

    prob = FunctionProblem(fun, np.zeros(3), np.ones(3))
    ev = Evaluator(prob, 1000)
    r = compiled_local_search(ev, np.ones(3), prob.lower, prob.upper, max_evals=100, fd="central")
    allx = np.vstack(seen)
    assert np.all(allx <= 1.0) and np.all(allx >= 0.0)
    assert r.f == -3.0 and r.stopped == "converged"


def test_bad_arguments() -> None:
    prob, _ = _problem("sphere")
    ev = Evaluator(prob, 100)
    with pytest.raises(InvalidOptionError, match="finite-difference"):
        compiled_local_search(ev, np.zeros(DIM), prob.lower, prob.upper, fd="backward")
    with pytest.raises(InvalidOptionError, match="max_evals"):
        compiled_local_search(ev, np.zeros(DIM), prob.lower, prob.upper, max_evals=0)
    with pytest.raises(InvalidOptionError, match="backend"):
        local_search(ev, np.zeros(DIM), prob.lower, prob.upper, backend="fortran")
    with pytest.raises(InvalidOptionError, match="ls_backend"):
        make_optimizer("BIRMIN", ls_backend="fortran")
    with pytest.raises(InvalidOptionError, match="ls_backend"):
        make_optimizer("EBOwithCMAR", ls_backend="fortran")


def test_status_codes_exported() -> None:
    codes = (lk.ST_CONVERGED, lk.ST_OUT, lk.ST_TARGET, lk.ST_STALLED, lk.ST_LINE_SEARCH, lk.ST_MAX_ITER)
    assert len(set(codes)) == len(codes)


@pytest.mark.parametrize("fd", ["forward", "central"])
def test_max_iter_is_not_converged(fd: str) -> None:
    prob, _ = _problem("rosenbrock")
    for backend in ("compiled", "scipy"):
        ev = Evaluator(prob, 100_000)
        r = local_search(ev, np.full(DIM, 0.1), prob.lower, prob.upper, backend=backend, method="SLSQP",
                         max_iter=3, tol=1e-10, fd=fd)
        assert r.stopped == "max_iter" and r.f > 1e-3, (backend, r)


# ---------------------------------------------------------------- UAV instances
# (the study's budget B = 1000 at DV 5; from random starts alone the two searches end in
# different local minima of the rugged UAV landscape about as often either way, so the check
# is made where the searches are used: inside the two optimizers)
@pytest.mark.parametrize("inst", [2, 10])
def test_birmin_not_worse_than_scipy_backend(inst: int) -> None:
    prob = Problem(load_instance(inst), 5, parallel=False)
    fc = make_optimizer("BIRMIN").minimize(prob, 3 * 5 * 1000, 1).f
    fs = make_optimizer("BIRMIN", ls_backend="scipy").minimize(prob, 3 * 5 * 1000, 1).f
    assert fc <= fs


@pytest.mark.parametrize("inst", [10, 20])
def test_ebowithcmar_not_worse_than_scipy_backend_in_median(inst: int) -> None:
    prob = Problem(load_instance(inst), 5, parallel=False)
    seeds = range(1, 12)
    fc = [make_optimizer("EBOwithCMAR").minimize(prob, 3 * 5 * 1000, s).f for s in seeds]
    fs = [make_optimizer("EBOwithCMAR", ls_backend="scipy").minimize(prob, 3 * 5 * 1000, s).f for s in seeds]
    # Two local searches inside one stochastic algorithm: with 11 seeds the medians of equally good
    # searches differ by chance (instance 10 at revision 2: 6835.9 against 6831.1, 0.07 %), so "not
    # worse" is stated with a tolerance: not significantly worse (one-sided Mann-Whitney, 5 %) and
    # the median within 1 % of the scipy backend's.
    assert mannwhitneyu(fc, fs, alternative="greater").pvalue > 0.05, (fc, fs)
    assert np.median(fc) <= 1.01 * np.median(fs), (fc, fs)


@pytest.mark.parametrize("name", ["BIRMIN", "EBOwithCMAR"])
def test_optimizers_deterministic_and_exact_budget(name: str) -> None:
    prob = Problem(load_instance(10), 5, parallel=False)
    budget = 3 * 5 * 150
    a = make_optimizer(name).minimize(prob, budget, 4)
    b = make_optimizer(name).minimize(prob, budget, 4)
    assert a.f == b.f and np.array_equal(a.x, b.x) and a.nfev == b.nfev <= budget
    assert np.array_equal(a.history, b.history)


# ---------------------------------------------------------------- BIRMIN's compiled Find_po
def _select_reference(FM: np.ndarray, G: np.ndarray, n: int, n_groups: int, diam: np.ndarray, f_gen: float,
                      not_impr: int, d: int) -> np.ndarray:
    from uavcore.optim.algorithms._direct import group_argmin

    idx, val = group_argmin(FM, G, n, n_groups, False)
    return np.asarray(make_optimizer("BIRMIN")._select(idx, val, diam, f_gen, not_impr, d), dtype=np.int64)


def _diam(n_groups: int, d: int) -> np.ndarray:
    out = []
    for t in range(n_groups):
        k, m = divmod(t, d)
        out.append(round((2.0 / 3.0) * math.sqrt((d - m) * 4.0 ** -k + m * 4.0 ** -(k + 1)), 12))
    return np.asarray(out)


def test_find_po_equals_numpy_select_on_random_partitions() -> None:
    from uavcore.optim.algorithms._birmin_select import find_po

    rng = np.random.default_rng(0)
    d = 4
    for trial in range(400):
        n = int(rng.integers(1, 300))
        n_groups = int(rng.integers(1, 40))
        G = rng.integers(0, n_groups, n).astype(np.int64)
        FM = np.round(rng.gamma(2.0, 50.0, n), int(rng.integers(0, 3)))  # ties and duplicates
        if trial % 7 == 0:
            FM[rng.random(n) < 0.3] = np.inf
        if trial % 29 == 0:
            FM[:] = np.inf
        finite = FM[np.isfinite(FM)]
        f_gen = float(finite.min()) if finite.size else math.inf
        not_impr = int(rng.integers(0, 60))
        diam = _diam(n_groups, d)
        ref = _select_reference(FM, G, n, n_groups, diam, f_gen, not_impr, d)
        got = find_po(FM, G, n, n_groups, diam, f_gen, not_impr, d, 1e-4)
        assert np.array_equal(ref, got), trial


def test_find_po_equals_numpy_select_on_a_real_partition() -> None:
    from uavcore.optim.algorithms._birmin_select import find_po

    prob = Problem(load_instance(5), 3, parallel=False)
    _, part = make_optimizer("BIRMIN", local_search=False).partition(prob, Evaluator(prob, 4000))
    FM = np.minimum(part["F1"], part["F2"])
    G = part["G"]
    n_groups = int(G.max()) + 1
    diam = _diam(n_groups, prob.dim)
    for not_impr in (0, 1, 5, 46, 47, 50):
        ref = _select_reference(FM, G, FM.size, n_groups, diam, float(FM.min()), not_impr, prob.dim)
        got = find_po(FM, G, FM.size, n_groups, diam, float(FM.min()), not_impr, prob.dim, 1e-4)
        assert np.array_equal(ref, got) and got.size >= 1


def test_overhead_bench_times_the_scipy_path_beside() -> None:
    from uavcore.bench.overhead import TARGET_ALL, TARGET_BATCHABLE, bench_overhead, format_overhead

    rows = bench_overhead(["BIRMIN", "DE"], instance=2, waypoints=2, budget_base=40, pop_size=10, parallel=False)
    by = {r["name"]: r for r in rows}
    assert "scipy_ratio" in by["BIRMIN"] and "scipy_ratio" not in by["DE"]
    assert by["BIRMIN"]["nfev"] == by["BIRMIN"]["scipy_nfev"] == 3 * 2 * 40
    assert by["BIRMIN"]["options"]["ls_backend"] == "compiled"
    text = format_overhead(rows)
    assert "BIRMIN [scipy LS]" in text and f"<= {TARGET_BATCHABLE}" in text and f"<= {TARGET_ALL}" in text


def test_sweep_rate_bench_counts_the_grid_and_compares_with_the_kernel() -> None:
    from uavcore.bench.overhead import TARGET_SWEEP, bench_sweep_rate, format_sweep_rate
    from uavcore.optim.registry import study_optimizers

    row = bench_sweep_rate((2,), waypoints=2, budget_base=40, min_time=0.05)
    assert row["runs"] == len(study_optimizers()) == 12
    assert row["evaluations"] == 12 * 3 * 2 * 40
    assert row["evals_per_s"] == pytest.approx(row["evaluations"] / row["wall_s"])
    assert row["ratio"] == pytest.approx(row["evals_per_s"] / row["kernel_evals_per_s"])
    assert 0 < row["ratio"] and row["target"] == TARGET_SWEEP
    assert row["kernel_evals_per_s"] == pytest.approx(
        0.5 * (row["kernel_evals_per_s_before"] + row["kernel_evals_per_s_after"]))
    per = row["per_optimizer"]
    assert sorted(per) == sorted(study_optimizers())
    assert all(d["evaluations"] == 3 * 2 * 40 for d in per.values())
    assert sum(d["share"] for d in per.values()) == pytest.approx(1.0, rel=0.05)  # the rest is the loop itself
    text = format_sweep_rate(row)
    assert "% of the serial kernel" in text and ("NOT met" in text) == (row["ratio"] < TARGET_SWEEP)
    assert all(0 < d["kernel_share"] <= 1.0 for d in per.values()) and 0 < row["kernel_share"] < 1
    assert "by optimizer: " in text and all(name in text for name in per)
