"""DE/rand/1/bin as run in the study (Kůdela's ``alg_DE.m``; Storn & Price 1997)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from uavcore.optim.evaluator import Evaluator
from uavcore.optim.ops.mutation import de_rand1_bin
from uavcore.optim.ops.population import initial_population
from uavcore.optim.optimizer import Optimizer, check_option
from uavcore.optim.problems import BoxProblem
from uavcore.optim.registry import register


@register("DE", family="DE", batchable=True,
          reference="Storn & Price 1997; Kůdela alg_DE.m (NP 100, F 0.5, CR 0.9)",
          summary="differential evolution DE/rand/1/bin")
@dataclass(frozen=True, kw_only=True)
class DE(Optimizer):
    """Classic differential evolution, DE/rand/1/bin, generational.

    Per generation: ``r1, r2, r3`` distinct and ``!= i`` (Hadi's ``Gen_R``), mutant
    ``x_r1 + F (x_r2 - x_r3)``, midpoint repair against the parent, binomial crossover with
    a forced ``jrand``, and synchronous replacement when the child is strictly better (ties
    keep the parent), exactly as in the reference wrapper.

    Attributes:
        pop_size: population size NP (the study: ``opts.population = 100``).
        F: scale factor.
        CR: crossover rate.
    """

    warm_start: ClassVar[str] = "population"

    pop_size: int = 100
    F: float = 0.5
    CR: float = 0.9

    def _validate(self) -> None:
        check_option(isinstance(self.pop_size, (int, np.integer)) and self.pop_size >= 4,
                     f"DE: pop_size must be an integer >= 4 (r1, r2, r3 distinct from i), got {self.pop_size!r}")
        check_option(0.0 < self.F <= 2.0, f"DE: F must be in (0, 2], got {self.F!r}")
        check_option(0.0 <= self.CR <= 1.0, f"DE: CR must be in [0, 1], got {self.CR!r}")

    def _run(self, problem: BoxProblem, ev: Evaluator, rng: np.random.Generator) -> int:
        lo, hi = np.array(problem.lower, dtype=np.float64), np.array(problem.upper, dtype=np.float64)
        NP = int(self.pop_size)
        X = initial_population(ev, rng, NP, lo, hi)
        f = ev(X)
        nit = 1
        while not ev.done:
            U = de_rand1_bin(rng, X, float(self.F), float(self.CR), lo, hi)  # mutation, repair, crossover
            fu = ev(U)
            better = fu < f
            X[better] = U[better]
            f[better] = fu[better]
            nit += 1
        return nit
