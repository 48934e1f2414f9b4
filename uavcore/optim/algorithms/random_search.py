"""Uniform random search: the baseline every optimizer must beat."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uavcore.optim.evaluator import Evaluator
from uavcore.optim.optimizer import Optimizer, check_option
from uavcore.optim.problems import BoxProblem
from uavcore.optim.registry import register


@register("RS", family="baseline", batchable=True, reference="uniform sampling of the box",
          summary="uniform random search (baseline)", in_study=False)
@dataclass(frozen=True, kw_only=True)
class RandomSearch(Optimizer):
    """Uniform random search over the box, in batches of ``batch_size``."""

    batch_size: int = 1000

    def _validate(self) -> None:
        check_option(self.batch_size >= 1, f"batch_size must be >= 1, got {self.batch_size}")

    def _run(self, problem: BoxProblem, ev: Evaluator, rng: np.random.Generator) -> int:
        it = 0
        while not ev.done:
            n = min(self.batch_size, ev.remaining)
            ev(rng.uniform(problem.lower, problem.upper, (n, problem.dim)))
            it += 1
        return it
