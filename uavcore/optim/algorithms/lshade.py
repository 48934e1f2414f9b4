"""L-SHADE (Tanabe & Fukunaga 2014) as run in the study (the MATLAB code in Kůdela's ``alg_LSHADE.m``)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numba as nb
import numpy as np

from uavcore.optim.evaluator import Evaluator
from uavcore.optim.ops.archive import archive_add
from uavcore.optim.ops.memory import memory_update, successes
from uavcore.optim.ops.mutation import current_to_pbest_into
from uavcore.optim.ops.parameters import shade_parameters
from uavcore.optim.ops.population import initial_population
from uavcore.optim.ops.rng import generator_from_handle, generator_handle
from uavcore.optim.ops.schedules import lpsr_linear
from uavcore.optim.ops.selection import reduce_population
from uavcore.optim.ops.state import ST_CAP, ST_K, ST_NA, ST_NP, population, shade
from uavcore.optim.optimizer import Optimizer, check_option
from uavcore.optim.problems import BoxProblem
from uavcore.optim.registry import register


@nb.njit(cache=True)
def _lshade_trials(rng, X, f, NP, A, nA, M_F, M_CR, pnp, lo, hi, U, F, CR):
    _, Fv, CRv = shade_parameters(rng, M_F, M_CR, NP, 0.0, 0.0)
    order = np.argsort(f[:NP], kind="mergesort")
    current_to_pbest_into(rng, X, NP, X, NP, A[:nA], order, pnp, Fv, CRv, lo, hi, X, np.zeros(NP, dtype=np.bool_), U)
    F[:NP] = Fv
    CR[:NP] = CRv


@nb.njit(cache=True)
def lshade_trials_h(h, pop, sh, pnp, lo, hi):
    """L-SHADE trial vectors of the current population into ``U[:NP]`` (``F``, ``CR`` too).

    ``pop``: :func:`~uavcore.optim.ops.state.population`; ``sh``:
    :func:`~uavcore.optim.ops.state.shade` (``st[ST_NP]``, ``st[ST_NA]`` are read); parameters
    from the memories (:func:`shade_parameters`), then current-to-pbest/1 over P ∪ A with
    midpoint repair and binomial crossover (:func:`current_to_pbest_bin`).
    """
    rng = generator_from_handle(h)
    X, f, U, F, CR, _ = pop
    st, A, _, M_F, M_CR, _ = sh
    _lshade_trials(rng, X, f, st[ST_NP], A, st[ST_NA], M_F, M_CR, pnp, lo, hi, U, F, CR)


@nb.njit(cache=True)
def lshade_generation_h(h, pop, fu, sh, lo, hi, ties_replace, new_np, new_cap, pnp, make_trials):
    """Everything of one L-SHADE generation after the evaluation of ``U[:NP]`` (costs ``fu``),
    then the next generation's trials - one compiled call per generation.

    In order: successes ``fu < f``; their parents go to the archive (duplicates dropped,
    random truncation to the capacity); the memory slot is updated from the successful
    ``F, CR`` weighted by ``|f - fu|``; replacement (``fu < f``, or ``fu <= f`` and finite
    when ``ties_replace``); population reduction to ``new_np`` (the best, order kept) and
    archive capacity ``new_cap``; then, when ``make_trials``, :func:`lshade_trials_h` with
    p-best size ``pnp``. ``st`` (indices ``ST_*``) is updated in place.
    """
    rng = generator_from_handle(h)
    X, f, U, F, CR, _ = pop
    st, A, hA, M_F, M_CR, _ = sh
    NP, nA, k, cap = st[ST_NP], st[ST_NA], st[ST_K], st[ST_CAP]
    sel, S_F, S_CR, W, ns = successes(f, fu, F, CR, NP)
    if cap > 0 and ns > 0:
        nA = archive_add(rng, A, hA, nA, cap, X, sel, ns)
    k = memory_update(M_F, M_CR, k, S_F, S_CR, W, ns)
    for i in range(NP):
        if fu[i] < f[i] or (ties_replace and fu[i] <= f[i] and math.isfinite(fu[i])):
            X[i] = U[i]
            f[i] = fu[i]
    if new_np < NP or new_cap != cap:
        NP, nA, cap = reduce_population(rng, X, f, NP, new_np, A, hA, nA, new_cap)
    st[ST_NP], st[ST_NA], st[ST_K], st[ST_CAP] = NP, nA, k, cap
    if make_trials:
        _lshade_trials(rng, X, f, NP, A, nA, M_F, M_CR, pnp, lo, hi, U, F, CR)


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
        # generation (lshade_generation_h above); Python only
        # evaluates and computes the schedule (with Python's rounding).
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
        st = np.zeros(4, dtype=np.int64)
        st[ST_NP], st[ST_CAP] = NP, cap
        sh = shade(st=st, A=A, hA=hA, M_F=M_F, M_CR=M_CR, fcp=np.empty(0))
        U = np.empty((NP, D))
        pop = population(X=X, f=f, U=U, F=np.empty(NP), CR=np.empty(NP), class1=np.empty(0, dtype=np.bool_))
        h = generator_handle(rng)
        nit = 1
        if ev.done:
            return nit
        lshade_trials_h(h, pop, sh, min(max(round(p_rate * NP), 2), NP), lo, hi)
        while True:
            fu = ev(U[:NP])
            nit += 1
            # linear population-size reduction (applied inside the kernel)
            plan = lpsr_linear(ev.nfev, max_nfes, max_np, min_np)
            new_np = max(plan, min_np) if NP > plan else NP
            done = ev.done
            lshade_generation_h(h, pop, fu, sh, lo, hi, ties_replace, new_np, round(arc_rate * new_np),
                                min(max(round(p_rate * new_np), 2), new_np), not done)
            if done:
                return nit
            NP = new_np
