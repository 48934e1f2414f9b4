"""One asynchronous SPSO iteration (Phung & Ha 2021, ``SPSO_MAIN.m``), used by :mod:`.spso`.

Plain Python calling the module-level ``_objective(x, args)``: compiled and cached by
Numba on the UAV cost kernel (:func:`spso_async_iteration_jit`), or the same code object
run as Python with ``_objective`` rebound (:func:`spso_async_iteration`).
"""

from __future__ import annotations

import types

import numba as nb

from uavcore.optim._scalar import uav_cost as _objective

__all__ = ["spso_async_iteration", "spso_async_iteration_jit"]


def _spso_async_iteration(args, swarm, w, c1, c2, vmax, lo, hi, R1, R2, cap, Xrec, frec, record):
    """Move, evaluate and update the particles one after the other (in place).

    Particle ``i``: ``v = w v + c1 R1 (pbest - x) + c2 R2 (gbest - x)``, clamped to
    ``±vmax``; ``x += v``; the velocity of every coordinate now outside the box is negated
    (mirroring) and ``x`` is clipped. After its evaluation, pbest and (immediately) gbest
    are updated on strict improvement, so later particles of the same iteration already
    see the new gbest. ``swarm = (pos, vel, pbest, pbestval, gbest, gbestval)``
    (a plain tuple; ``gbestval`` a 1-element array). Stops
    after ``cap`` evaluations.

    Returns:
        The number of evaluations made.
    """
    pos, vel, pbest, pbestval, gbest, gbestval = swarm
    NP, D = pos.shape
    cnt = 0
    for i in range(NP):
        if cnt >= cap:
            break
        for k in range(D):
            vk = w * vel[i, k] + c1 * R1[i, k] * (pbest[i, k] - pos[i, k]) + c2 * R2[i, k] * (gbest[k] - pos[i, k])
            vk = min(max(vk, -vmax[k]), vmax[k])
            xk = pos[i, k] + vk
            if xk < lo[k] or xk > hi[k]:
                vk = -vk
            vel[i, k] = vk
            pos[i, k] = min(max(xk, lo[k]), hi[k])
        fi = _objective(pos[i], args)
        if record:
            Xrec[cnt] = pos[i]
            frec[cnt] = fi
        cnt += 1
        if fi < pbestval[i]:
            pbest[i] = pos[i]
            pbestval[i] = fi
            if fi < gbestval[0]:
                gbest[:] = pos[i]
                gbestval[0] = fi
    return cnt


spso_async_iteration_jit = nb.njit(cache=True)(_spso_async_iteration)
"""Compiled on the UAV cost kernel: ``spso_async_iteration_jit(Problem.kernel_args, pos, ...)``."""


def spso_async_iteration(fun, args, swarm, w, c1, c2, vmax, lo, hi, R1, R2, cap, Xrec, frec, record):
    """The same iteration run as Python with the objective ``fun(x, args)``."""
    g = dict(_spso_async_iteration.__globals__)
    g["_objective"] = fun
    run = types.FunctionType(_spso_async_iteration.__code__, g, "spso_async_iteration_py")
    return run(args, swarm, w, c1, c2, vmax, lo, hi, R1, R2, cap, Xrec, frec, record)
