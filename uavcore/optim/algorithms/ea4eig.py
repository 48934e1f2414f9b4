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

import math
from dataclasses import dataclass
from typing import ClassVar

import numba as nb
import numpy as np

from uavcore.fpmath import tan as fp_tan
from uavcore.optim.algorithms._bugs import check_bugs, resolve_bugs
from uavcore.optim.evaluator import Evaluator
from uavcore.optim.ops.archive import archive_truncate
from uavcore.optim.ops.bounds import zrcad, zrcad_rows
from uavcore.optim.ops.cma import CMAState, cma_consts, cma_paths, cma_sample_midpoint, eigen_due, purecmaes_update
from uavcore.optim.ops.crossover import binomial_rows, eig_crossover
from uavcore.optim.ops.indices import distinct_from, uniform_index
from uavcore.optim.ops.linalg import sym_eig, vecmat
from uavcore.optim.ops.memory import SuccessMemory, lehmer_mean, successes
from uavcore.optim.ops.parameters import cauchy, cauchy_f, cauchy_rows
from uavcore.optim.ops.population import initial_population
from uavcore.optim.ops.rng import generator_from_handle, generator_handle
from uavcore.optim.ops.schedules import lpsr_linear
from uavcore.optim.ops.selection import replace_worst, select_leq
from uavcore.optim.optimizer import Optimizer, check_option
from uavcore.optim.problems import BoxProblem
from uavcore.optim.registry import register

__all__ = ["BUGS", "EA4eig"]

@nb.njit(cache=True)
def eig_basis(P, order, nb_):
    """EA4eig's eigenbasis: eigenvectors (columns) of the sample covariance (``ddof = 1``) of
    the best ``nb_`` rows ``P[order[:nb_]]``, symmetrised; an empty ``(0, 0)`` array when the
    covariance is not finite (the generation then uses the ordinary crossover)."""
    d = P.shape[1]
    if d == 1:
        return np.ones((1, 1))
    m = np.zeros(d)
    for r in range(nb_):
        for k in range(d):
            m[k] += P[order[r], k]
    m /= nb_
    C = np.zeros((d, d))
    for r in range(nb_):
        x = P[order[r]]
        for a in range(d):
            da = x[a] - m[a]
            for b in range(a, d):
                C[a, b] += da * (x[b] - m[b])
    for a in range(d):
        for b in range(a, d):
            C[a, b] /= nb_ - 1
            C[b, a] = C[a, b]
            if not math.isfinite(C[a, b]):
                return np.empty((0, 0))
    _, B = sym_eig(C)
    return B


@nb.njit(cache=True)
def ea_cobide_trials(h, P, CBF, CBCR, B, lo, hi, modulo):
    """CoBiDE's trials: DE/rand/1 with the individual ``F`` (``r1, r2, r3`` distinct and
    ``!= i``), ``zrcad`` of the mutant, EA4eig's crossover with the individual CR (in the
    eigenbasis ``B`` unless empty), ``zrcad`` of the trial."""
    rng = generator_from_handle(h)
    n, d = P.shape
    V = np.empty_like(P)
    for i in range(n):
        r1 = distinct_from(rng, n, i, -1, -1, -1)
        r2 = distinct_from(rng, n, i, r1, -1, -1)
        r3 = distinct_from(rng, n, i, r1, r2, -1)
        for k in range(d):
            V[i, k] = zrcad(P[r1, k] + CBF[i] * (P[r2, k] - P[r3, k]), lo[k], hi[k], modulo)
    U = eig_crossover(rng, P, V, CBCR, B)
    zrcad_rows(U, lo, hi, modulo)
    return U


@nb.njit(cache=True)
def ea_cobide_select(h, P, fP, U, fU, CBF, CBCR):
    """CoBiDE's selection in place (ties replace) and new parameters for each failed
    individual: ``F ~ Cauchy(0.65 or 1, 0.1)`` redrawn while negative, capped at 1, ``CR ~
    Cauchy(0.1 or 0.95, 0.1)`` clipped to [0, 1] (each location w.p. 0.5). Returns the
    number of successes."""
    rng = generator_from_handle(h)
    failed = ~(fU <= fP)
    ns = select_leq(P, fP, U, fU)
    for i in range(P.shape[0]):
        if failed[i]:
            fl = 0.65 if rng.random() < 0.5 else 1.0
            crl = 0.1 if rng.random() < 0.5 else 0.95
            CBF[i] = cauchy_f(rng, fl, True)
            CBCR[i] = min(max(cauchy(rng.random(), crl), 0.0), 1.0)
    return ns


@nb.njit(cache=True)
def ea_ide_trials(h, P, CBCR, B, lo, hi, modulo, ps, stage2):
    """IDE's trials on the fitness-sorted ``P`` (see the EA4eig module docstring): ``o, r1,
    r2, r3`` distinct and ``!= i`` (``o = i`` in stage 1); an inferior ``r1`` (both ``o`` and
    ``r1`` beyond the superior ranks ``floor(ps N)``) redrawn among the first
    ``floor(ps N) - 1`` ranks; ``x_r3`` perturbed coordinate-wise w.p. ``0.1 ps``;
    ``Fo ~ N((o+1)/N, 0.1)`` redrawn into (0, 1]; the base is ``x_o`` or, in stage 2 w.p.
    0.5, the own vector; ``v = base + Fo (x_r1 - x_o) + Fo (x_r2 - x̃_r3)``. With an
    eigenbasis: EA4eig's eigen crossover with CoBiDE's CR and ``zrcad``; otherwise binomial
    crossover (forced ``jrand``) with ``CR ~ N((i+1)/N, 0.1)`` redrawn into [0, 1] and a
    random reset of out-of-box coordinates."""
    rng = generator_from_handle(h)
    n, d = P.shape
    high = int(math.floor(ps * n))
    pd = 0.1 * ps
    V = np.empty_like(P)
    for i in range(n):
        ro = distinct_from(rng, n, i, -1, -1, -1)
        r1 = distinct_from(rng, n, i, ro, -1, -1)
        r2 = distinct_from(rng, n, i, ro, r1, -1)
        r3 = distinct_from(rng, n, i, ro, r1, r2)
        o = ro if stage2 else i
        if o + 1 > high and r1 + 1 > high:
            r1 = uniform_index(rng.random(), high - 1) if high - 1 > 0 else 0
        mu = (o + 1) / n
        fo = mu + 0.1 * rng.standard_normal()
        while not (0.0 < fo <= 1.0):
            fo = mu + 0.1 * rng.standard_normal()
        base = i if (stage2 and rng.random() < 0.5) else o
        for k in range(d):
            x3 = P[r3, k]
            if rng.random() < pd:
                x3 = lo[k] + rng.random() * (hi[k] - lo[k])
            V[i, k] = P[base, k] + fo * (P[r1, k] - P[o, k]) + fo * (P[r2, k] - x3)
    if B.shape[0] != 0:
        U = eig_crossover(rng, P, V, CBCR, B)
        zrcad_rows(U, lo, hi, modulo)
        return U
    U = np.empty_like(P)
    for i in range(n):
        mu = (i + 1) / n
        cr = mu + 0.1 * rng.standard_normal()
        while not (0.0 <= cr <= 1.0):
            cr = mu + 0.1 * rng.standard_normal()
        jr = uniform_index(rng.random(), d)
        for k in range(d):
            u = V[i, k] if (k == jr or rng.random() < cr) else P[i, k]
            if u < lo[k] or u > hi[k]:
                u = lo[k] + rng.random() * (hi[k] - lo[k])
            U[i, k] = u
    return U


@nb.njit(cache=True)
def ea_jso_trials(h, P, A, order, M_F, M_CR, t, CBCR, B, lo, hi, modulo, eig_unbounded):
    """jSO's trials (see the EA4eig module docstring): a uniform memory slot; ``CR ~
    N(M_CR, √0.1)`` clipped to [0, 1] (0 for a terminal slot), floored at 0.7 before 25 % and
    0.6 before 50 % of the budget; ``F ~ Cauchy(M_F, 0.1)`` redrawn while ``<= 0``, capped at
    1, and at 0.7 before 60 %; weighted ``Fw = F·(0.7, 0.8 or 1.2)``; p-best among the best
    ``max(2, ceil((0.25 - 0.125 t) N))``; ``r1 != i`` from P, ``r2 != i, r1`` from P then the
    archive ``A``; ``v = x + Fw (x_pb - x) + F (x_r1 - a_r2)``; with an eigenbasis EA4eig's
    eigen crossover with CoBiDE's CR (``zrcad`` unless ``eig_unbounded``), else the crossover
    with CR and ``zrcad``. Returns ``(U, F, CR)``."""
    rng = generator_from_handle(h)
    n, d = P.shape
    na = A.shape[0]
    H = M_F.shape[0]
    F = np.empty(n)
    CR = np.empty(n)
    sq = math.sqrt(0.1)
    wf = 0.7 if t < 0.2 else (0.8 if t < 0.4 else 1.2)
    n_pb = min(max(2, int(math.ceil((0.25 - 0.125 * t) * n))), n)
    V = np.empty_like(P)
    for i in range(n):
        s = uniform_index(rng.random(), H)
        mcr = M_CR[s]
        cr = 0.0 if mcr == -1.0 else min(max(mcr + sq * rng.standard_normal(), 0.0), 1.0)
        if t < 0.25:
            cr = max(cr, 0.7)
        elif t < 0.5:
            cr = max(cr, 0.6)
        CR[i] = cr
        fi = cauchy_f(rng, M_F[s], False)
        if t < 0.6:
            fi = min(fi, 0.7)
        F[i] = fi
        pb = order[uniform_index(rng.random(), n_pb)]
        r1 = distinct_from(rng, n, i, -1, -1, -1)
        r2 = distinct_from(rng, n + na, i, r1, -1, -1)
        for k in range(d):
            a2 = P[r2, k] if r2 < n else A[r2 - n, k]
            V[i, k] = P[i, k] + wf * fi * (P[pb, k] - P[i, k]) + fi * (P[r1, k] - a2)
    if B.shape[0] != 0:
        U = eig_crossover(rng, P, V, CBCR, B)
        if not eig_unbounded:
            zrcad_rows(U, lo, hi, modulo)
    else:
        U = binomial_rows(rng, P, V, CR)
        zrcad_rows(U, lo, hi, modulo)
    return U, F, CR


@nb.njit(cache=True)
def ea_jso_select(h, P, fP, U, fU, F, CR, A, hA, nA, cap, M_F, M_CR, k, n_cycled):
    """jSO's bookkeeping in EA4eig, in place: the parents of strictly better children are
    appended to the archive ``A[:nA]`` (no duplicate check, as ``Archive.add(...,
    unique=False)``) and the archive is truncated at random to ``cap`` (order kept); the
    memory slot ``k`` gets jSO's blended weighted Lehmer means (``(old + mean) / 2``; CR
    terminal -1 when its maximum is 0 or the slot is terminal) and the pointer cycles over
    the first ``n_cycled`` slots (:class:`~uavcore.optim.ops.memory.SuccessMemory` with
    ``blend_with_old``); then every child that is not worse replaces its parent (ties
    replace). ``hA`` is scratch of the archive's size. Returns ``(nA, k, successes)``."""
    rng = generator_from_handle(h)
    sel, S_F, S_CR, W, m = successes(fP, fU, F, CR, P.shape[0])
    for q in range(m):  # the replaced parents join the archive (no duplicate check in jSO)
        A[nA] = P[sel[q]]
        nA += 1
    nA = archive_truncate(rng, A, hA, nA, cap)
    if m > 0:
        M_F[k] = 0.5 * (M_F[k] + lehmer_mean(S_F, W, m))
        if M_CR[k] == -1.0 or S_CR[:m].max() == 0.0:
            M_CR[k] = -1.0
        else:
            M_CR[k] = 0.5 * (M_CR[k] + lehmer_mean(S_CR, W, m))
        k = (k + 1) % max(1, min(n_cycled, M_F.shape[0]))
    return nA, k, select_leq(P, fP, U, fU)


BUGS: dict[str, str] = {
    "jso_eig_unbounded": "the jSO eigen-crossover branch applies no bound handling",
    "zrcad_modulo": "Kůdela's modulo zrcad (a 0 bound becomes -1 / 1 while reflecting: values outside the box)",
}


def _cma_update(cma: CMAState, X_best: np.ndarray, nfev: int) -> None:
    """``cma.update(X_best)`` with ``counteval = nfev`` (the reference's schedules use the
    global FES), through :func:`uavcore.optim.ops.cma.purecmaes_update` (the same update in one
    kernel: :meth:`CMAState.update` costs ~0.3 ms of NumPy/LAPACK calls per generation)."""
    cma.counteval = int(nfev)
    decompose = eigen_due(cma.counteval, cma.eigeneval, cma.lam, cma.c1, cma.cmu, cma.N)
    if decompose:
        cma.eigeneval = cma.counteval
    cma.mean, cma.sigma, ok = purecmaes_update(
        cma.mean, float(cma.sigma), cma_paths(cma), cma_consts(cma),
        np.ascontiguousarray(X_best), cma.weights, cma.mueff, float(cma.counteval), float(cma.lam), decompose)
    if decompose:
        cma.ok = bool(ok)


@register("EA4eig", family="CMA-hybrid", batchable=True,
          reference="Bujok & Kolenovský, CEC2022; Kůdela alg_EA4eig.m (early stop disabled)",
          summary="ensemble of CoBiDE, IDE, CMA-ES and jSO with eigen crossover",
          # revision 2: own eigensolver and fixed-order products (no BLAS/LAPACK), libm transcendentals
          revision=2)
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

    def _run(self, problem: BoxProblem, ev: Evaluator, rng: np.random.Generator) -> int:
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
            F = np.minimum(cauchy_rows(rng, Fl), 1.0)
            CR = np.clip(CRl + 0.1 * fp_tan(np.pi * (rng.random(k) - 0.5)), 0.0, 1.0)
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
        mem = SuccessMemory(5, 0.3, 0.8, n_cycled=4)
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
        # selection and bookkeeping (kernels above)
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
                ps = 0.1 + 0.9 * math.pow(10.0, 5.0 * (g_ide / gmax - 1.0))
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
                cma.mean = vecmat(cma.weights, P[: cma.mu])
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
                keep = np.sort(np.argsort(fP, kind="stable")[:plan], kind="stable")
                P, fP, CBF, CBCR, old_cma = P[keep], fP[keep], CBF[keep], CBCR[keep], old_cma[keep]
                N = plan
                cap = round(2.6 * N)
                nA = archive_truncate(rng, A, hA, nA, cap)
                cma.set_population_size(N)
        return nit
