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
           "SupportsDescribe", "SupportsEvaluateMin", "SupportsVerdict", "rotated_ellipsoid", "sphere"]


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
