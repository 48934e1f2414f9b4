"""One asynchronous SPSO iteration (Phung & Ha 2021, ``SPSO_MAIN.m``), used by :mod:`.spso`.

Plain Python calling the module-level ``_objective(x, args)`` (unbound here; see
:mod:`uavcore.optim._scalar`): compiled and cached by Numba on a problem's
:class:`~uavcore.optim.problems.CompiledObjective` (:func:`spso_async_iteration_compiled`),
or the same code object run as Python with ``_objective`` rebound
(:func:`spso_async_iteration`).
"""

from __future__ import annotations

from typing import Any

from uavcore.optim._scalar import rebind, specialise
from uavcore.optim._scalar import unbound_objective as _objective
from uavcore.optim.problems import CompiledObjective

__all__ = ["spso_async_iteration", "spso_async_iteration_compiled"]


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


def spso_async_iteration_compiled(objective: CompiledObjective) -> Any:
    """The iteration compiled on ``objective``: call it as ``(objective.args, swarm, w, ...)``
    with the arguments of ``_spso_async_iteration``."""
    return specialise(_spso_async_iteration, objective)


def spso_async_iteration(fun, args, swarm, w, c1, c2, vmax, lo, hi, R1, R2, cap, Xrec, frec, record):
    """The same iteration run as Python with the objective ``fun(x, args)``."""
    run = rebind(_spso_async_iteration, {"_objective": fun}, "spso_async_iteration_py")
    return run(args, swarm, w, c1, c2, vmax, lo, hi, R1, R2, cap, Xrec, frec, record)
