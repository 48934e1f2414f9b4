"""L-SHADE (Tanabe & Fukunaga 2014) as run in the study (the MATLAB code in Kůdela's ``alg_LSHADE.m``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from uavcore.optim._pop_kernels import generator_handle, lshade_generation_h, lshade_trials_h
from uavcore.optim.common import initial_population, lpsr_linear
from uavcore.optim.evaluator import Evaluator
from uavcore.optim.optimizer import Optimizer, check_option
from uavcore.optim.problems import BoxProblem
from uavcore.optim.registry import register

_PRESETS = {
    # (memory_size, archive_rate, ties_replace)
    "matlab": (5, 1.4, False),
    "paper": (6, 2.6, True),
}


@register("LSHADE", family="DE", batchable=True,
          reference="Tanabe & Fukunaga 2014 (CEC2014); MATLAB L-SHADE in Kůdela alg_LSHADE.m (H 5, arc 1.4)",
          summary="success-history adaptive DE with linear population-size reduction")
@dataclass(frozen=True, kw_only=True)
class LSHADE(Optimizer):
    """L-SHADE: current-to-pbest/1 with archive, success-history memories and linear LPSR.

    ``NP0 = pop_factor * D`` shrinks linearly to ``min_pop_size`` (the worst are removed and
    the archive capacity becomes ``round(archive_rate * NP)``). ``CR ~ N(M_CR, 0.1)``
    (terminal ``M_CR = -1`` gives 0), ``F ~ Cauchy(M_F, 0.1)`` resampled while ``<= 0`` and
    truncated at 1; midpoint repair; binomial crossover; weighted-Lehmer memory updates
    for F and CR.

    ``preset="matlab"`` (default) is the MATLAB code the study ran: ``H = 5``, archive rate
    1.4, ties keep the parent. ``preset="paper"`` is the paper / C++ reference: ``H = 6``,
    archive rate 2.6, a tie replaces the parent (without counting as a success). The
    individual fields override the preset when given.

    Attributes:
        preset: ``"matlab"`` or ``"paper"``.
        pop_factor: ``NP0 = pop_factor * D`` (18).
        min_pop_size: final population size (4).
        p_best_rate: p of current-to-pbest (0.11; at least 2 candidates).
        memory_size: H (``None``: from the preset).
        archive_rate: archive capacity / NP (``None``: from the preset).
        ties_replace: a child equal to its parent replaces it (``None``: from the preset).
    """

    warm_start: ClassVar[str] = "population"

    preset: str = "matlab"
    pop_factor: int = 18
    min_pop_size: int = 4
    p_best_rate: float = 0.11
    memory_size: int | None = None
    archive_rate: float | None = None
    ties_replace: bool | None = None

    def _validate(self) -> None:
        check_option(self.preset in _PRESETS,
                     f"LSHADE: preset must be one of {', '.join(sorted(_PRESETS))}, got {self.preset!r}")
        check_option(self.pop_factor >= 1, f"LSHADE: pop_factor must be >= 1, got {self.pop_factor}")
        check_option(self.min_pop_size >= 4, f"LSHADE: min_pop_size must be >= 4, got {self.min_pop_size}")
        check_option(0.0 <= self.p_best_rate <= 1.0, f"LSHADE: p_best_rate must be in [0, 1], got {self.p_best_rate}")
        check_option(self.memory_size is None or self.memory_size >= 1,
                     f"LSHADE: memory_size must be >= 1, got {self.memory_size}")
        check_option(self.archive_rate is None or self.archive_rate >= 0,
                     f"LSHADE: archive_rate must be >= 0, got {self.archive_rate}")

    def _settings(self) -> tuple[int, float, bool]:
        H, arc, ties = _PRESETS[self.preset]
        return (H if self.memory_size is None else int(self.memory_size),
                arc if self.archive_rate is None else float(self.archive_rate),
                ties if self.ties_replace is None else bool(self.ties_replace))

    def _run(self, problem: BoxProblem, ev: Evaluator, rng: np.random.Generator) -> int:
        # The per-generation work (parameter sampling, index draws, mutation, repair,
        # crossover, selection, archive, memory update, LPSR) is one compiled call per
        # generation (uavcore.optim._pop_kernels.lshade_generation_h); Python only
        # evaluates and computes the schedule (with Python's rounding, as before).
        lo, hi, D = np.array(problem.lower, dtype=np.float64), np.array(problem.upper, dtype=np.float64), problem.dim
        H, arc_rate, ties_replace = self._settings()
        NP = max_np = max(int(self.pop_factor) * D, int(self.min_pop_size))
        min_np = int(self.min_pop_size)
        max_nfes = ev.budget
        p_rate = float(self.p_best_rate)
        X = initial_population(ev, rng, NP, lo, hi)
        f = ev(X)
        M_F, M_CR = np.full(H, 0.5), np.full(H, 0.5)
        cap = round(arc_rate * NP)
        A = np.empty((cap + NP, D))  # archive rows, with room for one generation's additions
        hA = np.empty(cap + NP, dtype=np.uint64)
        st = np.array([NP, 0, 0, cap], dtype=np.int64)  # NP, archive size, memory slot, capacity
        U, F, CR = np.empty((NP, D)), np.empty(NP), np.empty(NP)
        h = generator_handle(rng)
        nit = 1
        if ev.done:
            return nit
        lshade_trials_h(h, X, f, st, A, M_F, M_CR, min(max(round(p_rate * NP), 2), NP), lo, hi, U, F, CR)
        while True:
            fu = ev(U[:NP])
            nit += 1
            # linear population-size reduction (applied inside the kernel)
            plan = lpsr_linear(ev.nfev, max_nfes, max_np, min_np)
            new_np = max(plan, min_np) if NP > plan else NP
            done = ev.done
            lshade_generation_h(h, X, f, U, fu, F, CR, st, A, hA, M_F, M_CR, lo, hi, ties_replace, new_np,
                                round(arc_rate * new_np), min(max(round(p_rate * new_np), 2), new_np), not done)
            if done:
                return nit
            NP = new_np
