"""ELSHADE-SPACMA (Hadi, Mohamed & Jambi 2021) as run in the study (Kůdela's ``alg_ELSHADE_SPACMA.m``)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from uavcore.optim._pop_kernels import eade_generation_h, generator_handle, spacma_generation_h, spacma_trials_h
from uavcore.optim.common import CMAState, initial_population, lpsr_linear
from uavcore.optim.evaluator import Evaluator
from uavcore.optim.optimizer import Optimizer, check_option
from uavcore.optim.problems import BoxProblem
from uavcore.optim.registry import register

_CMA_INIT = ("population", "unit_cube")


@register("ELSHADE-SPACMA", family="CMA-hybrid", batchable=True,
          reference="Hadi, Mohamed & Jambi 2021 (CEC2018); Kůdela alg_ELSHADE_SPACMA.m",
          summary="LSHADE-SPACMA (L-SHADE / CMA-ES hybrid) alternating with EADE")
@dataclass(frozen=True, kw_only=True)
class ELSHADESPACMA(Optimizer):
    """Enhanced LSHADE-SPACMA: one LSHADE-SPACMA generation, then one EADE generation, repeated.

    Shared: memories ``H = 5`` (``M_F = M_CR = 0.5``), ``CR ~ N(M_CR, 0.1)`` (terminal -1
    gives 0), ``F ~ U(0.45, 0.55)`` during the first half of the budget and ``Cauchy(M_F,
    0.1)`` after; archive of replaced parents (capacity ``floor(1.4 NP)``, ``NP`` after
    the first reduction); selection ``child <= parent`` (ties replace and count as
    successes); after each pair, linear LPSR ``18 D -> 4`` and the p-best rate ``0.3 ->
    0.15``.

    LSHADE-SPACMA step: individual ``i`` is class 1 (current-to-pbest/1 with archive) with
    probability ``FCP[slot]``, else class 2 (a CMA-ES sample ``m + σ B (D ∘ z)``); both get
    midpoint repair and binomial crossover; ``FCP <- 0.8 FCP + 0.2 Δ1/(Δ1 + Δ2)``, clipped to
    [0.2, 0.8]. The CMA state (purecmaes learning rates from the initial NP, the older
    ``hsig`` rule) is updated every step from the ``μ = NP/2`` best of the current population.

    EADE step: ``v = x_mid + F (x_best10% - x_worst10%)`` with ``F ~ U(0, 1)``; the memory is
    updated with the *sampled* scale factors, not the F used (reference behaviour, kept).

    Deviations (see ``docs/optimizers.md``): the reference starts the CMA mean at
    ``rand(D, 1)``, i.e. in ``[0, 1]^D`` whatever the bounds - on the UAV box this makes the
    first CMA update's evolution paths huge. By default (``cma_init="population"``) the mean
    starts at the weighted mean of the ``μ`` best initial individuals;
    ``cma_init="unit_cube"`` reproduces the reference. When a CMA update yields a
    non-finite or non-positive-definite covariance, hybridisation is switched off at once
    (the reference intends this but resets its flag, and only switches off one generation
    later, when a complex sample appears, charging NP phantom evaluations). A generation
    whose successes all have ``Δf = 0`` uses equal weights (the reference divides by 0).

    Attributes:
        pop_factor: ``NP0 = pop_factor * D`` (18).
        min_pop_size: final population (4).
        memory_size: H (5).
        archive_rate: initial archive capacity / NP (1.4).
        p_best_max, p_best_min: p-best rate schedule (0.3 -> 0.15).
        fcp_init: initial class-1 probability (0.5).
        fcp_learning_rate: ``L_Rate`` of the FCP update (0.8).
        sigma0: initial CMA step size (0.5, absolute, as in the reference).
        cma_init: ``"population"`` (default) or ``"unit_cube"`` (reference).
    """

    warm_start: ClassVar[str] = "population"

    pop_factor: int = 18
    min_pop_size: int = 4
    memory_size: int = 5
    archive_rate: float = 1.4
    p_best_max: float = 0.3
    p_best_min: float = 0.15
    fcp_init: float = 0.5
    fcp_learning_rate: float = 0.8
    sigma0: float = 0.5
    cma_init: str = "population"

    def _validate(self) -> None:
        n = "ELSHADE-SPACMA"
        check_option(self.cma_init in _CMA_INIT,
                     f"{n}: cma_init must be one of {', '.join(_CMA_INIT)}, got {self.cma_init!r}")
        check_option(self.pop_factor >= 1, f"{n}: pop_factor must be >= 1, got {self.pop_factor}")
        check_option(self.min_pop_size >= 4, f"{n}: min_pop_size must be >= 4, got {self.min_pop_size}")
        check_option(self.memory_size >= 1, f"{n}: memory_size must be >= 1, got {self.memory_size}")
        check_option(self.archive_rate >= 0, f"{n}: archive_rate must be >= 0, got {self.archive_rate}")
        check_option(0 <= self.p_best_min <= self.p_best_max <= 1,
                     f"{n}: need 0 <= p_best_min <= p_best_max <= 1, got {self.p_best_min}, {self.p_best_max}")
        check_option(0 <= self.fcp_init <= 1, f"{n}: fcp_init must be in [0, 1], got {self.fcp_init}")
        check_option(0 <= self.fcp_learning_rate <= 1,
                     f"{n}: fcp_learning_rate must be in [0, 1], got {self.fcp_learning_rate}")
        check_option(self.sigma0 > 0 and math.isfinite(self.sigma0), f"{n}: sigma0 must be > 0, got {self.sigma0}")

    def _run(self, problem: BoxProblem, ev: Evaluator, rng: np.random.Generator) -> int:
        # Each generation's work (parameters, class draw, CMA sampling, mutation, repair,
        # crossover, selection, archive, memory, FCP, CMA update, LPSR) is one compiled call
        # (uavcore.optim._pop_kernels.spacma_generation_h / eade_generation_h); Python
        # evaluates and computes the schedules (with Python's rounding).
        lo, hi, D = np.array(problem.lower, dtype=np.float64), np.array(problem.upper, dtype=np.float64), problem.dim
        NP = max_np = max(int(self.pop_factor) * D, int(self.min_pop_size))
        min_np = int(self.min_pop_size)
        max_nfes = ev.budget
        X = initial_population(ev, rng, NP, lo, hi)
        f = ev(X)
        H = int(self.memory_size)
        M_F, M_CR = np.full(H, 0.5), np.full(H, 0.5)
        fcp = np.full(H, float(self.fcp_init))
        cap = int(math.floor(self.archive_rate * NP))
        A = np.empty((max(cap, NP) + NP, D))  # archive rows, with room for one generation's additions
        hA = np.empty(A.shape[0], dtype=np.uint64)
        st = np.array([NP, 0, 0, cap, 1], dtype=np.int64)  # NP, archive size, memory slot, capacity, hybrid
        p_best = float(self.p_best_max)
        if self.cma_init == "unit_cube":
            mean0 = rng.random(D)
        else:
            tmp = CMAState(np.zeros(D), 1.0, NP)
            mean0 = tmp.weights @ X[np.argsort(f, kind="stable")[: tmp.mu]]
        cma = CMAState(mean0, float(self.sigma0), NP, hsig_rule="legacy")  # constants and initial state
        mean, pc, ps, C, B, Dv, invsqrtC = cma.mean, cma.pc, cma.ps, cma.C, cma.B, cma.D, cma.invsqrtC
        cm = np.array([cma.sigma, 0.0, 0.0])  # sigma, counteval, eigeneval
        consts = np.array([cma.cc, cma.cs, cma.c1, cma.cmu, cma.damps, cma.chiN])
        lr = float(self.fcp_learning_rate)
        U, F, CR, class1 = np.empty((NP, D)), np.empty(NP), np.empty(NP), np.ones(NP, dtype=np.bool_)
        h = generator_handle(rng)
        nit = 1
        if ev.done:
            return nit
        c_nfes = ev.nfev
        spacma_trials_h(h, X, f, st, A, M_F, M_CR, fcp, 0.55 if c_nfes <= max_nfes / 2 else 0.0,
                        min(max(round(p_best * NP), 2), NP), mean, cm, B, Dv, lo, hi, U, F, CR, class1)
        while True:
            # ---------------------------------------------------- LSHADE-SPACMA generation
            fu = ev(U[:NP])
            nit += 1
            done = ev.done
            spacma_generation_h(h, X, f, U, fu, F, CR, class1, st, A, hA, M_F, M_CR, fcp, lr, c_nfes,
                                mean, pc, ps, C, B, Dv, invsqrtC, cm, consts,
                                0.55 if ev.nfev <= max_nfes / 2 else 0.0, lo, hi, not done)
            if done:
                return nit
            # ---------------------------------------------------- EADE generation
            fu = ev(U[:NP])
            nit += 1
            done = ev.done
            # LPSR and p-best schedule (applied inside the kernel)
            nfes = ev.nfev
            plan = lpsr_linear(nfes, max_nfes, max_np, min_np)
            p_best = (self.p_best_min - self.p_best_max) / max_nfes * nfes + self.p_best_max
            new_np, new_cap = (max(plan, min_np), max(plan, min_np)) if NP > plan else (NP, int(st[3]))
            c_nfes = nfes
            eade_generation_h(h, X, f, U, fu, F, CR, class1, st, A, hA, M_F, M_CR, fcp, new_np, new_cap,
                              0.55 if c_nfes <= max_nfes / 2 else 0.0, min(max(round(p_best * new_np), 2), new_np),
                              mean, cm, B, Dv, lo, hi, not done)
            if done:
                return nit
            NP = new_np
