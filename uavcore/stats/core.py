"""The study's statistics on a result matrix ``F[instances, methods]`` (lower is better).

numpy + scipy only. Conventions:

* **relative error** of method j on instance i: ``(F[i, j] - best[i]) / |best[i]|`` where
  ``best[i]`` is the best value on instance i (by default the best in the row; a reference
  vector can be passed, e.g. the best over all budgets and dimensions);
* **wins**: instances on which a method attains the row's best value (ties: every tied
  method gets the win);
* **Friedman ranks**: per-instance ranks (1 = best), ties get the average rank, averaged
  over the instances; the **Friedman test** uses the chi-square approximation with the
  tie correction (as ``scipy.stats.friedmanchisquare``);
* **Wilcoxon vs the best**: the paired signed-rank test of each method against the method
  with the best average rank, p-values adjusted with **Holm**'s step-down procedure.

Non-finite costs (``inf`` for failed runs) rank last; rows that are not all finite are
excluded from the relative-error mean only when ``best[i]`` itself is not finite.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats as sps

__all__ = [
    "FriedmanResult",
    "WilcoxonRow",
    "as_matrix",
    "friedman_ranks",
    "friedman_test",
    "holm",
    "mean_relative_error",
    "rank_matrix",
    "relative_error",
    "wilcoxon_vs_best",
    "wins",
]


def as_matrix(F: np.ndarray | list[list[float]], name: str = "F") -> np.ndarray:
    """``F`` as a float ``(instances, methods)`` array with at least one row and one column."""
    A = np.asarray(F, dtype=np.float64)
    if A.ndim != 2 or A.shape[0] < 1 or A.shape[1] < 1:
        msg = f"{name} must be a 2-D (instances x methods) array, got shape {A.shape}"
        raise ValueError(msg)
    if np.isnan(A).any():
        msg = f"{name} contains NaN (use +inf for failed or missing runs)"
        raise ValueError(msg)
    return A


def relative_error(F: np.ndarray, best: np.ndarray | None = None) -> np.ndarray:
    """``(F - best) / |best|`` per instance (row); ``best`` defaults to the row minimum.

    A zero ``best`` uses an absolute error for that row (``F - 0``).

    Example:
        >>> relative_error([[2.0, 3.0], [10.0, 5.0]]).tolist()
        [[0.0, 0.5], [1.0, 0.0]]
    """
    A = as_matrix(F)
    b = A.min(axis=1) if best is None else np.asarray(best, dtype=np.float64).reshape(-1)
    if b.shape != (A.shape[0],):
        msg = f"best must have one value per instance ({A.shape[0]}), got shape {b.shape}"
        raise ValueError(msg)
    with np.errstate(invalid="ignore"):
        below = np.isfinite(b)[:, None] & (A < b[:, None] - 1e-12 * np.abs(b[:, None]))
    if np.any(below):
        msg = "best must not exceed any value of its row (it is the reference best)"
        raise ValueError(msg)
    scale = np.where(b == 0.0, 1.0, np.abs(b))
    with np.errstate(invalid="ignore"):
        R = (A - b[:, None]) / scale[:, None]
    R[np.isposinf(A) & np.isposinf(b)[:, None]] = np.nan  # no finite reference: undefined
    return np.maximum(R, 0.0, where=~np.isnan(R), out=R)


def mean_relative_error(F: np.ndarray, best: np.ndarray | None = None) -> np.ndarray:
    """Mean relative error per method (over the instances whose reference is finite)."""
    R = relative_error(F, best)
    out = np.full(R.shape[1], np.nan)
    for j in range(R.shape[1]):
        col = R[:, j][~np.isnan(R[:, j])]
        if col.size:
            out[j] = float(np.mean(col))
    return out


def wins(F: np.ndarray) -> np.ndarray:
    """Number of instances on which each method attains the row's best value (ties all win).

    Example:
        >>> wins([[1.0, 1.0, 2.0], [3.0, 2.0, 4.0]]).tolist()
        [1, 2, 0]
    """
    A = as_matrix(F)
    m = A.min(axis=1, keepdims=True)
    return ((A == m) & np.isfinite(m)).sum(axis=0)


def rank_matrix(F: np.ndarray) -> np.ndarray:
    """Per-instance ranks ``[instances, methods]``, 1 = best, ties averaged (``scipy.stats.rankdata``)."""
    A = as_matrix(F)
    return sps.rankdata(A, axis=1, method="average")


def friedman_ranks(F: np.ndarray) -> np.ndarray:
    """Average Friedman rank of each method (1 = best; ties get the average rank)."""
    return rank_matrix(F).mean(axis=0)


@dataclass(frozen=True)
class FriedmanResult:
    """Friedman test: ``statistic`` (chi-square, tie-corrected), ``pvalue``, ``ranks`` (average
    ranks), ``n`` instances, ``k`` methods, ``df = k - 1``, and the Iman-Davenport F variant
    (``nan`` with ``unanimous = True`` when every instance ranks the methods identically: then
    its denominator ``n (k - 1) - chi2`` is zero and F is undefined)."""

    statistic: float
    pvalue: float
    ranks: np.ndarray
    n: int
    k: int
    iman_davenport: float
    iman_davenport_pvalue: float
    unanimous: bool = False


def friedman_test(F: np.ndarray) -> FriedmanResult:
    """Friedman's test that all methods perform alike (needs >= 3 methods and >= 2 instances).

    ``chi2 = (12 / (n k (k + 1)) * sum_j R_j^2 - 3 n (k + 1)) / C`` with ``R_j`` the rank sums
    and the tie correction ``C = 1 - sum(t^3 - t) / (n k (k^2 - 1))``; ``p`` from chi-square
    with ``k - 1`` degrees of freedom. Iman-Davenport: ``F = (n - 1) chi2 / (n (k - 1) - chi2)``
    with ``(k - 1, (k - 1)(n - 1))`` degrees of freedom.
    """
    A = as_matrix(F)
    n, k = A.shape
    if k < 3 or n < 2:
        msg = f"the Friedman test needs >= 3 methods and >= 2 instances, got {k} methods and {n} instances"
        raise ValueError(msg)
    R = rank_matrix(A)
    rank_sums = R.sum(axis=0)
    ties = 0.0
    for row in A:
        _, counts = np.unique(row, return_counts=True)
        ties += float(np.sum(counts.astype(np.float64) ** 3 - counts))
    c = 1.0 - ties / (n * k * (k * k - 1.0))
    chi2 = (12.0 / (n * k * (k + 1.0)) * float(np.sum(rank_sums**2)) - 3.0 * n * (k + 1.0))
    chi2 = chi2 / c if c > 0 else 0.0
    p = float(sps.chi2.sf(chi2, k - 1))
    denom = n * (k - 1.0) - chi2
    if denom > 0:
        ff = (n - 1.0) * chi2 / denom
        pf = float(sps.f.sf(ff, k - 1, (k - 1) * (n - 1)))
    else:  # perfect agreement of all rankings: F's denominator is zero, F is undefined
        ff, pf = float("nan"), float("nan")
    return FriedmanResult(statistic=float(chi2), pvalue=p, ranks=R.mean(axis=0), n=n, k=k,
                          iman_davenport=float(ff), iman_davenport_pvalue=pf, unanimous=bool(denom <= 0))


def holm(pvalues: np.ndarray | list[float]) -> np.ndarray:
    """Holm-Bonferroni adjusted p-values (step-down), in the input order.

    Sorted ascending ``p_(1) <= ... <= p_(m)``: ``adj_(i) = max_{j <= i} min(1, (m - j + 1) p_(j))``.
    A hypothesis is rejected at level alpha when its adjusted p-value is ``<= alpha``.

    Example:
        >>> holm([0.01, 0.04, 0.03]).round(4).tolist()
        [0.03, 0.06, 0.06]
    """
    p = np.asarray(pvalues, dtype=np.float64).reshape(-1)
    if np.any(np.isnan(p)) or np.any((p < 0) | (p > 1)):
        msg = f"p-values must lie in [0, 1], got {p.tolist()}"
        raise ValueError(msg)
    m = p.size
    if m == 0:
        return p.copy()
    order = np.argsort(p, kind="stable")
    adj_sorted = np.maximum.accumulate(np.minimum(1.0, (m - np.arange(m)) * p[order]))
    out = np.empty(m)
    out[order] = adj_sorted
    return out


@dataclass(frozen=True)
class WilcoxonRow:
    """One comparison of :func:`wilcoxon_vs_best`.

    Attributes:
        method: column index; best: the best-ranked column it is compared with.
        statistic, pvalue: scipy's Wilcoxon signed-rank result (``pvalue = 1`` when all
            paired differences are zero).
        pvalue_holm: Holm-adjusted p-value over all comparisons; reject: ``pvalue_holm <= alpha``.
        better, worse, ties: instances where the method beats, loses to, ties the best method.
    """

    method: int
    best: int
    statistic: float
    pvalue: float
    pvalue_holm: float
    reject: bool
    better: int
    worse: int
    ties: int


def wilcoxon_vs_best(F: np.ndarray, alpha: float = 0.05) -> list[WilcoxonRow]:
    """Each method vs the best-ranked one: paired Wilcoxon signed-rank tests with Holm correction.

    Infinite entries (failed runs) are compared by sign only: pairs where both are infinite are
    ties; a finite vs infinite pair is replaced by the largest finite absolute difference times 2
    (it ranks as the largest difference) so the test stays defined.

    Returns:
        one :class:`WilcoxonRow` per method other than the best, in column order.
    """
    A = as_matrix(F)
    n, k = A.shape
    if k < 2:
        msg = f"wilcoxon_vs_best needs >= 2 methods, got {k}"
        raise ValueError(msg)
    ranks = friedman_ranks(A)
    best = int(np.argmin(ranks))
    raw: list[tuple[int, float, float, int, int, int]] = []
    for j in range(k):
        if j == best:
            continue
        d = _paired_differences(A[:, j], A[:, best])
        better, worse = int(np.sum(d < 0)), int(np.sum(d > 0))
        nties = n - better - worse
        if better + worse == 0:
            stat, p = 0.0, 1.0
        else:
            res = sps.wilcoxon(d, zero_method="wilcox", alternative="two-sided")
            stat, p = float(res.statistic), float(res.pvalue)
        raw.append((j, stat, p, better, worse, nties))
    adj = holm([r[2] for r in raw])
    return [WilcoxonRow(method=j, best=best, statistic=s, pvalue=p, pvalue_holm=float(a), reject=bool(a <= alpha),
                        better=b, worse=w, ties=t)
            for (j, s, p, b, w, t), a in zip(raw, adj)]


def _paired_differences(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        d = x - y
    both_inf = np.isinf(x) & np.isinf(y) & (np.sign(x) == np.sign(y))
    d[both_inf] = 0.0
    fin = np.isfinite(d)
    big = 2.0 * float(np.max(np.abs(d[fin]))) if fin.any() and np.any(d[fin] != 0) else 1.0
    d[~fin] = np.sign(d[~fin]) * big
    return d
