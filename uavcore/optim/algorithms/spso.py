"""Spherical-vector PSO of Phung & Ha (2021), the planner of the cost model (``duongpm/SPSO``)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from uavcore.optim._scalar import scalar_objective
from uavcore.optim.algorithms._spso_core import spso_async_iteration, spso_async_iteration_compiled
from uavcore.optim.evaluator import BudgetExhausted, Evaluator
from uavcore.optim.jit import JIT
from uavcore.optim.ops.population import initial_population, uniform_population
from uavcore.optim.optimizer import Optimizer, check_option
from uavcore.optim.problems import BoxProblem
from uavcore.optim.registry import register

_MODES = ("async", "sync")


@register("SPSO", family="PSO", batchable=False,
          reference="Phung & Ha 2021 (Appl. Soft Comput.), duongpm/SPSO SPSO_MAIN.m (w 1, damp 0.98, c 1.5)",
          summary="spherical-vector PSO (velocity mirroring, damped inertia)")
@dataclass(frozen=True, kw_only=True)
class SPSO(Optimizer):
    """SPSO: PSO on the spherical encoding with damped inertia and velocity mirroring.

    ``w`` starts at ``w`` and is multiplied by ``w_damp`` after every iteration; ``c1 =
    c2 = 1.5``; velocities start at 0 and are clamped to ``±vmax_fraction * range`` per
    variable; a coordinate that leaves the box has its velocity negated and is clipped.
    pbest / gbest change on strict improvement only. The initial swarm is redrawn while no
    particle has a finite cost (as in ``SPSO_MAIN.m``).

    Population and iterations for a budget: ``pop_size`` particles (default 100, the
    study's ``opts.population``; the SPSO demo uses 500 particles × 200 iterations), and
    as many iterations as the budget allows: ``ceil((budget - pop_size) / pop_size)``
    after the initial swarm (the last one partial). Note that ``w = 0.98^it`` is ~0.02
    after 200 iterations.

    Modes:
        ``"async"`` (default, exact): particles move in turn and gbest is updated as soon as
        a particle improves it, so later particles of the same iteration follow the new
        gbest - this is ``SPSO_MAIN.m``. Not batchable; on problems with a compiled
        objective (a :class:`uavcore.Problem`: the cost kernel) it runs compiled on it
        (time limit / cancellation checked between iterations).
        ``"sync"``: the whole swarm moves with the gbest of the previous iteration and is
        evaluated as one batch (a documented deviation, for large populations / GPUs).

    Attributes:
        pop_size: number of particles.
        w, w_damp: initial inertia and its per-iteration damping factor.
        c1, c2: personal and global learning coefficients.
        vmax_fraction: velocity limit as a fraction of each variable's range.
        mode: ``"async"`` or ``"sync"``.
        use_numba: allow the compiled path for ``"async"`` on problems with a compiled objective.
    """

    warm_start: ClassVar[str] = "population"

    pop_size: int = 100
    w: float = 1.0
    w_damp: float = 0.98
    c1: float = 1.5
    c2: float = 1.5
    vmax_fraction: float = 0.5
    mode: str = "async"
    use_numba: bool = True

    def _validate(self) -> None:
        check_option(self.mode in _MODES, f"SPSO: mode must be one of {', '.join(_MODES)}, got {self.mode!r}")
        check_option(isinstance(self.pop_size, (int, np.integer)) and self.pop_size >= 1,
                     f"SPSO: pop_size must be an integer >= 1, got {self.pop_size!r}")
        check_option(0 < self.w_damp <= 1, f"SPSO: w_damp must be in (0, 1], got {self.w_damp!r}")
        check_option(math.isfinite(self.w) and self.w >= 0, f"SPSO: w must be finite and >= 0, got {self.w!r}")
        check_option(self.c1 >= 0 and self.c2 >= 0, f"SPSO: c1 and c2 must be >= 0, got {self.c1}, {self.c2}")
        check_option(0 < self.vmax_fraction <= 1, f"SPSO: vmax_fraction must be in (0, 1], got {self.vmax_fraction}")

    def _run(self, problem: BoxProblem, ev: Evaluator, rng: np.random.Generator) -> int:
        lo = np.ascontiguousarray(problem.lower, dtype=np.float64)
        hi = np.ascontiguousarray(problem.upper, dtype=np.float64)
        NP, D = int(self.pop_size), problem.dim
        vmax = self.vmax_fraction * (hi - lo)
        # initialisation: redraw until some particle has a finite cost
        pos = initial_population(ev, rng, NP, lo, hi)
        cost = ev(pos)
        while not np.isfinite(cost).any() and not ev.done:
            pos = uniform_population(rng, NP, lo, hi)
            cost = ev(pos)
        vel = np.zeros((NP, D))
        pbest, pbestval = pos.copy(), cost.copy()
        ib = int(np.argmin(pbestval))
        gbest, gbestval = pbest[ib].copy(), np.array([pbestval[ib]])
        w = float(self.w)
        it = 0
        obj = scalar_objective(problem, ev, self.use_numba) if self.mode == "async" else None
        compiled = obj.compiled if obj is not None else None
        step = spso_async_iteration_compiled(compiled) if compiled is not None else None
        Xrec, frec = np.empty((NP if compiled is not None else 0, D)), np.empty(NP)
        while not ev.done:
            R1 = rng.random((NP, D))
            R2 = rng.random((NP, D))
            it += 1
            if obj is None:  # synchronous, batched
                vel = np.clip(w * vel + self.c1 * R1 * (pbest - pos) + self.c2 * R2 * (gbest - pos), -vmax, vmax)
                pos = pos + vel
                out = (pos < lo) | (pos > hi)
                vel = np.where(out, -vel, vel)
                pos = np.clip(pos, lo, hi)
                cost = ev(pos)
                imp = cost < pbestval
                pbest[imp] = pos[imp]
                pbestval[imp] = cost[imp]
                ib = int(np.argmin(pbestval))
                if pbestval[ib] < gbestval[0]:
                    gbest, gbestval[0] = pbest[ib].copy(), pbestval[ib]
            elif step is not None:
                t, j = time.perf_counter(), JIT.seconds
                cnt = step(obj.args, (pos, vel, pbest, pbestval, gbest, gbestval), w,
                           self.c1, self.c2, vmax, lo, hi, R1, R2, ev.remaining, Xrec, frec, True)
                ev.add_kernel_time(t, j)
                ev.tell_external(Xrec[:cnt], frec[:cnt])
            else:
                try:
                    spso_async_iteration(obj.fun, obj.args, (pos, vel, pbest, pbestval, gbest, gbestval), w,
                                         self.c1, self.c2, vmax, lo, hi, R1, R2, ev.remaining, Xrec, frec, False)
                except BudgetExhausted:
                    break
            w *= self.w_damp
        return it
