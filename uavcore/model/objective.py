"""The UAV cost as a :class:`~uavcore.optim.problems.CompiledObjective`: the kernels that
the optimizers' compiled drivers (NM, exact SPSO, the compiled local search) call.

:meth:`uavcore.Problem.compiled_objective` pairs them with the problem's data prepared for
one run (:func:`objective_args`). They are thin adapters from the drivers' calling
convention, ``f(x, args)`` and ``f(X, args, out)``, to the model's row kernel in
:mod:`._kernels`.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from uavcore.model._kernels import (
    DEG2RAD,
    P_CLIMB_MAX,
    P_TURN_MAX,
    P_W1,
    P_W2,
    P_W3,
    P_W4,
    S_ROWS,
    _row_terms,
    prepare_threats,
)
from uavcore.optim.problems import CompiledObjective

__all__ = ["objective_args", "uav_cost", "uav_cost_batch", "uav_objective"]


@nb.njit(cache=True)
def _angle_cosines(p):
    """The cosines of the turn and climb thresholds, computed as the batch kernels do."""
    return math.cos(p[P_TURN_MAX] * DEG2RAD), math.cos(p[P_CLIMB_MAX] * DEG2RAD)


def objective_args(kernel_args: tuple[np.ndarray, ...], dim: int) -> tuple:
    """The drivers' ``args`` for points of ``dim`` variables, from ``Problem.kernel_args =
    (H, start, goal, threats, heights, params)``.

    :func:`uavcore.model._kernels.cost_one` prepares the threat table and two cosines and
    allocates four scratch buffers on every call (~0.3 µs of a ~1.5 µs evaluation at DV 10).
    Here that is done once: the tuple holds the data, the prepared table and cosines, and
    one point's scratch buffers. Each evaluation does the same arithmetic as the batch
    kernel, so values are bit for bit those of :meth:`uavcore.Problem.evaluate`.

    The scratch buffers make the tuple the property of one caller (one serial driver): every
    call returns fresh ones, so each run (each :meth:`uavcore.Problem.compiled_objective`
    call) has its own and concurrent runs on one problem share nothing writable.
    """
    H, start, goal, threats, heights, p = kernel_args
    T = prepare_threats(threats, heights, p)
    cos_turn, cos_climb = _angle_cosines(p)
    scratch = (np.empty((S_ROWS, dim // 3 + 2)), np.empty(T.shape[1]), np.empty(4))
    return (H, start, goal, T, p, cos_turn, cos_climb, scratch)


@nb.njit(cache=True)
def uav_cost(x, args):
    """UAV cost of one point; ``args`` from :func:`objective_args`."""
    H, start, goal, T, p, cos_turn, cos_climb, scratch = args
    sc, qbuf, t = scratch
    _row_terms(x, H, start, goal, T, p, cos_turn, cos_climb, sc, qbuf, t)
    return p[P_W1] * t[0] + p[P_W2] * t[1] + p[P_W3] * t[2] + p[P_W4] * t[3]


@nb.njit(cache=True)
def uav_cost_batch(X, args, out):
    """UAV cost of every row of ``X`` into ``out`` (one thread); ``args`` from :func:`objective_args`."""
    for r in range(X.shape[0]):
        out[r] = uav_cost(X[r], args)


def uav_objective(kernel_args: tuple[np.ndarray, ...], dim: int) -> CompiledObjective:
    """The compiled UAV objective for points of ``dim`` variables on ``kernel_args = (H,
    start, goal, threats, heights, params)``, with its own scratch (:func:`objective_args`)."""
    return CompiledObjective(uav_cost, uav_cost_batch, objective_args(kernel_args, dim))
