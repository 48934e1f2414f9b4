"""What an optimizer sees of a problem (:class:`BoxProblem`, with its optional compiled
objective and result description) and generic box problems (sphere, ellipsoid, ...) for
optimizer tests.

The optimizers know nothing of any particular model: a problem is its box and its batch
objective, and optionally

* ``compiled_objective() -> CompiledObjective | None`` (:class:`SupportsCompiledObjective`):
  the objective as Numba kernels. The per-point optimizers (NM, exact SPSO) and the compiled
  local search (BIRMIN, EBOwithCMAR) then run compiled on those kernels, with no Python per
  evaluation (:mod:`uavcore.optim._scalar`); without it (or when it returns ``None``) they
  run the same code as Python through the evaluator;
* ``describe(x) -> Mapping[str, Any]`` (:class:`SupportsDescribe`): facts about the best
  point that :class:`~uavcore.optim.result.OptimizeResult` carries as ``extra`` (computed
  after the run, not counted in ``nfev``);
* ``verdict(x) -> bool`` (:class:`SupportsVerdict`): whether the best point violates none of
  the problem's constraints, the result's ``feasible`` (computed after the run, not counted;
  without it a result is feasible when its cost is finite);
* ``evaluate_min(X) -> (f, f_min)`` (:class:`SupportsEvaluateMin`): ``evaluate`` that returns a
  fresh array with NaN already mapped to ``+inf``, and its minimum; the evaluator then takes both
  as they are instead of copying the values and reducing them again (a few microseconds per
  batch, which is most of the evaluator's own time);
* ``name`` (a string, the result's ``problem``) and ``n_waypoints`` (an integer with
  ``dim == 3 * n_waypoints``: a path of interleaved spherical steps, which the
  variable-dimension optimizer ``VD`` refines stage by stage).

:class:`uavcore.Problem` has all of them; :class:`CompiledProblem` is a box problem made
from a :class:`CompiledObjective` alone.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from uavcore.fpmath import power
from uavcore.optim.ops.linalg import matmul_nt, qr

__all__ = ["BoxProblem", "CompiledObjective", "CompiledProblem", "FunctionProblem", "SupportsCompiledObjective",
           "SupportsDescribe", "SupportsEvaluateMin", "SupportsVerdict", "as_problem", "box_bounds",
           "rotated_ellipsoid", "sphere"]


@runtime_checkable
class BoxProblem(Protocol):
    """What an optimizer sees: box bounds and a batch objective ``f(X[pop, dim]) -> [pop]``.

    Optional members (see the module docstring): ``compiled_objective()``, ``describe(x)``,
    ``verdict(x)``, ``name``, ``n_waypoints``.
    """

    lower: np.ndarray
    upper: np.ndarray
    dim: int

    def evaluate(self, X: np.ndarray) -> np.ndarray:
        """Objective values of the rows of X."""
        ...


@dataclass(frozen=True)
class CompiledObjective:
    """A problem's objective as Numba kernels, for the optimizers' compiled drivers.

    Attributes:
        scalar: an ``@numba.njit`` function ``scalar(x, args) -> float``, the cost of one
            point ``x[dim]`` (float64, inside the box).
        batch: an ``@numba.njit`` function ``batch(X, args, out) -> None`` writing the cost
            of every row of ``X[pop, dim]`` into ``out[pop]`` on one thread (the gradient
            batches of the compiled local search); row by row equal to ``scalar``.
        args: the second argument of both: the problem's data (a tuple of arrays and
            numbers, as Numba takes it). It may also hold scratch buffers that the kernels
            write (the UAV cost keeps one point's work arrays there); the drivers use one
            ``CompiledObjective`` per run, serially, so a problem that does this returns fresh
            buffers from every ``compiled_objective()`` call.

    Both kernels must give exactly the values of the problem's ``evaluate`` (the compiled
    and the Python paths of an optimizer then agree). A driver is compiled once per pair
    ``(scalar, batch)`` and cached on disk under a name made of their module and qualified
    names, so define the kernels at module level (``cache=True`` is then worth setting on
    them too); kernels made inside a function (closures) are compiled in every process.
    """

    scalar: Any
    batch: Any
    args: Any = ()


@runtime_checkable
class SupportsCompiledObjective(Protocol):
    """A problem whose objective the compiled drivers can call directly."""

    def compiled_objective(self) -> CompiledObjective | None:
        """The objective as Numba kernels, or ``None`` to run through the evaluator."""
        ...


@runtime_checkable
class SupportsEvaluateMin(Protocol):
    """A problem with the evaluator's fast path (see the module docstring)."""

    def evaluate_min(self, X: np.ndarray) -> tuple[np.ndarray, float]:
        """``(f, f_min)``: the values of the rows of ``X`` as a fresh float64 array (NaN mapped
        to ``+inf``, nothing else changed) and their minimum (``+inf`` for no rows)."""
        ...


@runtime_checkable
class SupportsDescribe(Protocol):
    """A problem that describes a point for the result (``OptimizeResult.extra``)."""

    def describe(self, x: np.ndarray) -> Mapping[str, Any]:
        """Facts about the point ``x[dim]``.

        The key the result reads: ``"summary"`` (one line of text that ``str(result)``
        prints). Any other key is the problem's own (e.g. the UAV cost's ``"breakdown"`` and
        ``"collisions"``); feasibility is :class:`SupportsVerdict`'s, not a key.
        """
        ...


@runtime_checkable
class SupportsVerdict(Protocol):
    """A problem that judges a point feasible (``OptimizeResult.feasible``)."""

    def verdict(self, x: np.ndarray) -> bool:
        """True when the point ``x[dim]`` violates none of the problem's constraints."""
        ...


class FunctionProblem:
    """A box problem from a batch function ``fun(X[pop, dim]) -> f[pop]``."""

    def __init__(self, fun: Callable[[np.ndarray], np.ndarray], lower: np.ndarray, upper: np.ndarray,
                 name: str = "function") -> None:
        self.lower = np.asarray(lower, dtype=np.float64)
        self.upper = np.asarray(upper, dtype=np.float64)
        if self.lower.shape != self.upper.shape or self.lower.ndim != 1:
            msg = "lower and upper must be 1-D arrays of the same length"
            raise ValueError(msg)
        if not np.all(self.lower < self.upper):
            msg = "every lower bound must be below its upper bound"
            raise ValueError(msg)
        self.dim = int(self.lower.size)
        self.fun = fun
        self.name = name

    def evaluate(self, X: np.ndarray) -> np.ndarray:
        """Objective values of the rows of X."""
        return np.asarray(self.fun(np.atleast_2d(X)), dtype=np.float64)


def box_bounds(bounds: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(lower, upper)`` float arrays from scipy-style bounds.

    Accepts a sequence of ``(low, high)`` pairs, one per coordinate (``[(-5, 5)] * 3``), or an
    object with ``lb`` and ``ub`` arrays (``scipy.optimize.Bounds``).

    Raises:
        ValueError: not of either form, non-finite values, or a low bound not below its high one
            (naming the coordinate).
    """
    if hasattr(bounds, "lb") and hasattr(bounds, "ub"):
        lo = np.array(bounds.lb, dtype=np.float64, ndmin=1)
        hi = np.array(bounds.ub, dtype=np.float64, ndmin=1)
        lo, hi = np.broadcast_arrays(lo, hi)
    else:
        try:
            pairs = np.array(bounds, dtype=np.float64)
        except (TypeError, ValueError):
            pairs = np.empty(0)
        if pairs.ndim != 2 or pairs.shape[1] != 2 or pairs.shape[0] < 1:
            msg = (f"bounds must be a sequence of (low, high) pairs, one per coordinate (e.g. [(-5, 5)] * 3), "
                   f"or a scipy.optimize.Bounds; got {bounds!r}")
            raise ValueError(msg)
        lo, hi = pairs[:, 0], pairs[:, 1]
    bad = ~(np.isfinite(lo) & np.isfinite(hi) & (lo < hi))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        msg = f"bounds of coordinate {i}: ({lo[i]!r}, {hi[i]!r}) must be finite with low < high"
        raise ValueError(msg)
    return np.array(lo, dtype=np.float64), np.array(hi, dtype=np.float64)


def _pointwise(fun: Callable[[np.ndarray], Any]) -> Callable[[np.ndarray], np.ndarray]:
    """A batch function calling ``fun(x) -> float`` on each row."""

    def batch(X: np.ndarray) -> np.ndarray:
        out = np.empty(len(X))
        for k, x in enumerate(X):
            v = np.asarray(fun(x.copy()), dtype=np.float64)
            if v.size != 1:
                msg = (f"the objective returned {v.size} values for one point; a function of a whole batch "
                       "X[pop, dim] -> f[pop] needs vectorized=True")
                raise ValueError(msg)
            out[k] = float(v.reshape(()))
        return out

    return batch


def as_problem(problem: Any, bounds: Any = None, *, vectorized: bool = False) -> BoxProblem:
    """The :class:`BoxProblem` for ``problem``: a problem object as it is, or a plain callable with
    ``bounds`` (scipy-style, see :func:`box_bounds`) as a :class:`FunctionProblem`.

    Args:
        problem: a :class:`BoxProblem`, or a callable ``fun(x[dim]) -> float`` (with
            ``vectorized=True``: ``fun(X[pop, dim]) -> f[pop]``, one row per point; note that
            scipy's ``vectorized`` passes the transpose).
        bounds: the box of a callable (required for it; not allowed with a problem object,
            whose box is its own).
        vectorized: the callable takes a whole batch.

    Raises:
        TypeError: neither a problem nor a callable, a callable without ``bounds``, or ``bounds``
            with a problem object.
    """
    if isinstance(problem, BoxProblem):
        if bounds is not None:
            msg = "bounds= is for a plain function; a problem object has its own box (lower, upper)"
            raise TypeError(msg)
        return problem
    if not callable(problem):
        msg = (f"expected a problem (lower, upper, dim and evaluate(X)) or a function of x, got "
               f"{type(problem).__name__}")
        raise TypeError(msg)
    if bounds is None:
        msg = ("a plain function needs its box: minimize(fun, optimizer, bounds=[(low, high), ...], budget=...), "
               "or wrap it as uavcore.optim.FunctionProblem(fun_of_batch, lower, upper)")
        raise TypeError(msg)
    lo, hi = box_bounds(bounds)
    name = getattr(problem, "__name__", None) or type(problem).__name__
    return FunctionProblem(problem if vectorized else _pointwise(problem), lo, hi, name)


class CompiledProblem(FunctionProblem):
    """A box problem from a :class:`CompiledObjective`: ``evaluate`` runs its batch kernel,
    and the compiled drivers run on its kernels (``compiled_objective()``).

    Args:
        objective: the compiled objective.
        lower, upper: box bounds.
        name: the problem's name.
    """

    def __init__(self, objective: CompiledObjective, lower: np.ndarray, upper: np.ndarray,
                 name: str = "compiled") -> None:
        super().__init__(self._batch, lower, upper, name)
        self.objective = objective

    def _batch(self, X: np.ndarray) -> np.ndarray:
        X = np.ascontiguousarray(X, dtype=np.float64)
        if X.ndim != 2 or X.shape[1] != self.dim:
            msg = f"X must have shape (pop, {self.dim}), got {X.shape}"
            raise ValueError(msg)
        out = np.empty(X.shape[0])
        self.objective.batch(X, self.objective.args, out)
        return out

    def compiled_objective(self) -> CompiledObjective:
        """The objective the problem was made from."""
        return self.objective


def sphere(dim: int, shift: float = 0.3, lo: float = -5.0, hi: float = 5.0) -> FunctionProblem:
    """Shifted sphere ``sum((x - shift)^2)`` on ``[lo, hi]^dim`` (minimum 0)."""
    return FunctionProblem(lambda X: np.sum((X - shift) ** 2, axis=1), np.full(dim, lo), np.full(dim, hi),
                           f"sphere{dim}")


def rotated_ellipsoid(dim: int, cond: float = 1e4, seed: int = 0, lo: float = -5.0,
                      hi: float = 5.0) -> FunctionProblem:
    """Rotated ellipsoid with condition number ``cond`` and a fixed random rotation (minimum 0 at 0.5)."""
    rng = np.random.default_rng(seed)
    Q, _ = qr(rng.standard_normal((dim, dim)))
    w = power(cond, np.arange(dim) / max(dim - 1, 1))

    def f(X: np.ndarray) -> np.ndarray:
        Z = matmul_nt(np.asarray(X, dtype=np.float64) - 0.5, Q)
        return np.sum(w * Z * Z, axis=1)

    return FunctionProblem(f, np.full(dim, lo), np.full(dim, hi), f"rot_ellipsoid{dim}")
