"""Scalar (point-by-point) objectives for the optimizers that cannot batch (NM, exact SPSO).

Per-point algorithms are written once, as plain Python functions taking an objective
``fun(x, args) -> float``; :func:`scalar_objective` picks how they run:

* for a :class:`uavcore.Problem` the function is compiled with Numba and ``fun`` is
  :func:`uav_cost`, which calls the model's Numba kernel
  :func:`uavcore.model._kernels.cost_one` directly (no Python per evaluation); the
  evaluated points are recorded and handed to the :class:`~uavcore.optim.evaluator.Evaluator`
  afterwards with ``tell_external``;
* for any other :class:`~uavcore.optim.problems.BoxProblem` (test functions) the same
  function runs as ordinary Python and ``fun`` evaluates through the evaluator.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numba as nb
import numpy as np

from uavcore.model._kernels import cost_one
from uavcore.optim.evaluator import Evaluator
from uavcore.optim.problems import BoxProblem

__all__ = ["ScalarObjective", "scalar_objective", "uav_cost"]


@nb.njit(cache=True)
def uav_cost(x, args):
    """UAV cost of one point; ``args = Problem.kernel_args``."""
    H, start, goal, threats, heights, p = args
    return cost_one(x, H, start, goal, threats, heights, p)


class ScalarObjective:
    """How a per-point algorithm evaluates on one problem.

    Attributes:
        fun: ``fun(x, args) -> float`` (a Numba dispatcher or a Python callable).
        args: the second argument of ``fun``.
        jit: True when ``fun`` is a Numba kernel; the algorithm must then run compiled,
            respect ``cap`` itself, record its points and report them with
            :meth:`Evaluator.tell_external`.
    """

    def __init__(self, fun: Callable[..., float], args: Any, jit: bool) -> None:
        self.fun = fun
        self.args = args
        self.jit = jit


def scalar_objective(problem: BoxProblem, ev: Evaluator, use_numba: bool = True) -> ScalarObjective:
    """The scalar objective of ``problem``: the Numba kernel for UAV problems, else ``ev``.

    Args:
        problem: the problem being minimised.
        ev: the run's evaluator (used directly in the Python fallback).
        use_numba: allow the compiled path (False forces the Python path, e.g. in tests).
    """
    kernel_args = getattr(problem, "kernel_args", None)
    if use_numba and kernel_args is not None and callable(getattr(problem, "breakdown", None)):
        return ScalarObjective(uav_cost, tuple(kernel_args), True)

    def fun(x: np.ndarray, args: Any) -> float:
        return ev.scalar(x)

    return ScalarObjective(fun, None, False)
