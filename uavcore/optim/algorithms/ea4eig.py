"""EA4eig: cooperative ensemble of CoBiDE, IDE, CMA-ES and jSO (Bujok & Kolenovský, CEC2022).

Follows Kůdela's ``alg_EA4eig.m`` (his modified copy) for behaviour:

* one population, ``N = 100`` shrinking linearly to 10 over the budget;
* each generation one component is chosen by roulette on its success counts ``n_i``
  (``n0 = 2``; reset to ``n0`` when some probability falls below ``δ = 1/20``); each
  success of the chosen component adds one to its count;
* eigen crossover w.p. 0.4 per generation (CoBiDE, IDE, jSO): binomial crossover in the
  eigenbasis of the covariance of the best 50 % of P, with CoBiDE's per-individual CR;
* CoBiDE: DE/rand/1/bin, F ~ Cauchy(0.65 or 1, 0.1), CR ~ Cauchy(0.1 or 0.95, 0.1),
  regenerated only for individuals that failed; mirror repair (``zrcad``) of mutant and
  trial; ties replace;
* IDE: rank-dependent F and CR, superior set of ratio ``0.1 + 0.9·10^(5(g/gmax - 1))``,
  perturbation of r3 with probability ``0.1·ps``, two stages (switch when the success rate
  stays <= 0.1 for ``gmax/10`` IDE generations, at the latest at ``gmax/2``), random
  reset of out-of-bounds coordinates; ties replace;
* CMA-ES (Hansen's purecmaes, ``λ = N``, ``σ0 = (b1 - a1)/2`` of the first coordinate):
  mean re-derived from the best μ of P, samples repaired by the midpoint with the
  previous CMA generation's k-th sample, each sample that beats the worst of P replaces
  it (batch evaluated, then replaced sequentially);
* jSO: H = 5 (0.3/0.8, last slot fixed at 0.9/0.9), CR ~ N(M_CR, √0.1) with floors,
  F ~ Cauchy(M_F, 0.1) capped at 0.7 for the first 60 %, weighted F, p 0.25 -> 0.125,
  archive 2.6·N, ties replace (success for the memory only if strictly better).

The original's CMA-triggered termination (``PopFit(1) <= 1e-6 or cond(C) > 1e14``) is
disabled as in the study's copy; ``early_stop=True`` enables it. Reference bug flag
(``faithful_bugs``): ``"jso_eig_unbounded"`` - the jSO eigen-crossover branch applies no
bound handling (the default mirrors it, like the binomial branch); ``"zrcad_modulo"`` -
Kůdela's modulo rewrite of ``zrcad``, which on a box with a 0 bound returns points outside
(the default is the original repeated reflection).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from uavcore.optim._pop_kernels import archive_truncate, generator_handle
from uavcore.optim.algorithms._bugs import check_bugs, resolve_bugs
from uavcore.optim.algorithms._fast_ops import (
    cma_sample_midpoint,
    ea_cobide_select,
    ea_cobide_trials,
    ea_ide_trials,
    ea_jso_select,
    ea_jso_trials,
    eig_basis,
    purecmaes_update,
    replace_worst,
    select_leq,
)
from uavcore.optim.common import (
    CMAState,
    SuccessMemory,
    initial_population,
    lpsr_linear,
)
from uavcore.optim.evaluator import Evaluator
from uavcore.optim.optimizer import Optimizer, check_option
from uavcore.optim.problems import BoxProblem
from uavcore.optim.registry import register

__all__ = ["EA4eig", "BUGS", "mirror", "zrcad_kudela"]

BUGS: dict[str, str] = {
    "jso_eig_unbounded": "the jSO eigen-crossover branch applies no bound handling",
    "zrcad_modulo": "Kůdela's modulo zrcad (a 0 bound becomes -1 / 1 while reflecting: values outside the box)",
}


def mirror(X: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Repeated reflection into the box (the original ``zrcad``, computed in closed form)."""
    w = upper - lower
    t = np.mod(X - lower, 2.0 * w)
    return lower + np.where(t <= w, t, 2.0 * w - t)


def zrcad_kudela(X: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Kůdela's modulo ``zrcad`` (the ``zrcad_modulo`` bug): a coordinate above ``b`` first
    becomes ``mod(y, 1.5 b) + 1.5 b`` (below ``a``: ``mod(y, 1.5 a) + 1.5 a``), then it is
    reflected repeatedly at bounds in which a zero bound is replaced by ``-1`` (lower) or
    ``1`` (upper), so on a box with a 0 bound (the UAV r) it can return values outside."""
    Y = np.array(X, dtype=np.float64, copy=True)
    a = np.broadcast_to(lower, Y.shape)
    b = np.broadcast_to(upper, Y.shape)
    a2 = np.where(a == 0, -1.0, a)
    b2 = np.where(b == 0, 1.0, b)
    hi, lo = Y > b, Y < a
    with np.errstate(invalid="ignore", divide="ignore"):
        mb = np.where(b != 0, np.mod(Y, 1.5 * b) + 1.5 * b, Y)
        ma = np.where(a != 0, np.mod(Y, 1.5 * a) + 1.5 * a, Y)
    Y[hi] = mb[hi]
    Y[lo] = ma[lo]
    touched = hi | lo
    for _ in range(1000):
        up = touched & (Y > b2)
        dn = touched & (Y < a2)
        if not (up.any() or dn.any()):
            break
        Y[up] = (2 * b2 - Y)[up]
        Y[dn] = (2 * a2 - Y)[dn]
    return Y


def _cauchy_pos(rng: np.random.Generator, loc: np.ndarray, scale: float) -> np.ndarray:
    out = loc + scale * np.tan(np.pi * (rng.random(loc.size) - 0.5))
    for _ in range(10_000):
        bad = out < 0
        if not bad.any():
            break
        out[bad] = loc[bad] + scale * np.tan(np.pi * (rng.random(int(bad.sum())) - 0.5))
    return out


def _cma_update(cma: CMAState, X_best: np.ndarray, nfev: int) -> None:
    """``cma.update(X_best)`` with ``counteval = nfev`` (the reference's schedules use the
    global FES), through :func:`._fast_ops.purecmaes_update` (the same update in one
    kernel: :meth:`CMAState.update` costs ~0.3 ms of NumPy/LAPACK calls per generation)."""
    cma.counteval = int(nfev)
    decompose = cma.counteval - cma.eigeneval > cma.lam / (cma.c1 + cma.cmu) / cma.N / 10.0
    if decompose:
        cma.eigeneval = cma.counteval
    cma.mean, cma.sigma, ok = purecmaes_update(
        cma.mean, cma.ps, cma.pc, cma.C, cma.B, cma.D, cma.invsqrtC, np.ascontiguousarray(X_best), cma.weights,
        float(cma.sigma), cma.cs, cma.cc, cma.c1, cma.cmu, cma.damps, cma.mueff, cma.chiN, float(cma.counteval),
        float(cma.lam), decompose)
    if decompose:
        cma.ok = bool(ok)


@register("EA4eig", family="CMA-hybrid", batchable=True,
          reference="Bujok & Kolenovský, CEC2022; Kůdela alg_EA4eig.m (early stop disabled)",
          summary="ensemble of CoBiDE, IDE, CMA-ES and jSO with eigen crossover")
@dataclass(frozen=True, kw_only=True)
class EA4eig(Optimizer):
    """EA4eig: four cooperating components chosen by success-based roulette.

    Attributes:
        pop_size: initial N (100); min_pop_size: final N (10).
        p_eig: probability of eigen crossover per generation (0.4).
        eig_ratio: share of the best individuals for the eigenbasis (0.5).
        early_stop: enable the original's CMA-triggered termination (off in the study).
        faithful_bugs: ``False``, ``True`` or a tuple of :data:`BUGS` names.
    """

    warm_start: ClassVar[str] = "population"

    pop_size: int = 100
    min_pop_size: int = 10
    p_eig: float = 0.4
    eig_ratio: float = 0.5
    early_stop: bool = False
    faithful_bugs: bool | tuple[str, ...] = False

    def _validate(self) -> None:
        check_option(self.min_pop_size >= 6, f"EA4eig: min_pop_size must be >= 6, got {self.min_pop_size}")
        check_option(self.pop_size >= self.min_pop_size,
                     f"EA4eig: pop_size must be >= min_pop_size ({self.min_pop_size}), got {self.pop_size}")
        check_option(0.0 <= self.p_eig <= 1.0, f"EA4eig: p_eig must be in [0, 1], got {self.p_eig}")
        check_option(0.0 < self.eig_ratio <= 1.0, f"EA4eig: eig_ratio must be in (0, 1], got {self.eig_ratio}")
        check_bugs(self.faithful_bugs, BUGS, "EA4eig")

    def _run(self, problem: BoxProblem, ev: Evaluator, rng: np.random.Generator) -> int:  # noqa: C901
        lo, hi, D = problem.lower, problem.upper, problem.dim
        bugs = resolve_bugs(self.faithful_bugs, BUGS)
        N = n_max = int(self.pop_size)
        max_nfes = ev.budget
        P = initial_population(ev, rng, N, lo, hi)
        fP = ev(P)
        n0 = 2.0
        succ = np.full(4, n0)
        delta = 1.0 / (5 * 4)
        # CoBiDE parameters (per individual, kept while successful)
        def cobide_params(k: int) -> tuple[np.ndarray, np.ndarray]:
            Fl = np.where(rng.random(k) < 0.5, 0.65, 1.0)
            CRl = np.where(rng.random(k) < 0.5, 0.1, 0.95)
            F = np.minimum(_cauchy_pos(rng, Fl, 0.1), 1.0)
            CR = np.clip(CRl + 0.1 * np.tan(np.pi * (rng.random(k) - 0.5)), 0.0, 1.0)
            return F, CR
        CBF, CBCR = cobide_params(N)
        # IDE state
        gmax = max(round(max_nfes / n_max), 1)
        g_ide = 0
        gt = gmax // 2
        low_sr = 0
        T = max(gmax / 10.0, 1.0)
        # CMA-ES state
        sigma0 = float(hi[0] - lo[0]) / 2.0
        order = np.argsort(fP, kind="stable")
        cma = CMAState(np.mean(P[order[: max(N // 2, 1)]], axis=0), sigma0, N)
        old_cma = np.repeat(cma.mean[None, :], N, axis=0)
        # jSO state
        mem = SuccessMemory(5, 0.3, 0.8, terminal_cr=True, n_cycled=4, blend_with_old=True)
        mem.M_F[-1] = mem.M_CR[-1] = 0.9
        cap = round(2.6 * N)  # jSO's archive rows A[:nA], room for one generation's additions
        A, hA, nA = np.empty((cap + N, D)), np.empty(cap + N, dtype=np.uint64), 0
        lo = np.ascontiguousarray(lo, dtype=np.float64)
        hi = np.ascontiguousarray(hi, dtype=np.float64)
        zmod = "zrcad_modulo" in bugs
        jso_unbounded = "jso_eig_unbounded" in bugs
        no_basis = np.empty((0, 0))
        h = generator_handle(rng)  # the kernels draw from rng through this handle
        succ = [n0] * 4
        nit = 1
        # per generation: one Numba kernel builds the chosen component's trials (operators,
        # crossover in the coordinates or the eigenbasis, bound handling), one does the
        # selection and bookkeeping; see _fast_ops
        while not ev.done:
            nit += 1
            tot = succ[0] + succ[1] + succ[2] + succ[3]
            if min(succ) / tot < delta:
                succ = [n0] * 4
                tot = 4 * n0
            u, k, c = rng.random(), 0, 0.0
            for j in range(3):  # searchsorted(cumsum(p), u, side="right"), at most 3
                c += succ[j] / tot
                if c <= u:
                    k = j + 1
            order = np.argsort(fP, kind="stable")
            B = no_basis
            if k != 2 and rng.random() < self.p_eig:
                B = eig_basis(P, order, max(int(round(self.eig_ratio * N)), 2))
            n_succ = 0
            if k == 0:  # CoBiDE
                U = ea_cobide_trials(h, P, CBF, CBCR, B, lo, hi, zmod)
                fU = ev(U)
                n_succ = ea_cobide_select(h, P, fP, U, fU, CBF, CBCR)
            elif k == 1:  # IDE (on the sorted population; CoBiDE's parameters follow the sort)
                P, fP, CBF, CBCR = P[order], fP[order], CBF[order], CBCR[order]
                ps = 0.1 + 0.9 * 10.0 ** (5.0 * (g_ide / gmax - 1.0))
                U = ea_ide_trials(h, P, CBCR, B, lo, hi, zmod, ps, g_ide > gt)
                fU = ev(U)
                n_succ = select_leq(P, fP, U, fU)
                if g_ide < gt:  # stage 1: switch after T generations without any success
                    low_sr = low_sr + 1 if n_succ == 0 else 0
                    if low_sr >= T:
                        gt = g_ide
                g_ide += 1
            elif k == 2:  # CMA-ES (on the sorted population)
                P, fP, CBF, CBCR = P[order], fP[order], CBF[order], CBCR[order]
                cma.mean = cma.weights @ P[: cma.mu]
                if not (1e-300 <= cma.sigma <= 1e300):
                    cma.sigma = sigma0
                S = cma_sample_midpoint(h, N, cma.mean, cma.sigma, cma.B, cma.D, old_cma, lo, hi)
                fS = ev(S)
                old_cma = S
                n_succ = replace_worst(P, fP, S, fS)
                so = np.argsort(fS, kind="stable")
                if np.isfinite(fS[so[: cma.mu]]).all():
                    _cma_update(cma, S[so[: cma.mu]], ev.nfev)  # schedules on the global FES
                if self.early_stop and (float(np.min(fP)) <= 1e-6 or (cma.D.max() > 1e7 * cma.D.min())):
                    ev.converged()
                    break
            else:  # jSO
                U, F, CR = ea_jso_trials(h, P, A[:nA], order, mem.M_F, mem.M_CR, ev.nfev / max_nfes, CBCR, B,
                                         lo, hi, zmod, jso_unbounded)
                fU = ev(U)
                # archive (no duplicate check), memory and replacement (ties replace) in place
                nA, mem.k, n_succ = ea_jso_select(h, P, fP, U, fU, F, CR, A, hA, nA, cap, mem.M_F, mem.M_CR, mem.k,
                                                  mem.n_cycled)
            succ[k] += n_succ
            # linear population-size reduction
            plan = max(lpsr_linear(ev.nfev, max_nfes, n_max, self.min_pop_size), self.min_pop_size)
            if N > plan:
                keep = np.sort(np.argsort(fP, kind="stable")[:plan])
                P, fP, CBF, CBCR, old_cma = P[keep], fP[keep], CBF[keep], CBCR[keep], old_cma[keep]
                N = plan
                cap = round(2.6 * N)
                nA = archive_truncate(rng, A, hA, nA, cap)
                cma.set_population_size(N)
        return nit
