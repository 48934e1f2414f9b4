"""I-DTC-GL: DIRECT with 1-D trisection and two-step Pareto selection.

Follows DIRECTGO v1.1 ``I_DTC_GL.m`` (Stripinis & Paulavičius 2022, MIT) for behaviour:

* the box is mapped to the unit cube; the first point is its centre;
* a selected rectangle is trisected along ONE longest side, giving two new centres
  ``c +- 3^-(k+1) e_j`` (``k`` = divisions of side ``j`` so far); the parent keeps its
  centre as the middle third;
* tie-break among longest sides (``tie_break="least_divided"``, DIRECTGO's ``VAL.minas``
  rule): the coordinate divided least often in the whole run, first index on ties;
  ``tie_break="first"`` is the 2018 ``dDirect_GL`` rule Kůdela's ``alg_I_DTC_GL.m`` runs
  (first longest coordinate);
* size = ``0.5 * ||3^-L||``; every rectangle of a size group has the same size;
* selection ("GL"): step 1 keeps, per size, the min-cost rectangle (ties: the newest) if
  its cost is strictly below that of every larger rectangle (a Pareto front of
  (size, f), no epsilon, no hull); step 2 does the same with the cost replaced by the
  Euclidean distance of the centre to the best centre; the union is divided;
* all new centres of one iteration are evaluated as one batch through the evaluator
  (the last batch may be truncated by the budget: those points keep ``f = inf``).

Cost per iteration is O(N) (one pass per selection step over the N rectangles, in
Numba) plus O(N·D) when the best centre moves (distances are recomputed); memory is
about ``N·D·9`` bytes (float64 centres + uint8 levels) for N evaluations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from uavcore.optim.algorithms._direct import empty_rows, grow, initial_rows, sq_dist_rows, trisect
from uavcore.optim.evaluator import Evaluator
from uavcore.optim.optimizer import Optimizer, check_option
from uavcore.optim.problems import BoxProblem
from uavcore.optim.registry import register

__all__ = ["IDTCGL", "pareto_front_groups", "two_step_selection"]


def pareto_front_groups(idx: np.ndarray, val: np.ndarray) -> list[int]:
    """Indices ``idx[t]`` of the groups on the (size, value) Pareto front.

    Groups are ordered from the largest size (``t = 0``) to the smallest; a group is kept
    iff its minimum is strictly below the minima of all larger groups.
    """
    out: list[int] = []
    run = np.inf
    for t in range(len(idx)):
        if idx[t] >= 0 and val[t] < run:
            out.append(int(idx[t]))
            run = val[t]
    return out


@nb.njit(cache=True, nogil=True)
def two_step_selection(F: np.ndarray, dist: np.ndarray, G: np.ndarray, L: np.ndarray, n: int, n_groups: int,
                       max_level: int) -> np.ndarray:  # pragma: no cover - numba
    """I-DTC-GL's two-step selection in one pass: the rectangles to divide, in division order.

    The same as, in Python: ``s1 = pareto_front_groups(*group_argmin(F, G, n, n_groups, True))``,
    ``s2`` the same on ``dist`` without the members of ``s1``, ``sel = s1[::-1] + s2[::-1]``, then
    only the rectangles whose least-divided side is below ``max_level`` -- with both group minima
    found in one pass over the partition (tie: the newest rectangle, as ``group_argmin``).
    """
    idx = np.full(n_groups, -1, dtype=np.int64)
    val = np.full(n_groups, np.inf)
    idx2 = np.full(n_groups, -1, dtype=np.int64)
    val2 = np.full(n_groups, np.inf)
    for i in range(n):
        g = G[i]
        k = F[i]
        if idx[g] < 0 or k < val[g] or k == val[g]:
            idx[g] = i
            val[g] = k
        k = dist[i]
        if idx2[g] < 0 or k < val2[g] or k == val2[g]:
            idx2[g] = i
            val2[g] = k
    s1 = np.empty(n_groups, dtype=np.int64)
    m1 = 0
    run = np.inf
    for t in range(n_groups):
        if idx[t] >= 0 and val[t] < run:
            s1[m1] = idx[t]
            m1 += 1
            run = val[t]
    s2 = np.empty(n_groups, dtype=np.int64)
    m2 = 0
    run = np.inf
    for t in range(n_groups):
        if idx2[t] >= 0 and val2[t] < run:
            run = val2[t]
            dup = False
            for q in range(m1):
                if s1[q] == idx2[t]:
                    dup = True
                    break
            if not dup:
                s2[m2] = idx2[t]
                m2 += 1
    out = np.empty(m1 + m2, dtype=np.int64)
    m = 0
    for q in range(m1 - 1, -1, -1):
        out[m] = s1[q]
        m += 1
    for q in range(m2 - 1, -1, -1):
        out[m] = s2[q]
        m += 1
    keep = 0
    for q in range(m):
        r = out[q]
        lmin = L[r, 0]
        for j in range(1, L.shape[1]):
            if L[r, j] < lmin:
                lmin = L[r, j]
        if lmin < max_level:
            out[keep] = r
            keep += 1
    return out[:keep]


@nb.njit(cache=True, nogil=True)
def trisect_points(C: np.ndarray, L: np.ndarray, G: np.ndarray, count: np.ndarray, sel: np.ndarray, n: int,
                   least_divided: bool, lo: np.ndarray, span: np.ndarray) -> np.ndarray:  # pragma: no cover
    """:func:`trisect` of ``sel`` and its ``2 m`` new centres in the problem's box, ``lo + C[new] *
    span``: one call per iteration."""
    trisect(C, L, G, count, sel, n, least_divided)
    m2 = 2 * sel.size
    d = C.shape[1]
    X = np.empty((m2, d))
    for i in range(m2):
        for j in range(d):
            X[i, j] = lo[j] + C[n + i, j] * span[j]
    return X


@nb.njit(cache=True, nogil=True)
def record_trisection(C: np.ndarray, F: np.ndarray, G: np.ndarray, dist: np.ndarray, sel: np.ndarray, n: int,
                      fn: np.ndarray, best: int, n_groups: int) -> tuple[int, int]:  # pragma: no cover
    """Store the costs ``fn`` of the rectangles ``n .. n + 2m - 1`` and update the best rectangle
    (``np.argmin`` of the new costs, taken when strictly below the best's) and the squared
    distances to it: of every rectangle when the best moved, else of the new ones.

    Returns:
        ``(best, n_groups)``.
    """
    m2 = fn.size
    for i in range(m2):
        F[n + i] = fn[i]
    hi = n + m2
    gmax = max(n_groups, G[hi - 1] + 1)
    for q in range(sel.size):
        gmax = max(gmax, G[sel[q]] + 1)
    k = 0  # np.argmin: the first NaN, else the first minimum
    for i in range(m2):
        v = fn[i]
        if v != v:
            k = i
            break
        if v < fn[k]:
            k = i
    nb_ = n + k
    if F[nb_] < F[best]:
        best = nb_
        sq_dist_rows(C, 0, hi, C[best], dist)
    else:
        sq_dist_rows(C, n, hi, C[best], dist)
    return best, gmax


@register("I-DTC-GL", family="DIRECT", batchable=True, deterministic=True,
          reference="Stripinis & Paulavičius 2022; DIRECTGO v1.1 I_DTC_GL.m (MIT)",
          summary="DIRECT with 1-D trisection and two-step (global/local) Pareto selection")
@dataclass(frozen=True, kw_only=True)
class IDTCGL(Optimizer):
    """I-DTC-GL (DIRECTGO): 1-D trisection, two-step Pareto selection, unit-cube sampling.

    Attributes:
        tie_break: ``"least_divided"`` (DIRECTGO ``I_DTC_GL.m``, default) or ``"first"``
            (``dDirect_GL``, as in Kůdela's ``alg_I_DTC_GL.m``).
        max_level: deepest trisection level of one side (DIRECTGO ``maxdeep``-like guard:
            a rectangle whose longest side is already this deep is not divided further).
    """

    tie_break: str = "least_divided"
    max_level: int = 60

    def _validate(self) -> None:
        check_option(self.tie_break in ("least_divided", "first"),
                     f"tie_break must be 'least_divided' or 'first', got {self.tie_break!r}")
        check_option(1 <= self.max_level <= 250, f"max_level must be in [1, 250], got {self.max_level}")

    def _run(self, problem: BoxProblem, ev: Evaluator, rng: np.random.Generator) -> int:
        return self.partition(problem, ev)[0]

    def partition(self, problem: BoxProblem, ev: Evaluator) -> tuple[int, dict[str, np.ndarray]]:
        """Run the method through ``ev`` and return ``(iterations, partition)``.

        The partition holds the unit-cube centres ``C``, per-side trisection levels ``L``,
        costs ``F`` and size groups ``G`` of the ``n`` final rectangles (for inspection and
        tests); :meth:`minimize` calls this and keeps only the evaluator's best point.
        """
        lo = np.ascontiguousarray(problem.lower, dtype=np.float64)
        span = np.ascontiguousarray(np.asarray(problem.upper, dtype=np.float64) - lo)
        least_divided = self.tie_break == "least_divided"
        d = problem.dim
        cap_max = ev.budget + 1
        C = empty_rows(initial_rows(cap_max, d), (d,))  # reserved, touched as it fills
        cap = C.shape[0]
        L = np.empty((cap, d), dtype=np.uint8)
        F = np.empty(cap)
        G = np.empty(cap, dtype=np.int64)
        dist = np.empty(cap)
        count = np.zeros(d, dtype=np.int64)  # divisions per coordinate (whole run)
        C[0] = 0.5
        L[0] = 0
        G[0] = 0
        F[0] = ev(lo + 0.5 * span)[0]
        n = 1
        best = 0
        dist[0] = 0.0
        n_groups = 1
        it = 0
        while not ev.done:
            it += 1
            # the Pareto groups on cost, then on distance to the best; division order as DIRECTGO's
            # POH = [S, D], each sorted by size ascending: it matters for the least-divided-coordinate
            # counts of the tie-break (compiled: two_step_selection)
            sel_a = two_step_selection(F, dist, G, L, n, n_groups, self.max_level)
            if sel_a.size == 0:
                ev.converged()
                break
            m = int(sel_a.size)
            need = n + 2 * m
            if need > C.shape[0]:
                C, L, F, G, dist = (grow(a, need, cap_max) for a in (C, L, F, G, dist))
            # one compiled call divides and maps the new centres into the box, one evaluation,
            # one compiled call stores the costs, the best and the distances to it
            fn = ev(trisect_points(C, L, G, count, sel_a, n, least_divided, lo, span))
            best, n_groups = record_trisection(C, F, G, dist, sel_a, n, fn, best, n_groups)
            n += 2 * m
        return it, {"C": C[:n], "L": L[:n], "F": F[:n], "G": G[:n]}
