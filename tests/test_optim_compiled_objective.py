"""The problem-side compiled-objective protocol: non-UAV compiled problems through the compiled
drivers (NM, exact SPSO, the compiled local search), exact counting, one cached specialisation
per objective, the worked example of docs/optimizers.md, and optim's independence of the model."""

from __future__ import annotations

import ast
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numba as nb
import numpy as np
import pytest

import uavcore
from uavcore.optim import Evaluator, minimize
from uavcore.optim._scalar import scalar_objective, specialisation_name, specialise
from uavcore.optim.algorithms._nm_core import _fminsearch, fminsearch_compiled
from uavcore.optim.algorithms._spso_core import spso_async_iteration_compiled
from uavcore.optim.local import compiled_local_search
from uavcore.optim.local_kernels import bounded_qn_compiled
from uavcore.optim.problems import CompiledObjective, CompiledProblem, FunctionProblem

ROOT = Path(__file__).resolve().parents[1]


# ---------------------------------------------------------------- counting compiled objectives
# ``args[-1]`` is a one-element int64 array that every kernel call increments by the points it
# evaluates: the compiled drivers' own count must equal it exactly.
@nb.njit(cache=True)
def _sphere(x, args):
    shift, count = args
    count[0] += 1
    s = 0.0
    for i in range(x.shape[0]):
        s += (x[i] - shift) ** 2
    return s


@nb.njit(cache=True)
def _sphere_batch(X, args, out):
    for r in range(X.shape[0]):
        out[r] = _sphere(X[r], args)


@nb.njit(cache=True)
def _rosen(x, args):
    (count,) = args
    count[0] += 1
    s = 0.0
    for i in range(x.shape[0] - 1):
        s += 100.0 * (x[i + 1] - x[i] ** 2) ** 2 + (1.0 - x[i]) ** 2
    return s


@nb.njit(cache=True)
def _rosen_batch(X, args, out):
    for r in range(X.shape[0]):
        out[r] = _rosen(X[r], args)


def _problem(kind: str, dim: int = 6) -> tuple[CompiledProblem, np.ndarray]:
    count = np.zeros(1, dtype=np.int64)
    if kind == "sphere":
        obj = CompiledObjective(_sphere, _sphere_batch, (0.3, count))
        return CompiledProblem(obj, np.full(dim, -5.0), np.full(dim, 5.0), f"sphere{dim}"), count
    obj = CompiledObjective(_rosen, _rosen_batch, (count,))
    return CompiledProblem(obj, np.full(dim, -2.0), np.full(dim, 2.0), f"rosenbrock{dim}"), count


def _run(prob: CompiledProblem, count: np.ndarray, name: str, budget: int, **kw: object) -> uavcore.OptimizeResult:
    count[0] = 0
    res = minimize(prob, name, budget=budget, seed=4, **kw)
    assert res.nfev == int(count[0]), f"{name}: nfev {res.nfev} != kernel calls {int(count[0])}"
    return res


@pytest.mark.parametrize("kind", ["sphere", "rosenbrock"])
@pytest.mark.parametrize(("name", "opts"), [("NM", {}), ("SPSO", {"pop_size": 20})])
def test_per_point_optimizers_run_compiled_and_count_exactly(name: str, opts: dict, kind: str) -> None:
    """NM and exact SPSO on a compiled non-UAV problem: the compiled run counts every kernel call
    (nfev == calls == budget) and takes exactly the steps of the Python path through the evaluator."""
    prob, count = _problem(kind)
    budget = 3001
    a = _run(prob, count, name, budget, **opts)
    b = _run(prob, count, name, budget, use_numba=False, **opts)
    assert a.nfev == b.nfev == budget
    assert a.f == b.f and np.array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.history, b.history)
    assert a.f == float(prob.evaluate(a.x[None, :])[0])
    assert a.extra == {} and a.feasible  # no describe: f < inf
    # the compiled path ran: the specialisation on these kernels has a compiled signature
    driver = fminsearch_compiled if name == "NM" else spso_async_iteration_compiled
    assert driver(prob.compiled_objective()).signatures


@pytest.mark.parametrize("kind", ["sphere", "rosenbrock"])
@pytest.mark.parametrize("fd", ["forward", "central"])
def test_compiled_local_search_counts_exactly(kind: str, fd: str) -> None:
    """The compiled bounded quasi-Newton search (scalar and batch kernel) on a non-UAV problem:
    counted exactly, the same iterates as the same code run as Python, capped."""
    prob, count = _problem(kind)
    x0 = np.linspace(-1.5, 1.5, prob.dim)
    out = []
    for use_numba in (True, False):
        count[0] = 0
        ev = Evaluator(prob, 100_000)
        r = compiled_local_search(ev, x0, prob.lower, prob.upper, max_evals=5000, tol=1e-10, step_tol=1e-14,
                                  fd=fd, use_numba=use_numba)
        assert r.nfev == ev.nfev == int(count[0]) and r.f == ev.best_f
        out.append((r, ev.history))
    (rc, hc), (rp, hp) = out
    # (tol = 1e-10 is below what a finite-difference gradient resolves: a small change may end it)
    assert rc.stopped == rp.stopped in ("converged", "stalled", "line_search") and rc.nfev == rp.nfev
    assert rc.f == rp.f and np.array_equal(rc.x, rp.x)
    np.testing.assert_array_equal(hc, hp)
    assert rc.f < 1e-8
    assert bounded_qn_compiled(prob.compiled_objective()).signatures
    # a cap below what the search needs is honoured exactly
    count[0] = 0
    ev = Evaluator(prob, 100_000)
    r = compiled_local_search(ev, x0, prob.lower, prob.upper, max_evals=11, fd=fd)
    assert r.stopped == "cap" and r.nfev == ev.nfev == int(count[0]) <= 11


@pytest.mark.parametrize("name", ["BIRMIN", "EBOwithCMAR"])
def test_local_search_optimizers_count_exactly_on_a_compiled_problem(name: str) -> None:
    prob, count = _problem("rosenbrock", 4)
    res = _run(prob, count, name, 2500)
    assert res.nfev <= 2500 and bounded_qn_compiled(prob.compiled_objective()).signatures


def test_problems_without_kernels_take_the_python_path() -> None:
    fp = FunctionProblem(lambda X: np.sum(X**2, axis=1), -np.ones(3), np.ones(3))
    assert not scalar_objective(fp, Evaluator(fp, 10)).jit
    prob, _ = _problem("sphere")
    assert scalar_objective(prob, Evaluator(prob, 10)).jit
    assert not scalar_objective(prob, Evaluator(prob, 10), use_numba=False).jit


# ---------------------------------------------------------------- one specialisation per objective
def test_one_specialisation_per_pair_of_kernels() -> None:
    sph, _ = _problem("sphere")
    sph2, _ = _problem("sphere", 3)  # other data, same kernels: the same compiled driver
    ros, _ = _problem("rosenbrock")
    a, b, c = (fminsearch_compiled(p.compiled_objective()) for p in (sph, sph2, ros))
    assert a is b and a is not c
    na, stable_a = specialisation_name(_fminsearch, sph.compiled_objective())
    nc, stable_c = specialisation_name(_fminsearch, ros.compiled_objective())
    assert stable_a and stable_c and na != nc
    assert re.fullmatch(r"_fminsearch___sphere_[0-9a-f]{12}", na), na
    uav = uavcore.Problem(uavcore.load_instance(0), 3)
    nu, _ = specialisation_name(_fminsearch, uav.compiled_objective())
    assert nu.startswith("_fminsearch__uav_cost_") and nu not in (na, nc)


def test_closure_kernels_are_compiled_but_not_cached() -> None:
    def make(shift: float) -> CompiledObjective:
        @nb.njit
        def one(x, args):
            return np.sum((x - shift) ** 2)

        @nb.njit
        def batch(X, args, out):
            for r in range(X.shape[0]):
                out[r] = one(X[r], args)

        return CompiledObjective(one, batch, ())

    o1, o2 = make(0.1), make(0.7)
    assert specialisation_name(_fminsearch, o1)[0] == specialisation_name(_fminsearch, o2)[0]  # same names
    assert not specialisation_name(_fminsearch, o1)[1]  # ... so they are not cached
    p1 = CompiledProblem(o1, np.full(2, -1.0), np.full(2, 1.0))
    p2 = CompiledProblem(o2, np.full(2, -1.0), np.full(2, 1.0))
    r1, r2 = (minimize(p, "SPSO", budget=2000, seed=1, pop_size=20) for p in (p1, p2))
    assert np.allclose(r1.x, 0.1, atol=1e-3) and np.allclose(r2.x, 0.7, atol=1e-3)  # each on its own kernel
    assert spso_async_iteration_compiled(o1) is not spso_async_iteration_compiled(o2)


def test_kernels_must_be_numba_functions() -> None:
    with pytest.raises(TypeError, match="numba.njit"):
        specialise(_fminsearch, CompiledObjective(lambda x, a: 0.0, _sphere_batch, ()))


# ---------------------------------------------------------------- the worked example, cached across processes
_RUNNER = """
import json, sys
import numpy as np
from uavcore.optim import Evaluator, minimize
from uavcore.optim.algorithms._nm_core import fminsearch_compiled
from uavcore.optim.algorithms._spso_core import spso_async_iteration_compiled
from uavcore.optim.local import compiled_local_search
from uavcore.optim.local_kernels import bounded_qn_compiled
from my_problem import Rosenbrock

prob = Rosenbrock(6)
nm = minimize(prob, "NM", budget=3000, seed=1)
spso = minimize(prob, "SPSO", budget=1000, seed=1, pop_size=20)
ev = Evaluator(prob, 5000)
ls = compiled_local_search(ev, np.zeros(6), prob.lower, prob.upper, max_evals=5000)
obj = prob.compiled_objective()
stats = {n: d(obj).stats for n, d in (("nm", fminsearch_compiled), ("spso", spso_async_iteration_compiled),
                                      ("ls", bounded_qn_compiled))}
print(json.dumps({
    "f": [nm.f, spso.f, ls.f], "nfev": [nm.nfev, spso.nfev, ls.nfev], "extra": dict(nm.extra), "str": str(nm),
    "hits": {n: sum(s.cache_hits.values()) for n, s in stats.items()},
    "misses": {n: sum(s.cache_misses.values()) for n, s in stats.items()},
}))
"""


def _example_source() -> str:
    text = (ROOT / "docs" / "optimizers.md").read_text()
    blocks = re.findall(r"```python\n(# my_problem\.py.*?)```", text, flags=re.S)
    assert len(blocks) == 1, "docs/optimizers.md must hold one ```python block starting '# my_problem.py'"
    return blocks[0]


def test_worked_example_runs_compiled_and_a_second_process_loads_it_from_cache(tmp_path: Path) -> None:
    """The non-UAV compiled problem of docs/optimizers.md, written to a module: in a fresh
    process NM, SPSO and the compiled local search run compiled on its kernels; a second
    process loads the three specialisations from the disk cache (no compilation)."""
    (tmp_path / "my_problem.py").write_text(_example_source())
    (tmp_path / "runner.py").write_text(_RUNNER)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
           "PYTHONPATH": os.pathsep.join([str(tmp_path), str(ROOT)])}
    runs = []
    for _ in range(2):
        p = subprocess.run([sys.executable, "runner.py"], cwd=tmp_path, env=env, capture_output=True, text=True,
                           timeout=600, check=False)
        assert p.returncode == 0, p.stderr[-3000:]
        runs.append(json.loads(p.stdout.strip().splitlines()[-1]))
    first, second = runs
    assert first["f"] == second["f"] and first["nfev"] == second["nfev"] == [3000, 1000, first["nfev"][2]]
    assert first["f"][0] < 1e-6 and first["f"][2] < 1e-6
    assert first["extra"]["distance"] == second["extra"]["distance"] < 1e-3
    assert "max |x_i - 1| = " in first["str"] and first["extra"]["summary"] in first["str"]
    assert sum(first["misses"].values()) == 3  # compiled once each in the first process ...
    assert second["misses"] == {"nm": 0, "spso": 0, "ls": 0}  # ... and loaded in the second
    assert all(v >= 1 for v in second["hits"].values()), second


# ---------------------------------------------------------------- optim knows nothing of the model
def _package(path: Path) -> str:
    """The package a module of the repository belongs to (``uavcore.optim.algorithms`` for its modules)."""
    mod = ".".join(path.relative_to(ROOT).with_suffix("").parts)
    return mod.removesuffix(".__init__") if path.name == "__init__.py" else mod.rsplit(".", 1)[0]


def _imports(path: Path, pkg: str) -> list[tuple[int, str]]:
    """Every module (or name of a module) that ``path``, a module of package ``pkg``, imports,
    at any nesting level, relative imports resolved."""
    tree = ast.parse(path.read_text(), filename=str(path))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = pkg.split(".")
                base = ".".join(parts[: len(parts) - node.level + 1] + ([base] if base else []))
            out += [(node.lineno, f"{base}.{a.name}") for a in node.names]  # (a name may be a module)
    return out


# What uavcore/optim may import of uavcore: itself, the errors, the RNG helpers and the libm-backed
# elementwise functions (leaf modules; route seeding is the caller's: it builds x0 with
# uavcore.route.seed, so optim imports neither the model nor the oracle).
_ALLOWED = ("uavcore.optim", "uavcore.errors", "uavcore.rng", "uavcore.fpmath")
_ALLOWED_EXCEPTIONS: set[tuple[str, str]] = set()


def test_optim_does_not_import_the_model() -> None:
    files = sorted((ROOT / "uavcore" / "optim").rglob("*.py"))
    assert len(files) > 30
    bad, seen = [], set()
    for f in files:
        rel = f.relative_to(ROOT).as_posix()
        for line, mod in _imports(f, _package(f)):
            if not (mod == "uavcore" or mod.startswith("uavcore.")):
                continue
            if mod == "uavcore.model" or mod.startswith("uavcore.model."):
                bad.append(f"{rel}:{line}: imports {mod}")
            elif (rel, mod) in _ALLOWED_EXCEPTIONS:
                seen.add((rel, mod))
            elif not any(mod == a or mod.startswith(a + ".") for a in _ALLOWED):
                bad.append(f"{rel}:{line}: imports {mod} (not in {_ALLOWED})")
    assert not bad, "\n".join(bad)
    assert seen == _ALLOWED_EXCEPTIONS  # (drop an exception once it is gone)


def test_the_import_scan_sees_what_it_must_reject(tmp_path: Path) -> None:
    """The scan itself: absolute, relative, aliased and function-level imports of the model."""
    probe = tmp_path / "probe.py"
    probe.write_text("import uavcore.model.problem as P\nfrom uavcore import model\n"
                     "def f():\n    from ...model._kernels import cost_one\n    from . import _scalar\n"
                     "    return cost_one\n")
    mods = [m for _, m in _imports(probe, "uavcore.optim.algorithms")]
    assert mods == ["uavcore.model.problem", "uavcore.model", "uavcore.model._kernels.cost_one",
                    "uavcore.optim.algorithms._scalar"]
    assert _package(ROOT / "uavcore" / "optim" / "algorithms" / "nm.py") == "uavcore.optim.algorithms"
    assert _package(ROOT / "uavcore" / "optim" / "__init__.py") == "uavcore.optim"


@pytest.mark.parametrize(("instance", "dv"), [(1, 10), (8, 5), (30, 20)])
def test_uav_objective_equals_evaluate_bit_for_bit(instance: int, dv: int) -> None:
    """The drivers' UAV kernels (threat table, cosines and scratch prepared once per run) give
    exactly the batch kernel's values, on random points, corners of the box and NaN rows."""
    prob = uavcore.Problem(uavcore.load_instance(instance), dv, parallel=False)
    rng = np.random.default_rng(instance)
    X = np.vstack([prob.random(300, rng), prob.lower, prob.upper, 0.5 * (prob.lower + prob.upper)])
    obj = prob.compiled_objective()
    one = np.array([obj.scalar(x, obj.args) for x in X])
    batch = np.empty(len(X))
    obj.batch(X, obj.args, batch)
    ref = prob.evaluate(X)
    assert np.array_equal(one, ref) and np.array_equal(batch, ref)
    bad = X[0].copy()
    bad[4] = np.nan
    assert np.isnan(obj.scalar(bad, obj.args))  # the drivers map NaN to +inf themselves
    assert obj.scalar(X[1], obj.args) == ref[1]  # a NaN point leaves nothing behind in the scratch


def test_every_uav_objective_owns_its_scratch() -> None:
    """Two runs on one problem (e.g. concurrent requests of the node) never share writable
    buffers: each compiled_objective() call prepares its own scratch; the data are shared."""
    prob = uavcore.Problem(uavcore.load_instance(0), 10, parallel=False)
    a, b = prob.compiled_objective(), prob.compiled_objective()
    assert a.args[0] is b.args[0]  # the terrain is shared, read-only
    sa, sb = a.args[-1], b.args[-1]
    assert all(x is not y and not np.shares_memory(x, y) for x, y in zip(sa, sb))
