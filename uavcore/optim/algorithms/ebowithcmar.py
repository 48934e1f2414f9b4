"""EBOwithCMAR: effective butterfly optimizer with covariance-matrix-adapted retreat
(Kumar, Misra & Singh, CEC2017 winner).

Follows Kůdela's ``alg_EBOwithCMAR.m`` for behaviour:

* EBO population ``PS1 = 18·D`` (linear reduction to 4, kept sorted) and CMAR population
  ``PS2 = 4 + floor(3 ln D)``; cycle ``CS = 50/100/150/150`` and ``G_Max =
  2163/2745/3022/3401`` for ``D <= 10/30/50/more``;
* at generation ``CS+1`` of a cycle the run probabilities of the two parts become
  ``clip(norm. quality + norm. diversity, 0.1, 0.9)``; at ``2·CS`` they share (EBO better:
  random EBO members enter CMAR, which restarts with ``σ·(1 - FE/MaxFE)``; otherwise
  CMAR's first row replaces EBO's worst if feasible) and the cycle restarts at 1;
* EBO step: memories (H = 6; F 0.7, CR 0.5, T 0.1, freq 0.5) with weighted Lehmer
  updates (the position advances before T and freq are written, as in the reference),
  CR profile ``cr·exp(-T/D·k)`` symmetric from a random start, EpSin-like ``tan`` F during
  the first half of the budget, two operators with adaptive probabilities (IMODE rule
  with the ``count_S ~= 0`` guard), midpoint repair, binomial crossover with the CR
  profile, strict selection, archive of replaced parents (rate 2.6);
* CMAR step: non-Gaussian samples (``√π(asin U + asin(-U))`` or ``√π·asin(2U - 1)``),
  ``σ0 = 0.3``, recombination weights = the μ best raw costs normalised and flipped,
  ``han_boun`` method 2 (reflection of the current CMAR rows) after 50 % of the budget;
* deviation: when CMAR's step size overflows to infinity (its reflected samples keep
  succeeding, so σ grows at every step; seen at B = 1e5 after ~7 600 generations), CMAR is
  re-seeded as at the sharing step. The reference's ``eig`` stops with an error on the
  non-finite covariance there; carried on, CMAR would sample NaN points to the end;
* LS2: after 75 % of the budget, w.p. ``p_ls`` (0.1; 0.1 after a success, 0.01 after a
  failure) a bounded SQP (the compiled projected-BFGS search by default, scipy ``SLSQP`` with
  ``ls_backend="scipy"``; capped at ``ceil(0.02·MaxFES)`` evaluations, finite differences
  counted) from the best point; on success it replaces EBO's worst
  and CMAR restarts around the best with ``σ = 1e-5``.

Reference bugs (``faithful_bugs``, see :data:`BUGS`): the ±100 feasibility checks of the
best point and of the sharing step, ``han_boun``'s upper-bound formula, and the absent
bound handling of CMAR samples during the first half of the budget (by default they are
repaired from the start, so no point outside the box is ever evaluated); ``best_row``: the
EBO step tests the row ``x(ind(1),:)`` of the already re-sorted population but stores
``x(1,:)`` (``alg_EBOwithCMAR.m`` l. 499-502). The sharing step's ±100 check is strict
(``> -100``, ``< 100``) as the reference's, the other two are not.

What the run reports: ``report="best"`` (default) reports nothing of its own, so the result
is the evaluator's best. ``report="bestold"`` reports the reference's ``bestold`` / ``bestx``
(``minima = bsf_fit_var = bestold``, l. 233 and 248; ``history(:,3)``): the initial
population's best, then only points that pass the feasibility checks (the CEC box with
``cec_box``) or an improving LS2 result. The result's ``f`` stays the evaluator's best;
the reported value is :attr:`uavcore.optim.OptimizeResult.report`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from uavcore.fpmath import log as fp_log
from uavcore.optim.algorithms._bugs import check_bugs, resolve_bugs
from uavcore.optim.algorithms._ebo_kernels import cmar_samples, cmar_update, ebo_select, ebo_trials
from uavcore.optim.evaluator import Evaluator
from uavcore.optim.local import LS_BACKENDS, local_search
from uavcore.optim.ops.archive import archive_truncate
from uavcore.optim.ops.bounds import repair_box
from uavcore.optim.ops.linalg import row_norms
from uavcore.optim.ops.parameters import op_probs
from uavcore.optim.ops.population import initial_population
from uavcore.optim.ops.rng import generator_handle
from uavcore.optim.ops.schedules import lpsr_linear
from uavcore.optim.optimizer import Optimizer, check_option
from uavcore.optim.problems import BoxProblem
from uavcore.optim.registry import register

__all__ = ["BUGS", "EBOwithCMAR", "cycle_params"]

BUGS: dict[str, str] = {
    "cec_box": "the best point and the shared CMAR row are accepted only inside [-100, 100]^D",
    "han_boun_upper": "CMAR bound handling reflects upper violations with 2*x_L - x",
    "cmar_unbounded": "CMAR samples get no bound handling during the first 50 % of the budget",
    "best_row": "the EBO step checks the row x(ind(1),:) of the re-sorted population but stores x(1,:)",
}

REPORTS = ("best", "bestold")
"""Values of the ``report`` option: the evaluator's best, or the reference's ``bestold``."""


def cycle_params(dim: int) -> tuple[int, int]:
    """``(CS, G_Max)`` of the reference for dimension ``dim``."""
    if dim <= 10:
        return 50, 2163
    if dim <= 30:
        return 100, 2745
    if dim <= 50:
        return 150, 3022
    return 150, 3401


class _CMAR:
    """The CMA-ES variant of EBOwithCMAR's scout phase (own weights, damping and schedule)."""

    def __init__(self, X: np.ndarray, n2: int) -> None:
        n = X.shape[1]
        self.n = n
        self.mean = X.mean(axis=0)
        self.sigma = 0.3
        self._finite = True
        self.pc = np.zeros(n)
        self.ps = np.zeros(n)
        self.B = np.eye(n)
        self.diagD = np.ones(n)
        self.BD = np.eye(n)
        self.C = np.eye(n)
        self.chiN = n ** 0.5 * (1 - 1 / (4 * n) + 1 / (21 * n * n))
        self.mu = int(math.ceil(n2 / 2))
        w = math.log(max(self.mu, n / 2) + 0.5) - fp_log(np.arange(1, self.mu + 1))
        self.mueff = float(w.sum() ** 2 / np.sum(w ** 2))
        self.weights = w / w.sum()
        me = self.mueff
        self.cc = (4 + me / n) / (n + 4 + 2 * me / n)
        self.cs = (me + 2) / (n + me + 3)
        self.c1 = 2 / ((n + 1.3) ** 2 + me)
        self.cmu = 2 * (me - 2 + 1 / me) / ((n + 2) ** 2 + me)
        self.damps = (0.5 + 0.5 * min(1.0, (0.27 * n2 / me - 1) ** 2) + 2 * max(0.0, math.sqrt((me - 1) / (n + 1)) - 1)
                      + self.cs)

    def finite(self) -> bool:
        """Whether the state can still sample: a finite, positive step size and a finite mean
        and covariance (as the last :meth:`update` found them)."""
        return self._finite

    def update(self, arx: np.ndarray, arz: np.ndarray, f_sorted: np.ndarray, it: int,
               first: np.ndarray | None, lo: np.ndarray, hi: np.ndarray, upper_bug: bool) -> None:
        """One update from the sorted samples (``arx``, their ``arz`` and costs); the new
        mean is repaired against ``first`` (the first current CMAR row) unless it is None.
        See :func:`._ebo_kernels.cmar_update`."""
        repair = first is not None
        self.mean, self.sigma, self._finite = cmar_update(
            self.mean, float(self.sigma), (self.ps, self.pc, self.C, self.B, self.diagD, self.BD),
            (self.mu, self.mueff, self.cs, self.cc, self.c1, self.cmu, self.damps, self.chiN),
            (np.ascontiguousarray(arx), np.ascontiguousarray(arz), np.ascontiguousarray(f_sorted)),
            int(it), math.fmod(it, 1 / (self.c1 + self.cmu) / self.n / 10) < 1, repair, first if repair else lo, lo, hi,
            upper_bug)


def _reseed_cmar(rng: np.random.Generator, E1: np.ndarray, f1: np.ndarray, E2: np.ndarray, f2: np.ndarray,
                 ps2: int, used: float) -> _CMAR:
    """The sharing step's restart of CMAR: random EBO members replace the first rows of
    ``E2`` / ``f2`` (in place), and CMAR starts again on ``E2`` with ``σ0·(1 - used)``,
    ``used`` being the fraction of the budget spent."""
    ps1 = len(E1)
    sel = rng.permutation(ps1)[: min(ps2, ps1)]
    E2[: len(sel)], f2[: len(sel)] = E1[sel], f1[sel]
    cma = _CMAR(E2, ps2)
    cma.sigma *= 1 - used
    return cma


@register("EBOwithCMAR", family="CMA-hybrid", batchable=True,
          reference="Kumar, Misra & Singh, CEC2017; Kůdela alg_EBOwithCMAR.m; LS2 via scipy SLSQP",
          summary="effective butterfly optimizer with CMA-ES retreat and SQP local search",
          # revision 2: own eigensolver and fixed-order products (no BLAS/LAPACK); the local search
          # no longer stops as "converged" at a bound
          revision=2)
@dataclass(frozen=True, kw_only=True)
class EBOwithCMAR(Optimizer):
    """EBOwithCMAR: EBO (DE-like) and CMAR (CMA-ES-like) sub-populations plus LS2.

    Attributes:
        pop_factor: ``PS1 = pop_factor·D`` (18); min_pop_size: final PS1 (4).
        memory_size: H (6); archive_rate: archive capacity / PS1 (2.6).
        ls_start: fraction of the budget after which LS2 may run (0.75).
        ls_budget: LS2 cap as a fraction of the budget (0.02).
        local_search: run LS2 at all.
        ls_backend: LS2's implementation, ``"compiled"`` (default: the Numba projected-BFGS
            search of :mod:`uavcore.optim.local_kernels`) or ``"scipy"`` (scipy ``SLSQP``,
            the reference stand-in).
        faithful_bugs: ``False``, ``True`` or a tuple of :data:`BUGS` names.
        report: ``"best"`` (the evaluator's best, default) or ``"bestold"`` (the reference's
            reported ``bestold``, see the module docstring).
    """

    warm_start: ClassVar[str] = "population"

    pop_factor: int = 18
    min_pop_size: int = 4
    memory_size: int = 6
    archive_rate: float = 2.6
    ls_start: float = 0.75
    ls_budget: float = 0.02
    local_search: bool = True
    ls_backend: str = "compiled"
    faithful_bugs: bool | tuple[str, ...] = False
    report: str = "best"

    def _validate(self) -> None:
        check_option(self.report in REPORTS,
                     f"EBOwithCMAR: report must be one of {', '.join(REPORTS)}, got {self.report!r}")
        check_option(self.pop_factor >= 1, f"EBOwithCMAR: pop_factor must be >= 1, got {self.pop_factor}")
        check_option(self.min_pop_size >= 4, f"EBOwithCMAR: min_pop_size must be >= 4, got {self.min_pop_size}")
        check_option(self.memory_size >= 1, f"EBOwithCMAR: memory_size must be >= 1, got {self.memory_size}")
        check_option(self.archive_rate >= 0, f"EBOwithCMAR: archive_rate must be >= 0, got {self.archive_rate}")
        check_option(0.0 <= self.ls_start <= 1.0, f"EBOwithCMAR: ls_start must be in [0, 1], got {self.ls_start}")
        check_option(0.0 < self.ls_budget <= 1.0, f"EBOwithCMAR: ls_budget must be in (0, 1], got {self.ls_budget}")
        check_option(self.ls_backend in LS_BACKENDS,
                     f"EBOwithCMAR: ls_backend must be one of {LS_BACKENDS}, got {self.ls_backend!r}")
        check_bugs(self.faithful_bugs, BUGS, "EBOwithCMAR")

    def _run(self, problem: BoxProblem, ev: Evaluator, rng: np.random.Generator) -> int:
        n = problem.dim
        lo = np.ascontiguousarray(problem.lower, dtype=np.float64)
        hi = np.ascontiguousarray(problem.upper, dtype=np.float64)
        bugs = resolve_bugs(self.faithful_bugs, BUGS)
        flo, fhi = repair_box(lo, hi, "cec_box" in bugs)

        def feasible(x: np.ndarray) -> bool:
            return bool(np.all(x >= flo) and np.all(x <= fhi))

        def shareable(x: np.ndarray) -> bool:  # the sharing step's check: strict on the CEC box (l. 142)
            if "cec_box" in bugs:
                return bool(np.all(x > flo) and np.all(x < fhi))
            return feasible(x)

        reports = self.report == "bestold"

        max_fes = ev.budget
        CS, G_max = cycle_params(n)
        ps1 = max(self.pop_factor * n, self.min_pop_size)
        ps2 = 4 + int(math.floor(3 * math.log(n)))
        init_ps1 = ps1
        X = initial_population(ev, rng, ps1 + ps2, lo, hi)
        fx = ev(X)
        b = int(np.argmin(fx))
        bestold, bestx = float(fx[b]), X[b].copy()
        if reports:
            ev.report(bestx, bestold)
        o = np.argsort(fx[:ps1], kind="stable")
        E1, f1 = X[:ps1][o], fx[:ps1][o]
        E2, f2 = X[ps1:].copy(), fx[ps1:].copy()
        cma = _CMAR(E2, ps2)
        prob_de = np.full(2, 0.5)
        cap = round(self.archive_rate * ps1)  # archive rows A[:nA] (hashes hA), room for one generation
        A, hA, nA = np.empty((cap + ps1, n)), np.empty(cap + ps1, dtype=np.uint64), 0
        H = self.memory_size
        m_f, m_cr = np.full(H, 0.7), np.full(H, 0.5)
        m_t, m_freq = np.full(H, 0.1), np.full(H, 0.5)
        pos = 0
        prob_ls = 0.1
        cy, indx = 0, -1
        probs = np.ones(2)
        it = 1
        h = generator_handle(rng)  # the kernels draw from rng through this handle
        while not ev.done:
            cy += 1
            if cy == CS + 1:
                qual = np.array([f1[0], f2[0]])
                nq = 1 - qual / qual.sum() if np.isfinite(qual).all() and qual.sum() != 0 else np.full(2, 0.5)
                div = np.array([np.mean(row_norms(E1[1:] - E1[0])) if len(E1) > 1 else 0.0,
                                np.mean(row_norms(E2[1:] - E2[0])) if len(E2) > 1 else 0.0])
                nd = div / div.sum() if div.sum() > 0 else np.full(2, 0.5)
                pr = nq + nd
                probs = np.clip(pr / pr.sum(), 0.1, 0.9)
                indx = -1 if probs[0] == probs[1] else int(np.argmax(probs))
            elif cy == 2 * CS:
                if indx == 0:
                    cma = _reseed_cmar(rng, E1, f1, E2, f2, ps2, ev.nfev / max_fes)
                elif shareable(E2[0]):
                    E1[-1], f1[-1] = E2[0], f2[0]
                    o = np.argsort(f1, kind="stable")
                    E1, f1 = E1[o], f1[o]
                cy, probs = 1, np.ones(2)
            # ------------------------------------------------------------ EBO
            if not ev.done and rng.random() < probs[0]:
                plan = max(lpsr_linear(ev.nfev, max_fes, init_ps1, self.min_pop_size), self.min_pop_size)
                if ps1 > plan:
                    ps1 = plan
                    E1, f1 = E1[:ps1], f1[:ps1]
                    cap = round(self.archive_rate * ps1)
                    nA = archive_truncate(rng, A, hA, nA, cap)
                NP = ps1
                # parameters, CR profiles, operators, repair and crossover in one kernel (_ebo_kernels)
                n_phi = max(int(round(0.1 * NP)), 2) if 2 * n > NP else 0
                U, F, cr, T, freq, ops = ebo_trials(h, E1, A[:nA], m_f, m_cr, m_t, m_freq, prob_de, lo, hi,
                                                    float(it), float(G_max), ev.nfev <= max_fes / 2, n_phi)
                fu = ev(U)
                prob_de = op_probs(prob_de, ops, f1, fu)
                # archive, memories and replacement (E1, f1 in place)
                nA, pos = ebo_select(h, E1, f1, U, fu, F, cr, T, freq, A, hA, nA, cap, m_f, m_cr, m_t, m_freq, pos)
                o = np.argsort(f1, kind="stable")
                E1, f1 = E1[o], f1[o]
                checked = E1[o[0]] if "best_row" in bugs else E1[0]  # the reference tests x(ind(1),:)
                if f1[0] < bestold and feasible(checked):
                    bestold, bestx = float(f1[0]), E1[0].copy()
            # ------------------------------------------------------------ CMAR
            if not ev.done and rng.random() < probs[1]:
                bounded = "cmar_unbounded" not in bugs or ev.nfev >= 0.5 * max_fes
                arz, arx, arxv = cmar_samples(h, ps2, cma.mean, cma.sigma, cma.BD, E2, lo, hi, bounded,
                                              "han_boun_upper" in bugs, rng.random() < 0.5)
                fs = ev(arxv)
                o = np.argsort(fs, kind="stable")
                fs, arxv, arx, arz = fs[o], arxv[o], arx[o], arz[o]
                if fs[0] < bestold and feasible(arxv[0]):
                    bestold, bestx = float(fs[0]), arxv[0].copy()
                cma.update(arx, arz, fs, it, E2[0].copy() if bounded else None, lo, hi, "han_boun_upper" in bugs)
                E2, f2 = arxv, fs
                if not cma.finite():
                    # The step size overflowed (or the state went NaN): the reference's eig fails
                    # on the non-finite C here, and kept as it is, CMAR would sample NaN points
                    # for the rest of the run. Re-seed it as the sharing step does.
                    cma = _reseed_cmar(rng, E1, f1, E2, f2, ps2, ev.nfev / max_fes)
            # ------------------------------------------------------------ LS2
            if (self.local_search and not ev.done and ev.nfev > self.ls_start * max_fes
                    and rng.random() < prob_ls):
                # fmincon 'sqp' with MaxFunEvals = ceil(0.02 MaxFES) and its default MaxIterations (400)
                res = local_search(ev, bestx, lo, hi, backend=self.ls_backend, method="SLSQP",
                                   max_evals=int(math.ceil(self.ls_budget * max_fes)), max_iter=400, tol=1e-6)
                if bestold - res.f > 0:
                    bestold, bestx = res.f, res.x.copy()
                    E1[-1], f1[-1] = bestx, bestold
                    o = np.argsort(f1, kind="stable")
                    E1, f1 = E1[o], f1[o]
                    E2 = np.repeat(E1[:1], ps2, axis=0)
                    cma = _CMAR(E2, ps2)
                    cma.sigma = 1e-5
                    f2 = np.full(ps2, f1[0])
                    prob_ls = 0.1
                else:
                    prob_ls = 0.01
            if reports:
                ev.report(bestx, bestold)
            it += 1
        return it
