"""Anytime analysis of run records: fixed-budget, fixed-target (ECDF, ERT), critical differences.

What COCO / IOHanalyzer users look at first, computed from the ``history`` every record holds
(``(nfev, best f)`` at each improvement), per (DV, B) group of runs:

* **reference** ``f*_i``: the best final cost any finished run of any method reached on
  instance ``i`` in the group; the **relative error** of a run at ``t`` evaluations is
  ``(f_t - f*_i) / |f*_i|`` with ``f_t`` its best-so-far cost after ``t`` evaluations
  (``+inf`` before its first evaluation, and for failed runs throughout). After its last
  improvement a run's best-so-far value is held **to the full budget** ``3 DV B``.
* **fixed budget** (:func:`fixed_budget`): per method and budget point, the median and the
  quartiles over instances of the per-instance mean (over repeats) relative error.
  Quantiles are taken on the ordered values, so an infinite value stays infinite (it is
  never dropped or averaged away).
* **fixed target** (:func:`hitting_times`, :func:`ecdf`, :func:`ert`): for a ladder of
  relative-error targets ``tau`` (default ``10, 10^0.5, ..., 10^-3``), a run's hitting
  time ``T(tau)`` is the first evaluation count at which its relative error is ``<= tau``
  (``inf`` if never). The ECDF at ``t`` is the fraction of (run, target) pairs with
  ``T <= t``; the expected running time is
  ``ERT(tau) = sum over runs of (T if hit else the run's evaluations) / (number of hits)``
  (``inf`` with no hit), as defined by Hansen et al. (COCO) and used by IOHanalyzer.
* **critical difference** (:func:`critical_difference`): Nemenyi's test after Friedman
  (Demsar 2006): two methods differ when their average ranks differ by more than
  ``CD = q_alpha sqrt(k (k + 1) / (6 N))`` with ``q_alpha`` the studentised range quantile
  (infinite degrees of freedom) divided by ``sqrt(2)``; :func:`cd_groups` lists the maximal
  groups of methods within CD of each other (the bars of the diagram).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from uavcore.study.protocol import study_budget

__all__ = [
    "DEFAULT_TARGETS",
    "AnytimeGroup",
    "anytime_group",
    "best_so_far",
    "budget_grid",
    "cd_groups",
    "critical_difference",
    "ecdf",
    "ert",
    "hitting_times",
    "nemenyi_q",
    "quantiles_inf",
    "relative_errors_at",
]

DEFAULT_TARGETS: tuple[float, ...] = tuple(float(10.0**e) for e in np.arange(1.0, -3.01, -0.5))
"""Relative-error targets 10, 3.16, 1, ..., 1e-3 (nine, half a decade apart)."""


def budget_grid(budget: int, points: int = 61) -> np.ndarray:
    """Log-spaced evaluation counts ``1 .. budget`` (integers, unique, ``budget`` included)."""
    if budget < 1:
        msg = f"budget must be >= 1, got {budget}"
        raise ValueError(msg)
    g = np.unique(np.round(np.logspace(0.0, math.log10(budget), points)).astype(np.int64))
    return g if g[-1] == budget else np.append(g, budget)


def best_so_far(history: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Best-so-far cost at each evaluation count of ``grid`` from a ``(k, 2)`` history of ``(nfev, best f)``.

    ``inf`` before the first recorded evaluation; the last value is held to the end of the grid.

    Example:
        >>> best_so_far(np.array([[1, 9.0], [4, 5.0]]), np.array([1, 2, 4, 10])).tolist()
        [9.0, 9.0, 5.0, 5.0]
    """
    h = np.asarray(history, dtype=np.float64).reshape(-1, 2)
    g = np.asarray(grid, dtype=np.float64)
    if not len(h):
        return np.full(g.shape, np.inf)
    best = np.minimum.accumulate(h[:, 1])
    idx = np.searchsorted(h[:, 0], g, side="right") - 1
    out = np.full(g.shape, np.inf)
    ok = idx >= 0
    out[ok] = best[idx[ok]]
    return out


def quantiles_inf(values: np.ndarray, qs: Sequence[float], axis: int = 0) -> np.ndarray:
    """Quantiles (linear interpolation) that keep ``inf``: a quantile touching an infinite value is ``inf``."""
    v = np.asarray(values, dtype=np.float64)
    big = np.finfo(np.float64).max / 4
    fin = np.where(np.isinf(v), big, v)
    q = np.quantile(fin, qs, axis=axis)
    return np.where(q >= big / 2, np.inf, q)


def relative_errors_at(history: np.ndarray, grid: np.ndarray, fstar: float) -> np.ndarray:
    """Relative error ``(f_t - f*) / |f*|`` of one run at the grid points (``inf`` where ``f_t`` is)."""
    f = best_so_far(history, grid)
    scale = abs(fstar) if fstar != 0 else 1.0
    with np.errstate(invalid="ignore"):
        r = (f - fstar) / scale
    r[np.isinf(f)] = np.inf
    return np.maximum(r, 0.0)


def hitting_times(history: np.ndarray, fstar: float, targets: Sequence[float]) -> np.ndarray:
    """First evaluation count at which the relative error is ``<= tau``, per target (``inf`` if never)."""
    h = np.asarray(history, dtype=np.float64).reshape(-1, 2)
    out = np.full(len(targets), np.inf)
    if not len(h):
        return out
    best = np.minimum.accumulate(h[:, 1])
    scale = abs(fstar) if fstar != 0 else 1.0
    rel = np.maximum((best - fstar) / scale, 0.0)
    for k, tau in enumerate(targets):
        hit = np.nonzero(rel <= tau)[0]
        if hit.size:
            out[k] = h[hit[0], 0]
    return out


def ecdf(times: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Fraction of (run, target) hitting times ``<= t`` for each ``t`` of ``grid`` (``times``: any shape)."""
    T = np.asarray(times, dtype=np.float64).ravel()
    if T.size == 0:
        return np.zeros(len(grid))
    return np.array([float(np.mean(T <= t)) for t in np.asarray(grid, dtype=np.float64)])


def ert(times: np.ndarray, evals: np.ndarray) -> np.ndarray:
    """Expected running time per target: ``times[run, target]`` hitting times, ``evals[run]`` evaluations used.

    ``ERT = sum(min(T, evals)) / hits`` over runs (an unsuccessful run counts all its evaluations); ``inf``
    when no run hit the target.
    """
    T = np.asarray(times, dtype=np.float64)
    E = np.asarray(evals, dtype=np.float64).reshape(-1, 1)
    if T.ndim != 2 or T.shape[0] != E.shape[0]:
        msg = f"times must be (runs, targets) with one evals entry per run, got {T.shape} and {E.shape[0]}"
        raise ValueError(msg)
    hits = np.isfinite(T).sum(axis=0)
    spent = np.where(np.isfinite(T), T, E).sum(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(hits > 0, spent / np.maximum(hits, 1), np.inf)


def nemenyi_q(k: int, alpha: float = 0.05) -> float:
    """Nemenyi's critical value ``q_alpha`` for ``k`` methods (studentised range, df = inf, / sqrt 2).

    Demsar (2006, Table 5a) lists 1.960, 2.343, 2.569, 2.728, 2.850, 2.949, 3.031, 3.102, 3.164 for
    k = 2..10 at alpha = 0.05.
    """
    from scipy.stats import studentized_range

    if k < 2:
        msg = f"the Nemenyi test needs >= 2 methods, got {k}"
        raise ValueError(msg)
    return float(studentized_range.ppf(1.0 - alpha, k, np.inf) / math.sqrt(2.0))


def critical_difference(k: int, n: int, alpha: float = 0.05) -> float:
    """Nemenyi's critical difference of average ranks for ``k`` methods on ``n`` instances."""
    if n < 1:
        msg = f"need >= 1 instance, got {n}"
        raise ValueError(msg)
    return nemenyi_q(k, alpha) * math.sqrt(k * (k + 1) / (6.0 * n))


def cd_groups(ranks: Sequence[float], cd: float) -> list[tuple[int, ...]]:
    """Maximal groups (column indices, best rank first) whose ranks lie within ``cd`` of each other.

    Groups of one method are omitted (they are drawn as no bar).
    """
    r = np.asarray(ranks, dtype=np.float64)
    order = [int(i) for i in np.argsort(r, kind="stable")]
    groups: list[tuple[int, ...]] = []
    for a, i in enumerate(order):
        g = tuple(j for j in order[a:] if r[j] - r[i] <= cd + 1e-12)
        if len(g) > 1 and not any(set(g) <= set(h) for h in groups):
            groups.append(g)
    return groups


@dataclass
class AnytimeGroup:
    """The anytime views of one (DV, B) group.

    Attributes:
        dv, B, budget: the group; instances: the instances (runs of every method on each).
        methods: method labels; grid: evaluation counts (``1 .. budget``, log-spaced).
        fb_median, fb_q1, fb_q3: ``[method, grid]`` fixed-budget relative error over instances.
        fb_inf: ``[method, grid]`` fraction of instances whose relative error is still infinite.
        targets: relative-error targets; ecdf: ``[method, grid]``; ert: ``[method, target]``;
        successes: ``[method, target]`` runs that hit the target; runs: ``[method]`` runs.
    """

    dv: int
    B: int
    budget: int
    instances: list[str]
    methods: list[str]
    grid: np.ndarray
    fb_median: np.ndarray
    fb_q1: np.ndarray
    fb_q3: np.ndarray
    fb_inf: np.ndarray
    targets: tuple[float, ...]
    ecdf: np.ndarray
    ert: np.ndarray
    successes: np.ndarray
    runs: np.ndarray


def anytime_group(res: object, dv: int, B: int, targets: Sequence[float] = DEFAULT_TARGETS,
                  points: int = 121) -> AnytimeGroup | None:
    """The anytime views of one (DV, B) group of a :class:`uavcore.stats.Results` (``None`` if it is empty)."""
    _, inst, methods, _ = res.matrix(dv, B)  # type: ignore[attr-defined]
    if not inst:
        return None
    budget = study_budget(dv, B)
    cells = {(m, i): res.cell(m, i, dv, B) for m in methods for i in inst}  # type: ignore[attr-defined]
    budget = max([budget] + [int(r.budget) for runs in cells.values() for r in runs])
    grid = budget_grid(budget, points)
    fstar = {}
    for i in inst:
        finals = [r.f for m in methods for r in cells[(m, i)] if r.ok and math.isfinite(r.f)]
        fstar[i] = min(finals) if finals else math.inf
    tg = tuple(float(t) for t in targets)
    M, G, K = len(methods), len(grid), len(tg)
    med, q1, q3, finf = (np.full((M, G), np.nan) for _ in range(4))
    E = np.zeros((M, G))
    R = np.full((M, K), np.inf)
    S = np.zeros((M, K), dtype=np.int64)
    N = np.zeros(M, dtype=np.int64)
    for a, m in enumerate(methods):
        per_inst = []
        times, evals = [], []
        for i in inst:
            rows = []
            for r in cells[(m, i)]:
                hist = r.history if r.ok else np.empty((0, 2))
                if math.isfinite(fstar[i]):
                    rows.append(relative_errors_at(hist, grid, fstar[i]))
                    times.append(hitting_times(hist, fstar[i], tg))
                else:
                    rows.append(np.full(G, np.inf))
                    times.append(np.full(K, np.inf))
                evals.append(int(r.nfev) if r.ok else 0)
            A = np.array(rows)
            with np.errstate(invalid="ignore"):
                per_inst.append(np.where(np.isinf(A).any(axis=0), np.inf, A.mean(axis=0)))
        P = np.array(per_inst)
        q = quantiles_inf(P, [0.25, 0.5, 0.75], axis=0)
        q1[a], med[a], q3[a] = q
        finf[a] = np.isinf(P).mean(axis=0)
        T = np.array(times)
        E[a] = ecdf(T, grid)
        R[a] = ert(T, np.array(evals))
        S[a] = np.isfinite(T).sum(axis=0)
        N[a] = len(evals)
    return AnytimeGroup(dv=dv, B=B, budget=budget, instances=list(inst), methods=list(methods), grid=grid,
                        fb_median=med, fb_q1=q1, fb_q3=q3, fb_inf=finf, targets=tg, ecdf=E, ert=R, successes=S,
                        runs=N)
