"""Initial populations: uniform in the box, warm-start rows first."""

from __future__ import annotations

import numpy as np

from uavcore.errors import InvalidOptionError
from uavcore.optim.evaluator import Evaluator

__all__ = ["initial_population", "uniform_population"]


def uniform_population(rng: np.random.Generator, n: int, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """``n`` points drawn uniformly in the box: ``lower + U(0,1) * (upper - lower)``."""
    return lower + rng.random((n, lower.size)) * (upper - lower)


def initial_population(ev: Evaluator, rng: np.random.Generator, n: int, lower: np.ndarray,
                       upper: np.ndarray) -> np.ndarray:
    """The initial population: uniform in the box, its first rows replaced by the run's ``x0``.

    The uniform draw is made in full either way, so a run without ``x0`` is unchanged and a
    warm-started run consumes the same random stream.

    Raises:
        InvalidOptionError: ``x0`` has more rows than the population.
    """
    X = uniform_population(rng, n, lower, upper)
    x0 = ev.x0
    if x0 is not None:
        if x0.shape[0] > n:
            msg = f"x0 has {x0.shape[0]} points but the initial population has only {n} rows"
            raise InvalidOptionError(msg)
        X[: x0.shape[0]] = x0
    return X
