"""AGSK: adaptive gaining-sharing knowledge (Mohamed, Hadi & Mohamed, CEC2020).

Follows Kůdela's ``alg_AGSK.m`` for behaviour:

* ``NP = 100`` fixed (``pop_rule="kudela"``, as the study ran it); ``pop_rule="original"``
  selects the competition rule ``NP = 40·D`` if ``D > 5`` else 100; AGSK's nonlinear
  population-size reduction to ``min_pop_size = 12`` (the worst are removed);
* knowledge rate ``K`` per individual, drawn once: w.p. 0.5 ``U(0,1)``, else ``U{1..20}``;
  junior dimensions ``ceil(D·(1 - nfes/MaxFES)^K)``;
* (KF, KR) pairs ``[0.1 1 0.5 1]`` / ``[0.2 0.1 0.9 0.9]`` chosen per individual with
  probabilities ``KW = [0.85 .05 .05 .05]``, adapted after 10 % of the budget from each
  pair's share of the improvement;
* junior and senior (5/90/5) trial vectors, midpoint repair on both, the coordinate mask
  junior/senior/parent, strict-improvement selection (ties keep the parent).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from uavcore.optim.evaluator import Evaluator
from uavcore.optim.ops.gsk import KF_POOL, KR_POOL, KW_INIT, gsk_select, gsk_trials_h
from uavcore.optim.ops.population import initial_population
from uavcore.optim.ops.rng import generator_handle
from uavcore.optim.ops.schedules import lpsr_agsk
from uavcore.optim.optimizer import Optimizer, check_option
from uavcore.optim.problems import BoxProblem
from uavcore.optim.registry import register

__all__ = ["AGSK"]


@register("AGSK", family="GSK", batchable=True,
          reference="Mohamed, Hadi & Mohamed, CEC2020; Kůdela alg_AGSK.m (NP 100)",
          summary="adaptive gaining-sharing knowledge with nonlinear population reduction")
@dataclass(frozen=True, kw_only=True)
class AGSK(Optimizer):
    """AGSK: junior/senior knowledge sharing with adaptive (KF, KR) pairs.

    Attributes:
        pop_rule: ``"kudela"`` (NP = ``pop_size``, default 100) or ``"original"``
            (``40·D`` if ``D > 5`` else 100).
        pop_size: initial NP under ``pop_rule="kudela"``.
        min_pop_size: final NP (12).
        adapt_start: fraction of the budget after which KW adapts (0.1).
    """

    warm_start: ClassVar[str] = "population"

    pop_rule: str = "kudela"
    pop_size: int = 100
    min_pop_size: int = 12
    adapt_start: float = 0.1

    def _validate(self) -> None:
        check_option(self.pop_rule in ("kudela", "original"),
                     f"AGSK: pop_rule must be 'kudela' or 'original', got {self.pop_rule!r}")
        check_option(self.min_pop_size >= 4, f"AGSK: min_pop_size must be >= 4, got {self.min_pop_size}")
        check_option(self.pop_size >= self.min_pop_size,
                     f"AGSK: pop_size must be >= min_pop_size ({self.min_pop_size}), got {self.pop_size}")
        check_option(0.0 <= self.adapt_start <= 1.0, f"AGSK: adapt_start must be in [0, 1], got {self.adapt_start}")

    def initial_pop_size(self, dim: int) -> int:
        """NP for dimension ``dim`` under :attr:`pop_rule`."""
        if self.pop_rule == "original":
            return 40 * dim if dim > 5 else 100
        return int(self.pop_size)

    def _run(self, problem: BoxProblem, ev: Evaluator, rng: np.random.Generator) -> int:
        lo, hi, D = problem.lower, problem.upper, problem.dim
        NP = max_np = max(self.initial_pop_size(D), self.min_pop_size)
        X = initial_population(ev, rng, NP, lo, hi)
        f = ev(X)
        K = np.where(rng.random(NP) < 0.5, rng.random(NP), np.ceil(20.0 * rng.random(NP)))
        kw = KW_INIT.copy()
        max_nfes = ev.budget
        adapt_from = self.adapt_start * max_nfes
        lo = np.ascontiguousarray(lo, dtype=np.float64)
        hi = np.ascontiguousarray(hi, dtype=np.float64)
        h = generator_handle(rng)  # the kernel draws from rng through this handle
        nit = 1
        # one kernel call before and one after each evaluation (pairs, partners, trials,
        # repair and masks; selection and KW adaptation) (ops/gsk.py)
        while not ev.done:
            U, pair = gsk_trials_h(h, X, f, K, ev.nfev / max_nfes, -1.0, kw, KF_POOL, KR_POOL, math.nan, lo, hi,
                                   0.05, 0.05)
            fu = ev(U)
            gsk_select(X, f, U, fu, pair, kw, ev.nfev >= adapt_from)
            nit += 1
            plan = lpsr_agsk(ev.nfev, max_nfes, max_np, self.min_pop_size)
            if NP > plan:
                NP = max(plan, self.min_pop_size)
                keep = np.sort(np.argsort(f, kind="stable")[:NP], kind="stable")
                X, f, K = X[keep], f[keep], K[keep]
        return nit
