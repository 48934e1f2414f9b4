"""APGSK-IMODE: hybrid of adaptive-parameter GSK and IMODE (Mohamed et al., CEC2021).

Follows Kůdela's ``alg_APGSK_IMODE.m`` for behaviour:

* ``NP = 30·D`` split into IMODE (``PS1 = floor(3·NP/4)``, min 4: the rows the reference's
  ``1:NP - NP/4`` selects) and APGSK (the rest, min 12), each with linear population-size
  reduction;
* cycles of ``CS = 50`` generations: both run for CS generations, then the one with the
  better best runs alone for CS - 1 more (a tie: each w.p. 0.5); then they share (IMODE
  better: its best overwrites APGSK's last row, which is then sorted; otherwise APGSK's
  row 1 goes into IMODE's worst if it lies inside the box) and the cycle restarts at 1;
* IMODE: success-history memory (``H = 15·D``, 0.5; an unsuccessful generation writes
  0.2/0.2 without advancing), CRs sorted and given to the fitness-sorted population,
  three operators (current-to-φbest/1 with archive, φ = 25 %; the same without archive;
  ``F·x_r1 + F·(x_φ - x_r3)`` with φ = 50 %) with adaptive probabilities, binomial
  crossover w.p. 0.3 else (non-cyclic) exponential, ``han_boun`` bound handling (method
  drawn per call), strict selection, archive 1.4·PS1 (PS1 after a reduction);
* APGSK: AGSK's (KF, KR) pairs and KW adaptation, one junior-dimension count per
  generation (``round(D(1-t)^0.5)`` if ``U > t`` else ``round(D(1-t)^2)``), senior split
  10/80/10, midpoint repair with the true bounds.

Reference bugs (reproduced with ``faithful_bugs``, see :data:`BUGS`): the ±100 box of
``han_boun`` and of the sharing check, ``han_boun``'s upper-bound formula, the always-empty
IMODE archive (``archive.Pop`` vs ``archive.pop``), ``KF = -0.1`` of APGSK's ``KF_poool``
rule, and the sharing of APGSK's row 1 instead of its best.

What the run reports: ``report="best"`` (default) reports nothing of its own (the result is
the evaluator's best); ``report="population"`` reports the reference's ``minima`` /
``xatmin``: the minimum of both sub-populations at the end of each whole iteration
(``alg_APGSK_IMODE.m`` l. 219-234). The iteration in which the budget runs out returns
before that update (the ``return`` after the IMODE step, the ``break`` after the APGSK step),
so its generation never enters the reported value. With ``cec_box`` the populations hold
points outside the problem's box, and so may the report.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numba as nb
import numpy as np

from uavcore.optim.algorithms._bugs import check_bugs, resolve_bugs
from uavcore.optim.evaluator import Evaluator
from uavcore.optim.ops.archive import archive_add, archive_truncate
from uavcore.optim.ops.bounds import han_boun, repair_box
from uavcore.optim.ops.gsk import KF_POOL, KR_POOL, KW_INIT, gsk_select, gsk_trials
from uavcore.optim.ops.indices import distinct_from, uniform_index
from uavcore.optim.ops.memory import SuccessMemory, memory_update, successes
from uavcore.optim.ops.parameters import cauchy_f, op_probs
from uavcore.optim.ops.population import initial_population, uniform_population
from uavcore.optim.ops.rng import generator_from_handle, generator_handle
from uavcore.optim.ops.schedules import lpsr_linear
from uavcore.optim.ops.selection import replace_rows
from uavcore.optim.optimizer import Optimizer, check_option
from uavcore.optim.problems import BoxProblem
from uavcore.optim.registry import register

__all__ = ["APGSKIMODE", "BUGS", "REPORTS"]

REPORTS = ("best", "population")
"""Values of the ``report`` option: the evaluator's best, or the reference's population minimum."""

@nb.njit(cache=True)
def imode_trials(h, X, A, M_F, M_CR, probs, blo, bhi, upper_bug):
    """IMODE's trial vectors of the (fitness-sorted) population, as
    ``APGSKIMODE._imode_step`` of the reference: parameters, operators, ``han_boun`` and the
    crossover in one pass.

    * per row a uniform memory slot ``s``; ``F ~ Cauchy(M_F[s], 0.1)`` redrawn while
      ``<= 0`` and capped at 1 (:func:`~uavcore.optim.ops.parameters.cauchy_f`); ``CR ~
      N(M_CR[s], 0.1)`` clipped to [0, 1], 0 for a terminal slot (-1)
      (as the oracle ``sample_normal_cr``); the CRs are sorted ascending and
      given to the sorted rows;
    * operator by IMODE's roulette on ``probs``: 0 current-to-φbest/1 with the
      archive ``x + F (x_φ25 - x + x_r1 - a_r2)``, 1 the same without archive (``x_r3``),
      2 ``F x_r1 + F (x_φ50 - x_r3)``; ``r1 != i`` from P, ``r2 != i, r1`` from P then the
      archive ``A``, ``r3 != i, r1, r2`` from P (redrawn until distinct); φ25 / φ50
      uniform among the best ``max(round(0.25 NP), 1)`` / ``max(round(0.5 NP), 2)``;
    * :func:`~uavcore.optim.ops.bounds.han_boun` against ``blo``, ``bhi`` with the method drawn once per call
      (method 3: one uniform per call; ``upper_bug``: method 2 reflects upper violations
      with ``2 x_L - x``);
    * w.p. 0.3 binomial crossover (forced ``jrand``), else the non-cyclic exponential
      crossover (``exponential_crossover`` of the references).

    Returns:
        ``(U [NP, D], F [NP], CR [NP], ops [NP])``.
    """
    rng = generator_from_handle(h)
    n, d = X.shape
    na = n + A.shape[0]
    H = M_F.shape[0]
    F = np.empty(n)
    CR = np.empty(n)
    ops = np.empty(n, dtype=np.int64)
    for i in range(n):
        s = uniform_index(rng.random(), H)
        F[i] = cauchy_f(rng, M_F[s], False)
        mcr = M_CR[s]
        CR[i] = 0.0 if mcr == -1.0 else min(max(mcr + 0.1 * rng.standard_normal(), 0.0), 1.0)
    CR.sort()
    n_ops = probs.shape[0]
    for i in range(n):
        u = rng.random()
        c = 0.0
        op = 0
        for q in range(n_ops - 1):  # searchsorted(cumsum(probs[:-1]), u, side="left")
            c += probs[q]
            if c < u:
                op = q + 1
        ops[i] = op
    n25 = max(int(math.floor(0.25 * n + 0.5)), 1)
    n50 = max(int(math.floor(0.5 * n + 0.5)), 2)
    method = 1 + uniform_index(rng.random(), 3)
    u3 = rng.random() if method == 3 else 0.0
    binomial = rng.random() < 0.3
    U = np.empty_like(X)
    v = np.empty(d)
    for i in range(n):
        r1 = distinct_from(rng, n, i, -1, -1, -1)
        r2 = distinct_from(rng, na, i, r1, -1, -1)
        r3 = distinct_from(rng, n, i, r1, r2, -1)
        Fi = F[i]
        op = ops[i]
        if op == 0:
            pb = uniform_index(rng.random(), n25)
            for k in range(d):
                a2 = X[r2, k] if r2 < n else A[r2 - n, k]
                v[k] = X[i, k] + Fi * (X[pb, k] - X[i, k] + X[r1, k] - a2)
        elif op == 1:
            pb = uniform_index(rng.random(), n25)
            for k in range(d):
                v[k] = X[i, k] + Fi * (X[pb, k] - X[i, k] + X[r1, k] - X[r3, k])
        else:
            pb = uniform_index(rng.random(), n50)
            for k in range(d):
                v[k] = Fi * X[r1, k] + Fi * (X[pb, k] - X[r3, k])
        for k in range(d):
            v[k] = han_boun(v[k], X[i, k], blo[k], bhi[k], method, u3, upper_bug)
        cr = CR[i]
        if binomial:
            jr = uniform_index(rng.random(), d)
            for k in range(d):
                U[i, k] = v[k] if (k == jr or rng.random() < cr) else X[i, k]
        else:
            length = 1
            while length < d and rng.random() < cr:
                length += 1
            start = uniform_index(rng.random(), d)
            for k in range(d):
                U[i, k] = v[k] if start <= k < start + length else X[i, k]
    return U, F, CR, ops


@nb.njit(cache=True)
def imode_select(h, X, f, U, fu, F, CR, A, hA, nA, cap, M_F, M_CR, k, use_archive):
    """IMODE's bookkeeping after the evaluation, in place: the parents replaced by strictly
    better children go to the archive ``A[:nA]`` (hashes ``hA``; exact duplicates dropped,
    random truncation to ``cap``, :func:`~uavcore.optim.ops.archive.archive_add`) when
    ``use_archive``; the memory slot ``k`` gets the weighted Lehmer means of the successful
    F and CR (:func:`~uavcore.optim.ops.memory.memory_update`, SHADE's terminal CR), or
    0.2 / 0.2 without advancing when nothing improved; then the replacement (ties keep the
    parent). Returns ``(nA, k)``."""
    rng = generator_from_handle(h)
    sel, S_F, S_CR, W, m = successes(f, fu, F, CR, X.shape[0])
    if m > 0:
        if use_archive and cap > 0:
            nA = archive_add(rng, A, hA, nA, cap, X, sel, m)
        k = memory_update(M_F, M_CR, k, S_F, S_CR, W, m)
    else:
        M_F[k] = 0.2
        M_CR[k] = 0.2
    replace_rows(X, f, U, fu, sel, m)
    return nA, k


_NO_K = np.empty(0)  # APGSK passes one junior-dimension count, not AGSK's knowledge rates

BUGS: dict[str, str] = {
    "cec_box": "han_boun and the sharing feasibility check use the CEC box [-100, 100]^D",
    "han_boun_upper": "han_boun method 2 reflects upper violations with 2*x_L - x",
    "empty_archive": "the IMODE archive is written to archive.Pop but read from archive.pop (always empty)",
    "kf_minus": "APGSK: after 10 % of the budget KF = -0.1 unless rand >= 0.1 and nfes > 0.5 MaxFES",
    "share_row1": "APGSK shares its row 1 (APGSK never sorts) instead of its best",
}


@dataclass
class _Imode:
    """IMODE's state: population (sorted), memory, archive rows ``A[:nA]`` (row hashes ``hA``,
    capacity ``cap``; the buffer has room for a generation's additions), operator
    probabilities, the initial size and the run's generator handle."""

    X: np.ndarray
    f: np.ndarray
    mem: SuccessMemory
    A: np.ndarray
    hA: np.ndarray
    nA: int
    cap: int
    probs: np.ndarray
    n_max: int
    h: np.ndarray


@register("APGSK-IMODE", family="GSK", batchable=True,
          reference="Mohamed et al., CEC2021; Kůdela alg_APGSK_IMODE.m",
          summary="hybrid of adaptive-parameter GSK and IMODE with cyclic sub-population scheduling")
@dataclass(frozen=True, kw_only=True)
class APGSKIMODE(Optimizer):
    """APGSK-IMODE: two sub-populations (IMODE and APGSK) scheduled in cycles.

    Attributes:
        pop_factor: ``NP = pop_factor·D`` (30).
        cycle: generations per phase ``CS`` (50).
        memory_factor: IMODE memory size ``H = memory_factor·D`` (15).
        archive_rate: initial IMODE archive capacity / PS1 (1.4; PS1 after the first reduction).
        faithful_bugs: ``False`` (true bounds, default), ``True`` (all of :data:`BUGS`) or a
            tuple of bug names.
        report: ``"best"`` (the evaluator's best, default) or ``"population"`` (the reference's
            reported population minimum, see the module docstring).
    """

    warm_start: ClassVar[str] = "population"

    pop_factor: int = 30
    cycle: int = 50
    memory_factor: int = 15
    archive_rate: float = 1.4
    faithful_bugs: bool | tuple[str, ...] = False
    report: str = "best"

    def _validate(self) -> None:
        check_option(self.report in REPORTS,
                     f"APGSK-IMODE: report must be one of {', '.join(REPORTS)}, got {self.report!r}")
        check_option(self.pop_factor >= 1, f"APGSK-IMODE: pop_factor must be >= 1, got {self.pop_factor}")
        check_option(self.cycle >= 1, f"APGSK-IMODE: cycle must be >= 1, got {self.cycle}")
        check_option(self.memory_factor >= 1, f"APGSK-IMODE: memory_factor must be >= 1, got {self.memory_factor}")
        check_option(self.archive_rate >= 0, f"APGSK-IMODE: archive_rate must be >= 0, got {self.archive_rate}")
        check_bugs(self.faithful_bugs, BUGS, "APGSK-IMODE")

    def _run(self, problem: BoxProblem, ev: Evaluator, rng: np.random.Generator) -> int:
        D = problem.dim
        lo = np.ascontiguousarray(problem.lower, dtype=np.float64)
        hi = np.ascontiguousarray(problem.upper, dtype=np.float64)
        bugs = resolve_bugs(self.faithful_bugs, BUGS)
        blo, bhi = repair_box(lo, hi, "cec_box" in bugs)
        NP = self.pop_factor * D
        ps1 = max(int(np.floor(0.75 * NP)), 4)  # MATLAB rows 1:NP-NP/4 of the initial population
        ps2 = max(NP - ps1, 12)
        max_nfes = ev.budget
        X1 = initial_population(ev, rng, ps1, lo, hi)
        X2 = uniform_population(rng, ps2, lo, hi)
        f1 = ev(X1)
        f2 = ev(X2)
        o = np.argsort(f1, kind="stable")
        cap = round(self.archive_rate * ps1)
        im = _Imode(X1[o], f1[o], SuccessMemory(self.memory_factor * D, 0.5, 0.5), np.empty((cap + ps1, D)),
                    np.empty(cap + ps1, dtype=np.uint64), 0, cap, np.full(3, 1.0 / 3.0), ps1, generator_handle(rng))
        kw = KW_INIT.copy()
        reports = self.report == "population"
        if reports:
            self._report(ev, im.X, im.f, X2, f2)
        cy, better = 0, -1
        probs = (1.0, 1.0)
        nit = 1
        while not ev.done:
            cy += 1
            if cy == self.cycle + 1:
                q1, q2 = float(np.min(im.f)), float(np.min(f2))
                better = 0 if q1 < q2 else (1 if q2 < q1 else -1)
                probs = (1.0, 0.0) if better == 0 else ((0.0, 1.0) if better == 1 else (0.5, 0.5))
            elif cy == 2 * self.cycle:
                if better == 0:
                    X2[-1] = im.X[0]
                    f2[-1] = im.f[0]
                    o = np.argsort(f2, kind="stable")
                    X2, f2 = X2[o], f2[o]
                elif better == 1:
                    j = 0 if "share_row1" in bugs else int(np.argmin(f2))
                    inside = (np.all(X2[j] > blo) and np.all(X2[j] < bhi)) if "cec_box" in bugs else True
                    if inside:
                        im.X[-1] = X2[j]
                        im.f[-1] = f2[j]
                        o = np.argsort(im.f, kind="stable")
                        im.X, im.f = im.X[o], im.f[o]
                cy, probs, better = 1, (1.0, 1.0), -1
            if rng.random() <= probs[0]:
                self._imode_step(rng, im, ev, lo, hi, blo, bhi, bugs, max_nfes)
            if not ev.done and rng.random() < probs[1]:
                X2, f2, kw = self._apgsk_step(rng, X2, f2, kw, ev, lo, hi, bugs, max_nfes, ps2)
            if reports and ev.nfev < max_nfes:  # the reference leaves before this when the budget is spent
                self._report(ev, im.X, im.f, X2, f2)
            nit += 1
        return nit

    @staticmethod
    def _report(ev: Evaluator, X1: np.ndarray, f1: np.ndarray, X2: np.ndarray, f2: np.ndarray) -> None:
        """Report the minimum of ``[f1; f2]`` and its row (the first on ties, MATLAB's ``min``)."""
        i1, i2 = int(np.argmin(f1)), int(np.argmin(f2))
        if f2[i2] < f1[i1]:
            ev.report(X2[i2], f2[i2])
        else:
            ev.report(X1[i1], f1[i1])

    def _imode_step(self, rng: np.random.Generator, im: _Imode, ev: Evaluator, lo: np.ndarray, hi: np.ndarray,
                    blo: np.ndarray, bhi: np.ndarray, bugs: frozenset[str], max_nfes: int) -> None:
        X, f = im.X, im.f  # sorted by f
        n = X.shape[0]
        use_arch = "empty_archive" not in bugs
        # parameters, operators, han_boun and crossover in one kernel (imode_trials above)
        U, F, CR, ops = imode_trials(im.h, X, im.A[: im.nA], im.mem.M_F, im.mem.M_CR, im.probs, blo, bhi,
                                     "han_boun_upper" in bugs)
        fu = ev(U)
        im.probs = op_probs(im.probs, ops, f, fu)
        # archive, memory and replacement (X, f in place)
        im.nA, im.mem.k = imode_select(im.h, X, f, U, fu, F, CR, im.A, im.hA, im.nA, im.cap, im.mem.M_F,
                                       im.mem.M_CR, im.mem.k, use_arch)
        plan = max(lpsr_linear(ev.nfev, max_nfes, im.n_max, 4), 4)
        o = np.argsort(f, kind="stable")[: min(plan, n)]
        im.X, im.f = X[o], f[o]
        if len(o) < n:  # the reference sets archive.NP = PS1 after a reduction
            im.cap = len(o)
            im.nA = archive_truncate(rng, im.A, im.hA, im.nA, im.cap)

    def _apgsk_step(self, rng: np.random.Generator, X: np.ndarray, f: np.ndarray, kw: np.ndarray, ev: Evaluator,
                    lo: np.ndarray, hi: np.ndarray, bugs: frozenset[str], max_nfes: int,
                    n_max: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n, D = X.shape
        t = ev.nfev / max_nfes
        dj = round(D * (1.0 - t) ** 0.5) if rng.random() > t else round(D * (1.0 - t) ** 2)
        kf = math.nan  # the pairs' KF
        if "kf_minus" in bugs and ev.nfev >= 0.1 * max_nfes and not (rng.random() >= 0.1 and ev.nfev > 0.5 * max_nfes):
            kf = -0.1  # one draw per generation, as the reference's KF_poool branch
        # pairs, partners, trials, repair and masks in one kernel; kw adapts in place
        U, pair = gsk_trials(rng.random((n, D + 5)), X, f, _NO_K, t, float(dj), kw, KF_POOL, KR_POOL, kf,
                             lo, hi, 0.1, 0.1)
        fu = ev(U)
        gsk_select(X, f, U, fu, pair, kw, ev.nfev >= 0.1 * max_nfes)
        plan = max(lpsr_linear(ev.nfev, max_nfes, n_max, 12), 12)
        if n > plan:
            keep = np.sort(np.argsort(f, kind="stable")[:plan], kind="stable")
            X, f = X[keep], f[keep]
        return X, f, kw
