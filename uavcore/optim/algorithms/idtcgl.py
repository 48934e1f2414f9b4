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

Cost per iteration is O(N) (one pass over the N rectangles for both selection steps, in
Numba). When the best centre moves, the reference recomputes every distance to it, O(N·D);
from :data:`LAZY_FROM` (N·D) on, distances are kept lazily instead (bounds from stale ones,
exact recomputation only where a rectangle may be its group's nearest: the same selections,
2.4× faster at DV 20 and 1.2 M evaluations). Memory is about ``N·(9·D + 36)`` bytes (float64
centres, uint8 levels, costs, groups, distances) for N evaluations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from uavcore.optim.algorithms._direct import (
    empty_rows,
    grow,
    initial_rows,
    into_box,
    rows_like,
    sq_dist_rows,
    trisect,
)
from uavcore.optim.evaluator import Evaluator
from uavcore.optim.optimizer import Optimizer, check_option
from uavcore.optim.problems import BoxProblem
from uavcore.optim.registry import register

__all__ = ["IDTCGL", "pareto_front_groups", "record_trisection", "record_trisection_lazy", "two_step_selection",
           "two_step_selection_lazy"]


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

    ``dist`` holds every rectangle's squared distance to the best centre. Runs use it below
    :data:`LAZY_FROM`; above, :func:`two_step_selection_lazy` selects the same rectangles
    without keeping every distance current.
    """
    idx = np.full(n_groups, -1, dtype=np.int64)
    val = np.full(n_groups, np.inf)
    idx2 = np.full(n_groups, -1, dtype=np.int64)
    val2 = np.full(n_groups, np.inf)
    for i in range(n):
        g = G[i]
        k = F[i]
        if idx[g] < 0 or k < val[g] or k == val[g]:  # the newest rectangle on ties
            idx[g] = i
            val[g] = k
        k = dist[i]
        if idx2[g] < 0 or k < val2[g] or k == val2[g]:
            idx2[g] = i
            val2[g] = k
    return _fronts(idx, val, idx2, val2, L, n_groups, max_level)


@nb.njit(cache=True, nogil=True)
def _fronts(idx, val, idx2, val2, L, n_groups, max_level):  # pragma: no cover - numba
    """The two Pareto fronts from the group minima on cost ``(idx, val)`` and on distance
    ``(idx2, val2)``, in division order, without the rectangles at ``max_level``."""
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


# Lazy distances. The distance Pareto step needs, per size group, only the rectangle nearest
# to the best centre. When the best moves, the reference recomputes every distance (O(N·D):
# most of a long run). Instead each rectangle keeps its exact squared distance ``dist`` to the
# best centre of the epoch ``ep`` it was computed in, and ``rt = sqrt(dist)``; ``bests[e]`` is
# the best centre of epoch ``e`` and ``shift[e]`` an upper bound on its distance to the current
# one. By the triangle inequality a stale distance gives bounds on the current one; a rectangle
# is recomputed (with the reference's formula, so bit for bit the same value) only when its lower
# bound does not exceed the group's smallest upper bound. The others are strictly farther than
# the group's nearest rectangle (with margins far above the rounding errors), so they can be
# neither the minimum nor tied with it: the group minima, the fronts and every result are those
# of :func:`two_step_selection` on fully recomputed distances (tested on whole runs).
_REL = 1e-12  # relative slack of the bounds (rounding errors are ~1e-14)
_PRUNE = 1e-9  # a rectangle is skipped only when its lower bound beats the group's bound by this

LAZY_FROM = 1 << 22
"""Partition size (rectangles × dimension) from which I-DTC-GL keeps its distances lazily. Below
it the arrays sit in the caches and recomputing every distance is cheaper than the bounds'
bookkeeping (DV 10, B = 1e3: 2.2× the kernel time recomputing, 2.4× lazy from the start); above
it the recomputation is memory-bound and dominates. Measured on one run each, recomputing /
lazy: DV 20, 1.2 M evaluations 29.7 / 12.4 s; DV 15, 450 000: 3.7 / 2.7 s; DV 10, 600 000: 5.5 /
3.9 s; DV 5, 750 000: 4.4 / 4.4 s."""


@nb.njit(cache=True, nogil=True, inline="always")
def _sq_dist(C, i, x):  # pragma: no cover - numba
    """``||C[i] - x||^2`` with :func:`sq_dist_rows`' operations in its order."""
    s = 0.0
    for j in range(C.shape[1]):
        v = C[i, j] - x[j]
        s += v * v
    return s


@nb.njit(cache=True, nogil=True, inline="always")
def _bounds(r, s):  # pragma: no cover - numba
    """Lower and upper bounds on a squared distance from a stale distance ``r`` and a shift ``s``."""
    a = r * (1.0 - _REL) - s
    lb = a * a * (1.0 - _REL) if a > 0.0 else 0.0
    b = r * (1.0 + _REL) + s
    return lb, b * b * (1.0 + _REL)


@nb.njit(cache=True, nogil=True)
def two_step_selection_lazy(F: np.ndarray, G: np.ndarray, L: np.ndarray, n: int, n_groups: int, max_level: int,
                            C: np.ndarray, dist: np.ndarray, rt: np.ndarray, ep: np.ndarray, E: int,
                            bests: np.ndarray, shift: np.ndarray) -> np.ndarray:  # pragma: no cover - numba
    """:func:`two_step_selection` with lazy distances (see above): the same rectangles, in the
    same order. Recomputes, in place, the distances it needs (``dist``, ``rt``, ``ep = E``)."""
    # the group-minimum rule is written out as in two_step_selection: a helper called per
    # rectangle made this pass 3-4x slower (the arrays' reference counting per call)
    idx = np.full(n_groups, -1, dtype=np.int64)
    val = np.full(n_groups, np.inf)
    idx2 = np.full(n_groups, -1, dtype=np.int64)
    val2 = np.full(n_groups, np.inf)
    ub = np.full(n_groups, np.inf)
    lbmin = np.full(n_groups, np.inf)
    for i in range(n):
        g = G[i]
        k = F[i]
        if idx[g] < 0 or k < val[g] or k == val[g]:  # the newest rectangle on ties
            idx[g] = i
            val[g] = k
        if ep[i] == E:
            k = dist[i]
            if idx2[g] < 0 or k < val2[g] or k == val2[g]:
                idx2[g] = i
                val2[g] = k
            if k < ub[g]:
                ub[g] = k
        else:
            lb, u = _bounds(rt[i], shift[ep[i]])
            if u < ub[g]:
                ub[g] = u
            if lb < lbmin[g]:
                lbmin[g] = lb
    again = np.zeros(n_groups, dtype=np.bool_)
    any_again = False
    for g in range(n_groups):
        if not (lbmin[g] > ub[g] * (1.0 + _PRUNE)):  # some stale rectangle may be the nearest
            again[g] = lbmin[g] < np.inf
            any_again = any_again or again[g]
    if any_again:
        x = bests[E]
        for i in range(n):
            g = G[i]
            if ep[i] != E and again[g]:
                lb, _ = _bounds(rt[i], shift[ep[i]])
                if not (lb > ub[g] * (1.0 + _PRUNE)):
                    k = _sq_dist(C, i, x)
                    dist[i] = k
                    rt[i] = np.sqrt(k)
                    ep[i] = E
                    # the scan's rule: the smallest value, the newest rectangle on ties
                    if idx2[g] < 0 or k < val2[g] or (k == val2[g] and i > idx2[g]):
                        idx2[g] = i
                        val2[g] = k
    return _fronts(idx, val, idx2, val2, L, n_groups, max_level)


@nb.njit(cache=True, nogil=True)
def _store_costs(F, G, sel, n, fn, n_groups):  # pragma: no cover - numba
    """``F[n:n + 2m] = fn``; the group count after the division and the best new rectangle
    (``n + np.argmin(fn)``: the first NaN, else the first minimum)."""
    m2 = fn.size
    for i in range(m2):
        F[n + i] = fn[i]
    gmax = max(n_groups, G[n + m2 - 1] + 1)
    for q in range(sel.size):
        gmax = max(gmax, G[sel[q]] + 1)
    k = 0
    for i in range(m2):
        v = fn[i]
        if v != v:
            k = i
            break
        if v < fn[k]:
            k = i
    return gmax, n + k


@nb.njit(cache=True, nogil=True)
def record_trisection_lazy(C: np.ndarray, F: np.ndarray, G: np.ndarray, dist: np.ndarray, rt: np.ndarray,
                           ep: np.ndarray, sel: np.ndarray, n: int, fn: np.ndarray, best: int, n_groups: int,
                           E: int, bests: np.ndarray, shift: np.ndarray) -> tuple[int, int, int]:  # pragma: no cover
    """:func:`record_trisection` with lazy distances: when the best moves, a new epoch starts
    (``bests[E]``, ``shift``) instead of recomputing every distance; the new rectangles get
    exact distances to the current best. ``bests`` and ``shift`` need room for ``E + 1``.

    Returns:
        ``(best, n_groups, E)``.
    """
    hi = n + fn.size
    gmax, nb_ = _store_costs(F, G, sel, n, fn, n_groups)
    if F[nb_] < F[best]:
        best = nb_
        E += 1
        d = C.shape[1]
        for j in range(d):
            bests[E, j] = C[best, j]
        for e in range(E):
            shift[e] = np.sqrt(_sq_dist(bests, e, bests[E])) * (1.0 + _REL)
        shift[E] = 0.0
    x = bests[E]
    for i in range(n, hi):
        v = _sq_dist(C, i, x)
        dist[i] = v
        rt[i] = np.sqrt(v)
        ep[i] = E
    return best, gmax, E


@nb.njit(cache=True, nogil=True)
def trisect_points(C: np.ndarray, L: np.ndarray, G: np.ndarray, count: np.ndarray, sel: np.ndarray, n: int,
                   least_divided: bool, lo: np.ndarray, span: np.ndarray,
                   hi: np.ndarray) -> np.ndarray:  # pragma: no cover
    """:func:`trisect` of ``sel`` and its ``2 m`` new centres in the problem's box, ``lo + C[new] *
    span`` kept in ``[lo, hi]`` (:func:`._direct.into_box`): one call per iteration."""
    trisect(C, L, G, count, sel, n, least_divided)
    m2 = 2 * sel.size
    d = C.shape[1]
    X = np.empty((m2, d))
    for i in range(m2):
        for j in range(d):
            X[i, j] = into_box(C[n + i, j], lo[j], span[j], hi[j])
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
    hi = n + fn.size
    gmax, nb_ = _store_costs(F, G, sel, n, fn, n_groups)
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
        hi = np.ascontiguousarray(problem.upper, dtype=np.float64)
        span = np.ascontiguousarray(hi - lo)
        least_divided = self.tie_break == "least_divided"
        d = problem.dim
        cap_max = ev.budget + 1
        C = empty_rows(initial_rows(cap_max, d), (d,))  # reserved, touched as it fills
        cap = C.shape[0]
        L = rows_like(cap, (d,), np.uint8)
        F = rows_like(cap)
        G = rows_like(cap, (), np.int64)
        dist = rows_like(cap)  # squared distance to the best centre (of epoch ep, once lazy: see above)
        rt = rows_like(cap)
        ep = rows_like(cap, (), np.int32)
        bests = np.empty((1024, d))  # the best centre of each epoch
        shift = np.empty(1024)
        count = np.zeros(d, dtype=np.int64)  # divisions per coordinate (whole run)
        C[0] = 0.5
        L[0] = 0
        G[0] = 0
        F[0] = ev(lo + 0.5 * span)[0]
        n = 1
        best = 0
        dist[0] = 0.0
        E = 0
        lazy = False  # from LAZY_FROM coordinates on (the same selections either way)
        n_groups = 1
        it = 0
        while not ev.done:
            it += 1
            if not lazy and n * d >= LAZY_FROM:
                # every distance is current: epoch 0 is the current best
                lazy = True
                rt[:n] = np.sqrt(dist[:n])
                ep[:n] = E = 0
                bests[0] = C[best]
                shift[0] = 0.0
            # the Pareto groups on cost, then on distance to the best; division order as DIRECTGO's
            # POH = [S, D], each sorted by size ascending: it matters for the least-divided-coordinate
            # counts of the tie-break (compiled)
            if lazy:
                sel_a = two_step_selection_lazy(F, G, L, n, n_groups, self.max_level, C, dist, rt, ep, E, bests,
                                                shift)
            else:
                sel_a = two_step_selection(F, dist, G, L, n, n_groups, self.max_level)
            if sel_a.size == 0:
                ev.converged()
                break
            m = int(sel_a.size)
            need = n + 2 * m
            if need > C.shape[0]:
                C, L, F, G, dist, rt, ep = (grow(a, need, cap_max) for a in (C, L, F, G, dist, rt, ep))
            if E + 2 > bests.shape[0]:
                bests, shift = grow(bests, E + 2, 2 * bests.shape[0]), grow(shift, E + 2, 2 * shift.shape[0])
            # one compiled call divides and maps the new centres into the box, one evaluation,
            # one compiled call stores the costs, the best and the distances
            fn = ev(trisect_points(C, L, G, count, sel_a, n, least_divided, lo, span, hi))
            if lazy:
                best, n_groups, E = record_trisection_lazy(C, F, G, dist, rt, ep, sel_a, n, fn, best, n_groups, E,
                                                           bests, shift)
            else:
                best, n_groups = record_trisection(C, F, G, dist, sel_a, n, fn, best, n_groups)
            n += 2 * m
        return it, {"C": C[:n], "L": L[:n], "F": F[:n], "G": G[:n]}
