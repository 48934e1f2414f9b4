"""Inertia-weight PSO as run in the study (Kůdela's ``alg_PSO.m``; Shi & Eberhart 1998)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numba as nb
import numpy as np

from uavcore.optim.evaluator import Evaluator
from uavcore.optim.ops.population import initial_population
from uavcore.optim.ops.rng import generator_from_handle, generator_handle
from uavcore.optim.optimizer import Optimizer, check_option
from uavcore.optim.problems import BoxProblem
from uavcore.optim.registry import register


@nb.njit(cache=True)
def pso_move(rng, pos, vel, pbest, gbest, w, c1, c2, vmax, lo, hi, reset_fraction):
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


@nb.njit(cache=True)
def pso_step_h(h, pos, vel, pbest, pbestval, gbest, e, w, c1, c2, vmax, lo, hi, reset_fraction):
    """Personal/global bests from the costs ``e`` of ``pos``, then one :func:`pso_move`.

    pbest moves to the new position unless it is strictly better (``~(pbestval < e)``);
    gbest is the first best pbest (synchronous). With ``e == pbestval`` and ``pbest == pos``
    (the first call) the best update changes nothing.
    """
    NP, D = pos.shape
    for i in range(NP):
        if not (pbestval[i] < e[i]):
            pbestval[i] = e[i]
            for k in range(D):
                pbest[i, k] = pos[i, k]
    b = 0
    for i in range(1, NP):
        if pbestval[i] < pbestval[b]:
            b = i
    for k in range(D):
        gbest[k] = pbest[b, k]
    pso_move(generator_from_handle(h), pos, vel, pbest, gbest, w, c1, c2, vmax, lo, hi, reset_fraction)


@register("PSO", family="PSO", batchable=True,
          reference="Shi & Eberhart 1998; Kůdela alg_PSO.m (NP 100, w 0.9->0.4, c1 = c2 = 2)",
          summary="global-best PSO with linearly decreasing inertia")
@dataclass(frozen=True, kw_only=True)
class PSO(Optimizer):
    """Global-best particle swarm with a linearly decreasing inertia weight.

    ``MaxGen = ceil(budget / NP)``; generation ``g = 2..MaxGen`` uses ``w = w_start -
    g (w_start - w_end) / MaxGen``. Velocities start ``U(-Vmax, Vmax)`` with ``Vmax =
    vmax_fraction * range`` and are clamped to ``±Vmax``; random numbers are drawn per
    dimension. A coordinate that leaves the box is reset to ``lb + reset_fraction * range
    * U`` (below) or ``ub - reset_fraction * range * U`` (above). pbest is kept only when
    strictly better than the new position (ties move pbest); gbest is updated after the
    whole swarm has been evaluated (synchronous).

    Attributes:
        pop_size: swarm size (the study: 100).
        w_start, w_end: inertia at the start / end of the budget.
        c1, c2: cognitive and social acceleration.
        vmax_fraction: velocity limit as a fraction of the range.
        reset_fraction: depth of the random reset band inside a violated bound.
    """

    warm_start: ClassVar[str] = "population"

    pop_size: int = 100
    w_start: float = 0.9
    w_end: float = 0.4
    c1: float = 2.0
    c2: float = 2.0
    vmax_fraction: float = 0.5
    reset_fraction: float = 0.25

    def _validate(self) -> None:
        check_option(isinstance(self.pop_size, (int, np.integer)) and self.pop_size >= 1,
                     f"PSO: pop_size must be an integer >= 1, got {self.pop_size!r}")
        check_option(self.c1 >= 0 and self.c2 >= 0, f"PSO: c1 and c2 must be >= 0, got {self.c1}, {self.c2}")
        check_option(0 < self.vmax_fraction <= 1, f"PSO: vmax_fraction must be in (0, 1], got {self.vmax_fraction}")
        check_option(0 < self.reset_fraction <= 1,
                     f"PSO: reset_fraction must be in (0, 1], got {self.reset_fraction}")
        check_option(math.isfinite(self.w_start) and math.isfinite(self.w_end),
                     f"PSO: w_start and w_end must be finite, got {self.w_start}, {self.w_end}")

    def _run(self, problem: BoxProblem, ev: Evaluator, rng: np.random.Generator) -> int:
        lo, hi = np.array(problem.lower, dtype=np.float64), np.array(problem.upper, dtype=np.float64)
        NP, D = int(self.pop_size), problem.dim
        vmax = self.vmax_fraction * (hi - lo)
        max_gen = math.ceil(ev.budget / NP)
        pos = initial_population(ev, rng, NP, lo, hi)
        e = ev(pos)
        vel = -vmax + 2.0 * vmax * rng.random((NP, D))
        pbest, pbestval = pos.copy(), e.copy()
        gbest = np.empty(D)
        h = generator_handle(rng)
        c1, c2, reset = float(self.c1), float(self.c2), float(self.reset_fraction)
        g = 1
        while not ev.done:
            g += 1
            # bests from the last evaluation (a no-op the first time), then the move: one compiled call
            w = self.w_start - g * (self.w_start - self.w_end) / max_gen
            pso_step_h(h, pos, vel, pbest, pbestval, gbest, e, float(w), c1, c2, vmax, lo, hi, reset)
            e = ev(pos)
        return g
