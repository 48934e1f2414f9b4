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

import numpy as np

from uavcore.optim.algorithms._direct import group_argmin, grow, sq_dist_rows, trisect
from uavcore.optim.evaluator import Evaluator
from uavcore.optim.optimizer import Optimizer, check_option
from uavcore.optim.problems import BoxProblem
from uavcore.optim.registry import register

__all__ = ["IDTCGL", "pareto_front_groups"]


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
        lo = np.asarray(problem.lower, dtype=np.float64)
        span = np.asarray(problem.upper, dtype=np.float64) - lo
        d = problem.dim
        cap_max = ev.budget + 1
        cap = min(cap_max, 4096)
        C = np.empty((cap, d))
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
            idx, val = group_argmin(F, G, n, n_groups, True)
            s1 = pareto_front_groups(idx, val)
            idx2, val2 = group_argmin(dist, G, n, n_groups, True)
            seen = set(s1)
            s2 = [i for i in pareto_front_groups(idx2, val2) if i not in seen]
            # division order as DIRECTGO's POH = [S, D], each sorted by size ascending: it
            # matters for the least-divided-coordinate counts of the tie-break
            sel = s1[::-1] + s2[::-1]
            sel_a = np.asarray(sel, dtype=np.int64)
            sel_a = sel_a[L[sel_a].min(axis=1) < self.max_level]
            if sel_a.size == 0:
                ev.converged()
                break
            m = int(sel_a.size)
            need = n + 2 * m
            if need > C.shape[0]:
                C, L, F, G, dist = (grow(a, need, cap_max) for a in (C, L, F, G, dist))
            trisect(C, L, G, count, sel_a, n, self.tie_break == "least_divided")
            n += 2 * m
            new = slice(n - 2 * m, n)
            F[new] = ev(lo + C[new] * span)
            n_groups = max(n_groups, int(G[n - 1]) + 1, int(G[sel_a].max()) + 1)
            nb_ = n - 2 * m + int(np.argmin(F[new]))
            if F[nb_] < F[best]:
                best = nb_
                sq_dist_rows(C, 0, n, C[best], dist)
            else:
                sq_dist_rows(C, n - 2 * m, n, C[best], dist)
        return it, {"C": C[:n], "L": L[:n], "F": F[:n], "G": G[:n]}
