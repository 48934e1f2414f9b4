"""ELSHADE-SPACMA (Hadi, Mohamed & Jambi 2021) as run in the study (Kůdela's ``alg_ELSHADE_SPACMA.m``)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numba as nb
import numpy as np

from uavcore.optim.evaluator import Evaluator
from uavcore.optim.ops.archive import archive_add
from uavcore.optim.ops.cma import CM_SIGMA, CMAState, cma_arrays, cma_update
from uavcore.optim.ops.crossover import repair_crossover
from uavcore.optim.ops.linalg import matmul_nt, vecmat
from uavcore.optim.ops.memory import memory_update
from uavcore.optim.ops.mutation import current_to_pbest_into
from uavcore.optim.ops.parameters import shade_parameters
from uavcore.optim.ops.population import initial_population
from uavcore.optim.ops.rng import generator_from_handle, generator_handle
from uavcore.optim.ops.schedules import lpsr_linear
from uavcore.optim.ops.selection import reduce_population, replace_rows
from uavcore.optim.ops.state import ST_CAP, ST_HYBRID, ST_K, ST_NA, ST_NP, population, shade
from uavcore.optim.optimizer import Optimizer, check_option
from uavcore.optim.problems import BoxProblem
from uavcore.optim.registry import register


@nb.njit(cache=True)
def _spacma_trials(rng, pop, sh, NP, nA, hybrid, f_hi, pnp, cma, lo, hi):
    X, f, U, F, CR, class1 = pop
    _, A, _, M_F, M_CR, fcp = sh
    mean, _, _, _, B, Dv, _, cm, _ = cma
    sigma = cm[CM_SIGMA]
    D = X.shape[1]
    slots, Fv, CRv = shade_parameters(rng, M_F, M_CR, NP, 0.45, f_hi)
    if hybrid:
        uc = rng.random(NP)
        for i in range(NP):
            class1[i] = fcp[slots[i]] >= uc[i]
    else:
        class1[:NP] = True
    order = np.argsort(f[:NP], kind="mergesort")
    V = np.zeros((NP, D))
    given = np.zeros(NP, dtype=np.bool_)
    n2 = 0
    for i in range(NP):
        if not class1[i]:
            given[i] = True
            n2 += 1
    if n2:
        Z = rng.standard_normal((n2, D)) * Dv.reshape(1, D)
        S = matmul_nt(Z, B)
        q = 0
        for i in range(NP):
            if given[i]:
                for j in range(D):
                    V[i, j] = mean[j] + sigma * S[q, j]
                q += 1
    current_to_pbest_into(rng, X, NP, X, NP, A[:nA], order, pnp, Fv, CRv, lo, hi, V, given, U)
    F[:NP] = Fv
    CR[:NP] = CRv


@nb.njit(cache=True)
def _eade_trials(rng, X, f, NP, M_F, M_CR, f_hi, lo, hi, U, F, CR):
    D = X.shape[1]
    _, sf, CRv = shade_parameters(rng, M_F, M_CR, NP, 0.45, f_hi)
    Fe = rng.random(NP)
    order = np.argsort(f[:NP], kind="mergesort")
    T = int(math.ceil(NP / 10))
    nmid = NP - 2 * T
    ib = rng.integers(0, T, NP)
    iw = rng.integers(0, T, NP)
    im = rng.integers(0, nmid, NP)
    V = np.empty((NP, D))
    for i in range(NP):
        rb, rw, rm = order[ib[i]], order[NP - T + iw[i]], order[T + im[i]]
        for j in range(D):
            V[i, j] = X[rm, j] + Fe[i] * (X[rb, j] - X[rw, j])
    P = np.empty((NP, D))
    P[:] = X[:NP]
    U[:NP] = repair_crossover(rng, P, V, CRv, lo, hi)
    F[:NP] = sf
    CR[:NP] = CRv


@nb.njit(cache=True)
def _spacma_select(rng, pop, fu, sh, NP, nA, cap, k, lr, use_fcp):
    """ELSHADE-SPACMA selection (``fu <= f`` and finite: ties succeed), archive, memory (and the
    FCP update when ``use_fcp``) -> ``(nA, k)``."""
    X, f, U, F, CR, class1 = pop
    _, A, hA, M_F, M_CR, fcp = sh
    sel = np.empty(NP, dtype=np.int64)
    S_F = np.empty(NP)
    S_CR = np.empty(NP)
    W = np.empty(NP)
    ns = 0
    d1 = 0.0
    d2 = 0.0
    for i in range(NP):
        if fu[i] <= f[i] and math.isfinite(fu[i]):
            sel[ns] = i
            S_F[ns] = F[i]
            S_CR[ns] = CR[i]
            W[ns] = abs(f[i] - fu[i])
            if class1[i]:
                d1 += W[ns]
            else:
                d2 += W[ns]
            ns += 1
    if cap > 0 and ns > 0:
        nA = archive_add(rng, A, hA, nA, cap, X, sel, ns)
    if ns > 0:
        k_old = k
        k = memory_update(M_F, M_CR, k, S_F, S_CR, W, ns)
        if use_fcp and d1 + d2 > 0:
            fcp[k_old] = min(max(fcp[k_old] * lr + (1.0 - lr) * d1 / (d1 + d2), 0.2), 0.8)
    replace_rows(X, f, U, fu, sel, ns)
    return nA, k


@nb.njit(cache=True)
def spacma_trials_h(h, pop, sh, cma, f_hi, pnp, lo, hi):
    """LSHADE-SPACMA trials of ELSHADE-SPACMA into ``U[:NP]`` (``F``, ``CR``, ``class1`` too).

    ``pop``: :func:`~uavcore.optim.ops.state.population`; ``sh``:
    :func:`~uavcore.optim.ops.state.shade`; ``cma``: :func:`~uavcore.optim.ops.cma.cma_arrays`.
    Parameters with ``F ~ U(0.45, f_hi)`` when ``f_hi > 0.45`` (first half of the budget), else
    Cauchy; individual ``i`` is class 1 with probability ``fcp[slot]`` while hybrid, else a CMA
    sample ``mean + sigma B (D ∘ z)`` taken as its mutant; then :func:`current_to_pbest_bin`.
    """
    rng = generator_from_handle(h)
    st = sh[0]
    _spacma_trials(rng, pop, sh, st[ST_NP], st[ST_NA], st[ST_HYBRID] != 0, f_hi, pnp, cma, lo, hi)


@nb.njit(cache=True)
def spacma_generation_h(h, pop, fu, sh, cma, lr, counteval, f_hi, lo, hi, make_trials):
    """After the evaluation ``fu`` of an LSHADE-SPACMA step: selection, archive, memory, FCP, then
    (while hybrid) the CMA update from the sorted population with ``counteval`` (hybridisation
    is switched off when it fails, ``st[ST_HYBRID] = 0``); then, when ``make_trials``, the EADE
    trials (``F ~ U(0, 1)``, parameters sampled with ``f_hi`` as in :func:`spacma_trials_h`, the
    sampled scale factors go to ``F``)."""
    rng = generator_from_handle(h)
    X, f, U, F, CR, class1 = pop
    st, _, _, M_F, M_CR, _ = sh
    NP, nA, k, cap, hybrid = st[ST_NP], st[ST_NA], st[ST_K], st[ST_CAP], st[ST_HYBRID] != 0
    nA, k = _spacma_select(rng, pop, fu, sh, NP, nA, cap, k, lr, hybrid)
    if hybrid:
        order = np.argsort(f[:NP], kind="mergesort")
        Xs = np.empty((NP, X.shape[1]))
        for i in range(NP):
            Xs[i] = X[order[i]]
        hybrid = cma_update(Xs, NP, counteval, cma)
    st[ST_NA], st[ST_K], st[ST_HYBRID] = nA, k, 1 if hybrid else 0
    if make_trials:
        _eade_trials(rng, X, f, NP, M_F, M_CR, f_hi, lo, hi, U, F, CR)
        class1[:NP] = True


@nb.njit(cache=True)
def eade_generation_h(h, pop, fu, sh, cma, new_np, new_cap, f_hi, pnp, lo, hi, make_trials):
    """After the evaluation ``fu`` of an EADE step: selection, archive, memory (no FCP update);
    the population reduction to ``new_np`` with archive capacity ``new_cap``; then, when
    ``make_trials``, the next LSHADE-SPACMA trials (:func:`spacma_trials_h`)."""
    rng = generator_from_handle(h)
    X, f = pop[0], pop[1]
    st, A, hA = sh[0], sh[1], sh[2]
    NP, nA, k, cap = st[ST_NP], st[ST_NA], st[ST_K], st[ST_CAP]
    nA, k = _spacma_select(rng, pop, fu, sh, NP, nA, cap, k, 0.0, False)
    if new_np < NP or new_cap != cap:
        NP, nA, cap = reduce_population(rng, X, f, NP, new_np, A, hA, nA, new_cap)
    st[ST_NP], st[ST_NA], st[ST_K], st[ST_CAP] = NP, nA, k, cap
    if make_trials:
        _spacma_trials(rng, pop, sh, NP, nA, st[ST_HYBRID] != 0, f_hi, pnp, cma, lo, hi)


_CMA_INIT = ("population", "unit_cube")


@register("ELSHADE-SPACMA", family="CMA-hybrid", batchable=True,
          reference="Hadi, Mohamed & Jambi 2021 (CEC2018); Kůdela alg_ELSHADE_SPACMA.m",
          summary="LSHADE-SPACMA (L-SHADE / CMA-ES hybrid) alternating with EADE",
          # revision 2: own eigensolver and fixed-order products (no BLAS/LAPACK), libm transcendentals
          revision=2)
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
        # (spacma_generation_h / eade_generation_h above); Python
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
        st = np.zeros(5, dtype=np.int64)
        st[ST_NP], st[ST_CAP], st[ST_HYBRID] = NP, cap, 1
        sh = shade(st=st, A=A, hA=hA, M_F=M_F, M_CR=M_CR, fcp=fcp)
        p_best = float(self.p_best_max)
        if self.cma_init == "unit_cube":
            mean0 = rng.random(D)
        else:
            tmp = CMAState(np.zeros(D), 1.0, NP)
            mean0 = vecmat(tmp.weights, X[np.argsort(f, kind="stable")[: tmp.mu]])
        cma = CMAState(mean0, float(self.sigma0), NP, hsig_rule="legacy")  # constants and initial state
        cm = cma_arrays(cma)
        lr = float(self.fcp_learning_rate)
        U = np.empty((NP, D))
        pop = population(X=X, f=f, U=U, F=np.empty(NP), CR=np.empty(NP), class1=np.ones(NP, dtype=np.bool_))
        h = generator_handle(rng)
        nit = 1
        if ev.done:
            return nit
        c_nfes = ev.nfev
        spacma_trials_h(h, pop, sh, cm, 0.55 if c_nfes <= max_nfes / 2 else 0.0,
                        min(max(round(p_best * NP), 2), NP), lo, hi)
        while True:
            # ---------------------------------------------------- LSHADE-SPACMA generation
            fu = ev(U[:NP])
            nit += 1
            done = ev.done
            spacma_generation_h(h, pop, fu, sh, cm, lr, c_nfes, 0.55 if ev.nfev <= max_nfes / 2 else 0.0, lo, hi,
                                not done)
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
            new_np, new_cap = (max(plan, min_np), max(plan, min_np)) if NP > plan else (NP, int(st[ST_CAP]))
            c_nfes = nfes
            eade_generation_h(h, pop, fu, sh, cm, new_np, new_cap, 0.55 if c_nfes <= max_nfes / 2 else 0.0,
                              min(max(round(p_best * new_np), 2), new_np), lo, hi, not done)
            if done:
                return nit
            NP = new_np
