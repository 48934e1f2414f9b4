"""What an optimizer sees of a problem (:class:`BoxProblem`) and generic box problems
(sphere, ellipsoid, ...) for optimizer tests."""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["BoxProblem", "FunctionProblem", "rotated_ellipsoid", "sphere"]


@runtime_checkable
class BoxProblem(Protocol):
    """What an optimizer sees: box bounds and a batch objective ``f(X[pop, dim]) -> [pop]``."""

    lower: np.ndarray
    upper: np.ndarray
    dim: int

    def evaluate(self, X: np.ndarray) -> np.ndarray:
        """Objective values of the rows of X."""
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


def sphere(dim: int, shift: float = 0.3, lo: float = -5.0, hi: float = 5.0) -> FunctionProblem:
    """Shifted sphere ``sum((x - shift)^2)`` on ``[lo, hi]^dim`` (minimum 0)."""
    return FunctionProblem(lambda X: np.sum((X - shift) ** 2, axis=1), np.full(dim, lo), np.full(dim, hi),
                           f"sphere{dim}")


def rotated_ellipsoid(dim: int, cond: float = 1e4, seed: int = 0, lo: float = -5.0,
                      hi: float = 5.0) -> FunctionProblem:
    """Rotated ellipsoid with condition number ``cond`` and a fixed random rotation (minimum 0 at 0.5)."""
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.standard_normal((dim, dim)))
    w = cond ** (np.arange(dim) / max(dim - 1, 1))

    def f(X: np.ndarray) -> np.ndarray:
        Z = (X - 0.5) @ Q.T
        return np.sum(w * Z * Z, axis=1)

    return FunctionProblem(f, np.full(dim, lo), np.full(dim, hi), f"rot_ellipsoid{dim}")
