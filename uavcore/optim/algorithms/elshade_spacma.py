"""ELSHADE-SPACMA (Hadi, Mohamed & Jambi 2021) as run in the study (Kůdela's ``alg_ELSHADE_SPACMA.m``)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavcore.optim.base import BoxProblem, Evaluator, Optimizer, check_option
from uavcore.optim._pop_kernels import current_to_pbest_bin, repair_crossover, shade_parameters
from uavcore.optim.common import Archive, CMAState, SuccessMemory, lpsr_linear, uniform_population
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

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _parameters(rng: np.random.Generator, mem: SuccessMemory, NP: int, first_half: bool
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # F ~ U(0.45, 0.55) in the first half of the budget, Cauchy(M_F, 0.1) after
        slots, F, CR = shade_parameters(rng, mem.M_F, mem.M_CR, NP, 0.45, 0.55 if first_half else 0.0)
        return slots, CR, F

    def _run(self, problem: BoxProblem, ev: Evaluator, rng: np.random.Generator) -> int:  # noqa: PLR0915
        lo, hi, D = np.array(problem.lower, dtype=np.float64), np.array(problem.upper, dtype=np.float64), problem.dim
        NP = max_np = max(int(self.pop_factor) * D, int(self.min_pop_size))
        min_np = int(self.min_pop_size)
        max_nfes = ev.budget
        X = uniform_population(rng, NP, lo, hi)
        f = ev(X)
        mem = SuccessMemory(int(self.memory_size))
        fcp = np.full(int(self.memory_size), float(self.fcp_init))
        arch = Archive(D, int(math.floor(self.archive_rate * NP)))
        p_best = float(self.p_best_max)
        if self.cma_init == "unit_cube":
            mean0 = rng.random(D)
        else:
            tmp = CMAState(np.zeros(D), 1.0, NP)
            mean0 = tmp.weights @ X[np.argsort(f, kind="stable")[: tmp.mu]]
        cma = CMAState(mean0, float(self.sigma0), NP, hsig_rule="legacy")
        hybrid = True
        nit = 1
        while not ev.done:
            # ---------------------------------------------------- LSHADE-SPACMA generation
            c_nfes = ev.nfev
            slots, CR, F = self._parameters(rng, mem, NP, c_nfes <= max_nfes / 2)
            class1 = fcp[slots] >= rng.random(NP) if hybrid else np.ones(NP, dtype=bool)
            order = np.argsort(f, kind="stable")
            popAll = np.vstack([X, arch.X]) if len(arch) else X
            V = X
            n2 = int((~class1).sum())
            if n2:
                V = np.zeros_like(X)
                V[~class1] = cma.sample(rng, n2)
            pnp = min(max(round(p_best * NP), 2), NP)
            U = current_to_pbest_bin(rng, X, popAll, order, pnp, F, CR, lo, hi, V, ~class1)
            fu = ev(U)
            succ = (fu <= f) & np.isfinite(fu)  # ties succeed; an unevaluated (+inf) row never does
            dif = np.zeros(NP)
            dif[succ] = np.abs(f[succ] - fu[succ])
            if arch.capacity > 0:
                arch.add(X[succ], f[succ], rng)
            if succ.any():
                k = mem.k
                mem.update(F[succ], CR[succ], dif[succ])
                if hybrid:
                    d1 = float(dif[succ & class1].sum())
                    d2 = float(dif[succ & ~class1].sum())
                    if d1 + d2 > 0:
                        lr = float(self.fcp_learning_rate)
                        fcp[k] = min(max(fcp[k] * lr + (1 - lr) * d1 / (d1 + d2), 0.2), 0.8)
            X[succ], f[succ] = U[succ], fu[succ]
            nit += 1
            if hybrid:
                cma.set_population_size(NP)
                hybrid = cma.update(X[np.argsort(f, kind="stable")], counteval=c_nfes)
            if ev.done:
                break
            # ---------------------------------------------------- EADE generation
            c_nfes = ev.nfev
            slots, CR, sf = self._parameters(rng, mem, NP, c_nfes <= max_nfes / 2)
            Fe = rng.random(NP)
            order = np.argsort(f, kind="stable")
            T = math.ceil(NP / 10)
            best, mid, worst = order[:T], order[T:NP - T], order[NP - T:]
            rb = best[rng.integers(0, len(best), NP)]
            rw = worst[rng.integers(0, len(worst), NP)]
            rm = mid[rng.integers(0, len(mid), NP)]
            V = X[rm] + Fe[:, None] * (X[rb] - X[rw])
            U = repair_crossover(rng, X, V, CR, lo, hi)
            fu = ev(U)
            succ = (fu <= f) & np.isfinite(fu)
            if arch.capacity > 0:
                arch.add(X[succ], f[succ], rng)
            if succ.any():
                mem.update(sf[succ], CR[succ], np.abs(f[succ] - fu[succ]))
            X[succ], f[succ] = U[succ], fu[succ]
            nit += 1
            if ev.done:
                break
            # ---------------------------------------------------- LPSR and p-best schedule
            nfes = ev.nfev
            plan = lpsr_linear(nfes, max_nfes, max_np, min_np)
            p_best = (self.p_best_min - self.p_best_max) / max_nfes * nfes + self.p_best_max
            if NP > plan:
                NP = max(plan, min_np)
                keep = np.sort(np.argsort(f, kind="stable")[:NP])
                X, f = X[keep], f[keep]
                arch.resize(NP, rng)
        return nit
