"""The UAV cost as a :class:`~uavcore.optim.problems.CompiledObjective`: the kernels that
the optimizers' compiled drivers (NM, exact SPSO, the compiled local search) call.

:meth:`uavcore.Problem.compiled_objective` pairs them with the problem's data
(``Problem.kernel_args``). They are thin adapters from the drivers' calling convention,
``f(x, args)`` and ``f(X, args, out)``, to the model's kernels in :mod:`._kernels`.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from uavcore.model._kernels import cost_batch_serial, cost_one
from uavcore.optim.problems import CompiledObjective

__all__ = ["uav_cost", "uav_cost_batch", "uav_objective"]


@nb.njit(cache=True)
def uav_cost(x, args):
    """UAV cost of one point; ``args = Problem.kernel_args``."""
    H, start, goal, threats, heights, p = args
    return cost_one(x, H, start, goal, threats, heights, p)


@nb.njit(cache=True)
def uav_cost_batch(X, args, out):
    """UAV cost of every row of ``X`` into ``out`` (one thread); ``args = Problem.kernel_args``."""
    H, start, goal, threats, heights, p = args
    cost_batch_serial(X, H, start, goal, threats, heights, p, out, np.empty((0, 4)))


def uav_objective(args: tuple[np.ndarray, ...]) -> CompiledObjective:
    """The compiled UAV objective on ``args = (H, start, goal, threats, heights, params)``."""
    return CompiledObjective(uav_cost, uav_cost_batch, tuple(args))
