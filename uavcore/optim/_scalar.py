"""Scalar (point-by-point) objectives for the optimizers that cannot batch (NM, exact SPSO,
the compiled local search), and the compilation of their drivers per objective.

Per-point algorithms ("drivers") are written once, as plain Python functions that call two
module-level names: ``_objective(x, args) -> float`` (one point) and, where they evaluate
batches, ``_objective_batch(X, args, out)``. Their modules import those names as
:func:`unbound_objective` / :func:`unbound_objective_batch`, which only raise: a driver
runs with the names rebound. :func:`scalar_objective` picks how:

* for a problem with a compiled objective (:class:`~uavcore.optim.problems.CompiledObjective`,
  from ``problem.compiled_objective()``) the driver is compiled with Numba with both names
  bound to the problem's kernels (:func:`specialise`: one compiled driver per objective,
  cached on disk); the evaluated points are recorded and handed to the
  :class:`~uavcore.optim.evaluator.Evaluator` afterwards with ``tell_external``;
* for any other :class:`~uavcore.optim.problems.BoxProblem` (test functions) the same code
  runs as ordinary Python (:func:`rebind`) and ``fun`` evaluates through the evaluator.

Why a specialisation per objective rather than the kernel as an argument: Numba does not
cache a function that takes another compiled function as an argument (every process would
recompile the drivers). A specialisation is the driver's code object with its own globals
and its own qualified name, ``<driver>__<kernel>_<hash>``: Numba names its cache files after
the file and the qualified name (the cache index holds the signature and the bytecode, not
the globals), so each objective gets cache files of its own and a later process loads them.
"""

from __future__ import annotations

import hashlib
import types
from collections.abc import Callable, Mapping
from typing import Any

import numba as nb
import numpy as np

from uavcore.optim.evaluator import Evaluator
from uavcore.optim.problems import BoxProblem, CompiledObjective

__all__ = ["ScalarObjective", "rebind", "scalar_objective", "specialisation_name", "specialise",
           "unbound_objective", "unbound_objective_batch"]


def unbound_objective(x: np.ndarray, args: Any) -> float:
    """The objective slot of a driver before it is bound: raises (see the module docstring)."""
    msg = "a driver's objective is bound by uavcore.optim._scalar.specialise or rebind; this one is not"
    raise TypeError(msg)


def unbound_objective_batch(X: np.ndarray, args: Any, out: np.ndarray) -> None:
    """The batch-objective slot of a driver before it is bound: raises (see the module docstring)."""
    msg = "a driver's batch objective is bound by uavcore.optim._scalar.specialise or rebind; this one is not"
    raise TypeError(msg)


def rebind(driver: types.FunctionType, names: Mapping[str, Any], qualname: str) -> types.FunctionType:
    """The code of ``driver`` as a new function whose globals have ``names`` rebound.

    Args:
        driver: a plain Python function (a driver's source function).
        names: global names to rebind (e.g. ``{"_objective": fun}``) for the new function only.
        qualname: the new function's ``__qualname__`` (Numba names its cache files after it).
    """
    g = dict(driver.__globals__)
    g.update(names)
    fn = types.FunctionType(driver.__code__, g, driver.__name__, driver.__defaults__, driver.__closure__)
    fn.__qualname__ = qualname
    fn.__module__ = driver.__module__
    fn.__doc__ = driver.__doc__
    return fn


def _py_func(kernel: Any, what: str) -> types.FunctionType:
    py = getattr(kernel, "py_func", None)
    if not isinstance(py, types.FunctionType):
        msg = f"CompiledObjective.{what} must be a numba.njit function, got {type(kernel).__name__}"
        raise TypeError(msg)
    return py


def specialisation_name(driver: types.FunctionType, objective: CompiledObjective) -> tuple[str, bool]:
    """The qualified name of ``driver`` specialised on ``objective``, and whether it may be cached.

    The name is ``<driver>__<scalar kernel>_<12 hex digits>``, the digits a hash of the module
    and qualified names of both kernels. Cached only when both kernels are module-level
    functions (no closure, no ``<locals>`` in the name): only then do the names identify
    the code (two closures of one factory share their names).
    """
    scalar = _py_func(objective.scalar, "scalar")
    batch = _py_func(objective.batch, "batch")
    ident = "|".join(f"{f.__module__}.{f.__qualname__}" for f in (scalar, batch))
    digest = hashlib.sha256(ident.encode()).hexdigest()[:12]
    stable = all(f.__closure__ is None and "<locals>" not in f.__qualname__ for f in (scalar, batch))
    return f"{driver.__qualname__}__{scalar.__name__}_{digest}", stable


_SPECIALISED: dict[tuple[types.CodeType, Any, Any], Any] = {}


def specialise(driver: types.FunctionType, objective: CompiledObjective) -> Any:
    """``driver`` compiled with Numba on the kernels of ``objective`` (once per process and
    pair of kernels; cached on disk, see :func:`specialisation_name`).

    ``driver`` calls ``_objective(x, args)`` and possibly ``_objective_batch(X, args, out)``;
    the compiled function takes ``objective.args`` where the driver takes ``args``.

    Raises:
        TypeError: a kernel of ``objective`` is not a Numba ``njit`` function.
    """
    key = (driver.__code__, objective.scalar, objective.batch)
    hit = _SPECIALISED.get(key)
    if hit is None:
        qualname, stable = specialisation_name(driver, objective)
        fn = rebind(driver, {"_objective": objective.scalar, "_objective_batch": objective.batch}, qualname)
        hit = nb.njit(cache=stable)(fn)
        _SPECIALISED[key] = hit
    return hit


class ScalarObjective:
    """How a per-point algorithm evaluates on one problem.

    Attributes:
        fun: ``fun(x, args) -> float`` (a Numba kernel or a Python callable).
        args: the second argument of ``fun``.
        compiled: the problem's compiled objective, or ``None`` on the Python path.
        jit: True when ``compiled`` is set; the algorithm must then run compiled
            (:func:`specialise`), respect ``cap`` itself, record its points and report them
            with :meth:`Evaluator.tell_external`.
    """

    def __init__(self, fun: Callable[..., float], args: Any, compiled: CompiledObjective | None) -> None:
        self.fun = fun
        self.args = args
        self.compiled = compiled
        self.jit = compiled is not None


def scalar_objective(problem: BoxProblem, ev: Evaluator, use_numba: bool = True) -> ScalarObjective:
    """The scalar objective of ``problem``: its compiled kernels when it has them, else ``ev``.

    Args:
        problem: the problem being minimised; compiled when it has ``compiled_objective()``
            returning a :class:`CompiledObjective`.
        ev: the run's evaluator (used directly in the Python fallback).
        use_numba: allow the compiled path (False forces the Python path, e.g. in tests).
    """
    make = getattr(problem, "compiled_objective", None)
    compiled = make() if use_numba and callable(make) else None
    if compiled is not None:
        return ScalarObjective(compiled.scalar, compiled.args, compiled)

    def fun(x: np.ndarray, args: Any) -> float:
        return ev.scalar(x)

    return ScalarObjective(fun, None, None)
