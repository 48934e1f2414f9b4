"""Numba kernels of the population-based optimizers' per-generation steps.

The orchestration (selection, memories, archives, LPSR, evaluation through the
:class:`~uavcore.optim.base.Evaluator`) stays in Python; these kernels fuse the parts that
touch every coordinate of every individual (index draws, mutation, midpoint repair,
crossover, PSO moves), so that the Python overhead per generation does not depend on the
population size. Random numbers come from the run's :class:`numpy.random.Generator`
(Numba draws from the same bit generator and advances its state).

Conventions (as in :mod:`uavcore.optim.common` and the reference codes): index draws are
uniform and redrawn until distinct (``Gen_R`` / ``gnR1R2``); midpoint repair
``(parent + bound) / 2``; binomial crossover takes the mutant where ``U < CR`` or at the
forced ``jrand``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

__all__ = ["de_rand1_bin", "current_to_pbest_bin", "shade_parameters", "pso_move", "repair_crossover"]


@nb.njit(cache=True, inline="always")
def _repair(v, parent, lo, hi):  # noqa: ANN001, ANN202
    if v < lo:
        return 0.5 * (parent + lo)
    if v > hi:
        return 0.5 * (parent + hi)
    return v


@nb.njit(cache=True, inline="always")
def _index(u, n):  # noqa: ANN001, ANN202
    """``floor(u * n)`` as MATLAB's ``floor(rand * n) + 1`` (0-based), guarded against u = 1."""
    return min(int(math.floor(u * n)), n - 1)


@nb.njit(cache=True)
def de_rand1_bin(rng, X, F, CR, lo, hi):  # noqa: ANN001, ANN201
    """DE/rand/1/bin trial vectors: ``r1, r2, r3`` distinct and ``!= i``; ``v = x_r1 + F (x_r2 -
    x_r3)``; midpoint repair against ``x_i``; binomial crossover with ``CR`` -> ``U[NP, D]``.

    The uniforms are drawn in bulk (one ``(NP, D)`` block for the crossover, one ``(NP, 4)``
    block for the indices and ``jrand``); a colliding index is redrawn until distinct.
    """
    NP, D = X.shape
    U = np.empty_like(X)
    Uc = rng.random((NP, D))
    Ui = rng.random((NP, 4))
    for i in range(NP):
        r1 = _index(Ui[i, 0], NP)
        while r1 == i:
            r1 = _index(rng.random(), NP)
        r2 = _index(Ui[i, 1], NP)
        while r2 == i or r2 == r1:
            r2 = _index(rng.random(), NP)
        r3 = _index(Ui[i, 2], NP)
        while r3 == i or r3 == r1 or r3 == r2:
            r3 = _index(rng.random(), NP)
        jr = _index(Ui[i, 3], D)
        for k in range(D):
            if k == jr or Uc[i, k] < CR:
                v = X[r1, k] + F * (X[r2, k] - X[r3, k])
                U[i, k] = _repair(v, X[i, k], lo[k], hi[k])
            else:
                U[i, k] = X[i, k]
    return U


@nb.njit(cache=True)
def current_to_pbest_bin(rng, X, popAll, order, pnp, F, CR, lo, hi, V, given):  # noqa: ANN001, ANN201, PLR0913
    """current-to-pbest/1 with archive, midpoint repair and binomial crossover -> ``U[NP, D]``.

    Row ``i`` with ``given[i]`` uses the supplied mutant ``V[i]`` instead (e.g. a CMA-ES
    sample in LSHADE-SPACMA); it is repaired and crossed over the same way. Otherwise
    ``v = x_i + F_i (x_pbest - x_i + x_r1 - a_r2)`` with ``r1 != i`` from P, ``r2 != i, r1``
    from P ∪ A (``popAll``), and pbest uniform among the ``pnp`` best (``order``).
    Uniforms are drawn in bulk as in :func:`de_rand1_bin`.
    """
    NP, D = X.shape
    NA = popAll.shape[0]
    U = np.empty_like(X)
    v = np.empty(D)
    Uc = rng.random((NP, D))
    Ui = rng.random((NP, 4))
    for i in range(NP):
        if given[i]:
            for k in range(D):
                v[k] = V[i, k]
        else:
            r1 = _index(Ui[i, 0], NP)
            while r1 == i:
                r1 = _index(rng.random(), NP)
            r2 = _index(Ui[i, 1], NA)
            while r2 == i or r2 == r1:
                r2 = _index(rng.random(), NA)
            pb = order[_index(Ui[i, 2], pnp)]
            Fi = F[i]
            for k in range(D):
                v[k] = X[i, k] + Fi * (X[pb, k] - X[i, k] + X[r1, k] - popAll[r2, k])
        jr = _index(Ui[i, 3], D)
        cr = CR[i]
        for k in range(D):
            if k == jr or Uc[i, k] < cr:
                U[i, k] = _repair(v[k], X[i, k], lo[k], hi[k])
            else:
                U[i, k] = X[i, k]
    return U


@nb.njit(cache=True)
def repair_crossover(rng, X, V, CR, lo, hi):  # noqa: ANN001, ANN201
    """Midpoint repair of mutants ``V`` against ``X`` and binomial crossover with per-row ``CR``."""
    NP, D = X.shape
    U = np.empty_like(X)
    Uc = rng.random((NP, D))
    Uj = rng.random(NP)
    for i in range(NP):
        jr = _index(Uj[i], D)
        for k in range(D):
            if k == jr or Uc[i, k] < CR[i]:
                U[i, k] = _repair(V[i, k], X[i, k], lo[k], hi[k])
            else:
                U[i, k] = X[i, k]
    return U


@nb.njit(cache=True)
def shade_parameters(rng, M_F, M_CR, NP, f_uniform_lo, f_uniform_hi):  # noqa: ANN001, ANN201
    """SHADE parameters for ``NP`` individuals from the memories.

    Per individual: a uniform slot ``s``; ``CR ~ N(M_CR[s], 0.1)`` clipped to [0, 1] (0 when
    ``M_CR[s] == -1``); ``F ~ Cauchy(M_F[s], 0.1)`` resampled while ``<= 0`` and truncated at
    1 - or, when ``f_uniform_hi > f_uniform_lo``, ``F ~ U(f_uniform_lo, f_uniform_hi)``
    (ELSHADE-SPACMA's first half). Returns ``(slots, F, CR)``.
    """
    H = M_F.shape[0]
    slots = np.empty(NP, dtype=np.int64)
    F = np.empty(NP)
    CR = np.empty(NP)
    Us = rng.random(NP)
    Zc = rng.standard_normal(NP)
    Uf = rng.random(NP)
    for i in range(NP):
        s = _index(Us[i], H)
        slots[i] = s
        mcr = M_CR[s]
        if mcr == -1.0:
            CR[i] = 0.0
        else:
            CR[i] = min(max(mcr + 0.1 * Zc[i], 0.0), 1.0)
        if f_uniform_hi > f_uniform_lo:
            F[i] = f_uniform_lo + (f_uniform_hi - f_uniform_lo) * Uf[i]
        else:
            fi = M_F[s] + 0.1 * math.tan(math.pi * (Uf[i] - 0.5))
            while fi <= 0.0:
                fi = M_F[s] + 0.1 * math.tan(math.pi * (rng.random() - 0.5))
            F[i] = min(fi, 1.0)
    return slots, F, CR


@nb.njit(cache=True)
def pso_move(rng, pos, vel, pbest, gbest, w, c1, c2, vmax, lo, hi, reset_fraction):  # noqa: ANN001, ANN201, PLR0913
    """One synchronous inertia-PSO move in place (Kůdela ``alg_PSO.m``): ``v = w v + c1 U
    (pbest - x) + c2 U' (gbest - x)`` clamped to ``±vmax``; ``x += v``; a coordinate below
    ``lo`` is reset to ``lo + reset_fraction * range * U``, above ``hi`` to ``hi -
    reset_fraction * range * U``."""
    NP, D = pos.shape
    R1 = rng.random((NP, D))
    R2 = rng.random((NP, D))
    for i in range(NP):
        for k in range(D):
            vk = (w * vel[i, k] + c1 * R1[i, k] * (pbest[i, k] - pos[i, k])
                  + c2 * R2[i, k] * (gbest[k] - pos[i, k]))
            vk = min(max(vk, -vmax[k]), vmax[k])
            vel[i, k] = vk
            x = pos[i, k] + vk
            if x < lo[k]:
                x = lo[k] + reset_fraction * (hi[k] - lo[k]) * rng.random()
            elif x > hi[k]:
                x = hi[k] - reset_fraction * (hi[k] - lo[k]) * rng.random()
            pos[i, k] = x
