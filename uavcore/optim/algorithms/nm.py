"""Nelder–Mead with random restarts, as run in the study (Kůdela's ``alg_NM.m`` + MATLAB ``fminsearch``)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from uavcore.optim._scalar import scalar_objective
from uavcore.optim.algorithms._nm_core import fminsearch, fminsearch_compiled
from uavcore.optim.evaluator import BudgetExhausted, Evaluator
from uavcore.optim.jit import JIT
from uavcore.optim.optimizer import Optimizer, check_option
from uavcore.optim.problems import BoxProblem
from uavcore.optim.registry import register


@register("NM", family="simplex", batchable=False,
          reference="Lagarias et al. 1998 (MATLAB fminsearch); Kůdela alg_NM.m (restarts, TolX = TolFun = 1e-8)",
          summary="Nelder-Mead simplex (fminsearch) with uniform random restarts")
@dataclass(frozen=True, kw_only=True)
class NelderMead(Optimizer):
    """Nelder–Mead (``fminsearch`` clone) restarted from uniform random points until the budget is spent.

    Each restart draws ``x0 ~ U(lb, ub)`` and runs fminsearch with ``TolX = TolFun = tol``
    and ``MaxFunEvals = MaxIter = maxfev_per_dim * D``. The simplex itself is unbounded;
    the objective clamps ``x`` into the box (as in Kůdela's experiments), so every
    evaluated (and reported) point lies inside the box. Deviation from ``alg_NM.m``: the
    last restart is capped at the remaining budget (the reference overshoots by up to
    1000·D evaluations).

    On a problem with a compiled objective (``compiled_objective()``, e.g. a
    :class:`uavcore.Problem`: the cost kernel) the simplex runs compiled with Numba on it;
    the wall-time limit and ``should_stop`` are then checked between restarts (a target is
    checked at every evaluation). Other problems run the same code in Python through the
    evaluator.

    With a warm start ``x0`` (``minimize(..., x0=...)``) the first restarts start from its
    rows, the later ones from uniform points.

    Attributes:
        tol: TolX and TolFun.
        maxfev_per_dim: per-restart ``MaxFunEvals = MaxIter = maxfev_per_dim * D``.
        use_numba: allow the compiled path on problems with a compiled objective.
    """

    warm_start: ClassVar[str] = "restart"

    tol: float = 1e-8
    maxfev_per_dim: int = 1000
    use_numba: bool = True

    def _validate(self) -> None:
        check_option(self.tol >= 0 and math.isfinite(self.tol),
                     f"NM: tol must be a finite number >= 0, got {self.tol!r}")
        check_option(isinstance(self.maxfev_per_dim, (int, np.integer)) and self.maxfev_per_dim >= 1,
                     f"NM: maxfev_per_dim must be an integer >= 1, got {self.maxfev_per_dim!r}")

    def _run(self, problem: BoxProblem, ev: Evaluator, rng: np.random.Generator) -> int:
        lo = np.ascontiguousarray(problem.lower, dtype=np.float64)
        hi = np.ascontiguousarray(problem.upper, dtype=np.float64)
        D = problem.dim
        maxfev = int(self.maxfev_per_dim) * D
        obj = scalar_objective(problem, ev, self.use_numba)
        target = -math.inf if ev.target is None else float(ev.target)
        restarts = 0
        if obj.compiled is not None:
            run = fminsearch_compiled(obj.compiled)
            size = min(ev.remaining, maxfev + D + 2)
            Xrec, frec = np.empty((size, D)), np.empty(size)
        else:
            Xrec, frec = np.empty((0, D)), np.empty(0)
        starts = ev.x0 if ev.x0 is not None else np.empty((0, D))
        while not ev.done:
            x0 = starts[restarts].copy() if restarts < starts.shape[0] else lo + (hi - lo) * rng.random(D)
            cap = ev.remaining
            restarts += 1
            if obj.compiled is not None:
                t, j = time.perf_counter(), JIT.seconds
                cnt, _, _, _ = run(obj.args, x0, lo, hi, self.tol, self.tol, maxfev, maxfev,
                                   min(cap, Xrec.shape[0]), target, Xrec, frec, True)
                ev.add_kernel_time(t, j)
                ev.tell_external(Xrec[:cnt], frec[:cnt])
            else:
                try:
                    fminsearch(obj.fun, obj.args, x0, lo, hi, self.tol, self.tol, maxfev, maxfev, cap, target,
                               Xrec, frec, False)
                except BudgetExhausted:
                    break
        return restarts
