"""One asynchronous SPSO iteration (Phung & Ha 2021, ``SPSO_MAIN.m``), used by :mod:`.spso`.

Plain Python so that it runs compiled with Numba on the UAV cost kernel or as ordinary
Python on generic problems (see :mod:`uavcore.optim._scalar`).
"""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["spso_async_iteration", "spso_async_iteration_jit"]


def spso_async_iteration(fun, args, pos, vel, pbest, pbestval, gbest, gbestval, w, c1, c2, vmax, lo, hi,  # noqa: ANN001, ANN201, PLR0913
                         R1, R2, cap, Xrec, frec, record):
    """Move, evaluate and update the particles one after the other (in place).

    Particle ``i``: ``v = w v + c1 R1 (pbest - x) + c2 R2 (gbest - x)``, clamped to
    ``±vmax``; ``x += v``; the velocity of every coordinate now outside the box is negated
    (mirroring) and ``x`` is clipped. After its evaluation, pbest and (immediately) gbest
    are updated on strict improvement, so later particles of the same iteration already
    see the new gbest. ``gbestval`` is a 1-element array. Stops after ``cap`` evaluations.

    Returns:
        The number of evaluations made.
    """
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
        fi = fun(pos[i], args)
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


spso_async_iteration_jit = nb.njit(cache=True)(spso_async_iteration)
"""``spso_async_iteration`` compiled (its ``fun`` must be a Numba kernel)."""
