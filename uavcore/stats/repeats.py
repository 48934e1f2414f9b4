"""Friedman ranks, test, critical difference and rank intervals for a grid with repeats.

numpy + scipy only; everything is deterministic given its ``seed``. The data of one (DV, B) is a
cube ``Y[instances, methods, repeats]`` (lower is better, ``+inf`` for a failed run): ``R`` runs
(seeds) per (instance, method) cell, the seeds of different methods independent of each other.

* **Ranks with repeats** (:func:`replicate_rank_matrix`): within each instance all ``k R`` values
  are ranked together (1 = best, ties get the average rank), each method's ``R`` ranks are
  averaged, and that average is mapped linearly onto ``1 .. k``:
  ``r_ij = (mean rank + (R - 1) / 2) / R``. This is the within-block ranking of the Friedman
  design with several observations per cell (Mack and Skillings 1980; Hollander, Wolfe and
  Chicken, *Nonparametric Statistical Methods*, the Mack-Skillings test). ``r_ij`` equals
  ``1 + sum over l != j of P(run of l beats run of j)`` (ties count 1/2), the probabilities
  taken over all ``R x R`` pairs of runs: the mean, over every way of picking one run per method,
  of the one-run Friedman rank. With ``R = 1`` it is the one-run rank exactly.
* **Test** (:func:`friedman_test_repeats`): the Mack-Skillings statistic in its tie-corrected
  form, ``T = sum_j (S_j - E S_j)^2 / tau``, ``S_j`` the rank sums over instances of the
  within-instance mean ranks and ``tau = sum_i k s_i^2 / (k R - 1)`` with ``s_i^2`` the variance of
  the ``k R`` (mid)ranks of instance ``i``; chi-square with ``k - 1`` degrees of freedom. With
  ``R = 1`` it is the tie-corrected Friedman statistic (:func:`uavcore.stats.core.friedman_test`).
* **Critical difference** (:func:`critical_difference_repeats`): the Nemenyi-type all-pairs
  comparison on these ranks, ``CD = q_alpha sqrt(k (k R + 1) / (6 N)) / R`` (on the ``1 .. k``
  scale; ``q_alpha`` as in :func:`uavcore.stats.anytime.critical_difference`, which it equals
  for ``R = 1``).
* **Rank intervals** (:func:`rank_intervals`): expanded percentile bootstrap intervals
  (:func:`expanded_levels`) of each method's mean rank and of every pairwise rank difference,
  from resampling the instances (with replacement, each with all its runs) and, with
  ``scheme="two-stage"``, then the runs within each drawn instance and method (with replacement).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats as sps

from uavcore.stats.anytime import nemenyi_q
from uavcore.stats.core import FriedmanResult, friedman_test, rank_matrix

__all__ = [
    "MIN_INTERVAL_INSTANCES",
    "RankIntervals",
    "as_cube",
    "critical_difference_repeats",
    "expanded_levels",
    "friedman_ranks_repeats",
    "friedman_test_repeats",
    "rank_intervals",
    "replicate_rank_matrix",
]

SCHEMES = ("instances", "two-stage")
MIN_INTERVAL_INSTANCES = 5
"""Fewer instances give no rank interval in the tables: a bootstrap over so few is not an interval."""
_BLOCK = 250


def as_cube(Y: np.ndarray | list[list[list[float]]], name: str = "Y") -> np.ndarray:
    """``Y`` as a float ``(instances, methods, repeats)`` array (no NaN; ``+inf`` for failed runs)."""
    A = np.asarray(Y, dtype=np.float64)
    if A.ndim == 2:
        A = A[:, :, None]
    if A.ndim != 3 or min(A.shape) < 1:
        msg = f"{name} must be a 3-D (instances x methods x repeats) array, got shape {A.shape}"
        raise ValueError(msg)
    if np.isnan(A).any():
        msg = f"{name} contains NaN (use +inf for failed or missing runs)"
        raise ValueError(msg)
    return A


def _ranks(A: np.ndarray) -> np.ndarray:
    """``[..., instances, methods]`` ranks on ``1 .. k`` of ``A[..., instances, methods, repeats]``."""
    *lead, k, R = A.shape
    joint = sps.rankdata(A.reshape(*lead, k * R), axis=-1, method="average").reshape(*lead, k, R)
    return (joint.mean(axis=-1) + (R - 1) / 2.0) / R


def replicate_rank_matrix(Y: np.ndarray) -> np.ndarray:
    """Per-instance ranks ``[instances, methods]`` on ``1 .. k`` from all ``k R`` runs of each instance.

    With one run per cell this is :func:`uavcore.stats.core.rank_matrix` of ``Y[:, :, 0]``
    (bit for bit).

    Example:
        >>> replicate_rank_matrix([[[1.0, 4.0], [2.0, 3.0]]]).tolist()   # A beats B in 2 of 4 pairs
        [[1.5, 1.5]]
    """
    A = as_cube(Y)
    if A.shape[2] == 1:
        return rank_matrix(A[:, :, 0])
    return _ranks(A)


def friedman_ranks_repeats(Y: np.ndarray) -> np.ndarray:
    """Mean rank of each method over the instances (1 = best), from :func:`replicate_rank_matrix`."""
    return replicate_rank_matrix(Y).mean(axis=0)


def friedman_test_repeats(Y: np.ndarray) -> FriedmanResult:
    """The Mack-Skillings test (Friedman's with ``R`` runs per cell) that all methods perform alike.

    ``statistic`` is chi-square with ``k - 1`` degrees of freedom, tie-corrected; ``ranks`` the
    mean ranks on ``1 .. k``. With ``R = 1`` this is :func:`uavcore.stats.core.friedman_test`
    (the Iman-Davenport F is only defined there; with repeats it is ``nan``).
    """
    A = as_cube(Y)
    n, k, R = A.shape
    if R == 1:
        return friedman_test(A[:, :, 0])
    if k < 3 or n < 2:
        msg = f"the Friedman test needs >= 3 methods and >= 2 instances, got {k} methods and {n} instances"
        raise ValueError(msg)
    joint = sps.rankdata(A.reshape(n, k * R), axis=1, method="average")
    S = joint.reshape(n, k, R).mean(axis=2).sum(axis=0)
    tau = float(np.sum(joint.var(axis=1))) * k / (k * R - 1.0)
    dev = S - n * (k * R + 1.0) / 2.0
    stat = float(np.sum(dev**2) / tau) if tau > 0 else 0.0
    ranks = ((S / n) + (R - 1) / 2.0) / R
    return FriedmanResult(statistic=stat, pvalue=float(sps.chi2.sf(stat, k - 1)), ranks=ranks, n=n, k=k,
                          iman_davenport=math.nan, iman_davenport_pvalue=math.nan, unanimous=False)


def critical_difference_repeats(k: int, n: int, R: int = 1, alpha: float = 0.05) -> float:
    """Critical difference of mean ranks (``1 .. k`` scale) for ``k`` methods, ``n`` instances, ``R`` runs per cell.

    ``q_alpha sqrt(k (k R + 1) / (6 n)) / R``: the all-pairs comparison of the Mack-Skillings rank
    sums (two mean ranks differ when ``|S_u - S_v| >= q sqrt(k (N + n) / 12)``, ``N = n k R``),
    rescaled to ``1 .. k``. For ``R = 1`` it is Nemenyi's CD (Demsar 2006).
    """
    if n < 1 or R < 1:
        msg = f"need >= 1 instance and >= 1 run per cell, got n={n}, R={R}"
        raise ValueError(msg)
    return nemenyi_q(k, alpha) * math.sqrt(k * (k * R + 1) / (6.0 * n)) / R


@dataclass(frozen=True)
class RankIntervals:
    """Bootstrap intervals of the mean ranks of :func:`rank_intervals`.

    Attributes:
        ranks: ``[k]`` point estimates (:func:`friedman_ranks_repeats`); lo, hi: ``[k]`` interval ends.
        diff_lo, diff_hi: ``[k, k]`` interval of ``ranks[a] - ranks[b]`` (diagonal 0).
        level, n_boot, seed, scheme: how they were computed; n, k, R: the cube's shape.
    """

    ranks: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    diff_lo: np.ndarray
    diff_hi: np.ndarray
    level: float
    n_boot: int
    seed: int
    scheme: str
    n: int
    k: int
    R: int

    def resolved_pairs(self) -> list[tuple[int, int]]:
        """Pairs ``(a, b)`` (``a`` better ranked) whose interval of the rank difference excludes 0."""
        out = []
        for a in range(self.k):
            for b in range(self.k):
                if a != b and self.ranks[a] < self.ranks[b] and self.diff_hi[a, b] < 0:
                    out.append((a, b))
        return sorted(out, key=lambda p: (self.ranks[p[0]], self.ranks[p[1]]))


def expanded_levels(n: int, level: float = 0.95) -> tuple[float, float]:
    """The quantile levels of Hesterberg's expanded percentile interval for ``n`` instances.

    A percentile interval over ``n`` units is too narrow by about ``sqrt((n - 1) / n)`` and uses a
    normal quantile where ``t`` with ``n - 1`` degrees of freedom belongs; the expanded interval
    takes the bootstrap quantiles at ``Phi(-+ sqrt(n / (n - 1)) t_{n-1}((1 + level) / 2))`` instead
    (Hesterberg 2015, "What teachers should know about the bootstrap", The American Statistician 69).

    Example:
        >>> [round(v, 4) for v in expanded_levels(56)]
        [0.0216, 0.9784]
    """
    if n < 2:
        msg = f"an interval needs >= 2 instances, got {n}"
        raise ValueError(msg)
    z = math.sqrt(n / (n - 1.0)) * float(sps.t.ppf((1.0 + level) / 2.0, n - 1))
    a = float(sps.norm.cdf(-z))
    return a, 1.0 - a


def rank_intervals(Y: np.ndarray, *, n_boot: int = 2000, seed: int = 0, level: float = 0.95,
                   scheme: str = "instances", expand: bool = True) -> RankIntervals:
    """Percentile bootstrap intervals of the mean ranks and of their pairwise differences.

    Each resample draws ``n`` instances with replacement; with ``scheme="two-stage"`` it then
    draws, for each drawn instance and each method, ``R`` of that cell's runs with replacement
    (methods independently: their seeds are not paired). ``scheme="instances"`` keeps each drawn
    instance's runs as they are. The ranks of the resample are recomputed
    (:func:`replicate_rank_matrix`) and averaged; the interval is the ``(1 - level) / 2`` and
    ``(1 + level) / 2`` quantiles of the ``n_boot`` resampled values, or with ``expand`` (the
    default) those of :func:`expanded_levels`, which widen the interval by the small-sample factor
    a percentile interval lacks (with 56 instances the 2.16 % and 97.84 % quantiles). Generators:
    ``numpy.random.default_rng([seed, 0])`` for the instances (all resamples at once) and
    ``default_rng([seed, 1, c])`` for the runs of the ``c``-th block of 250 resamples, so equal
    arguments give equal intervals.

    The second stage adds the run-to-run spread a second time (the instances' ranks already hold
    it), so ``two-stage`` intervals are wider than ``level`` needs; ``instances`` (the default)
    is the scheme whose coverage is ``level`` (docs/records-and-stats.md).
    """
    if scheme not in SCHEMES:
        msg = f"scheme must be one of {SCHEMES}, got {scheme!r}"
        raise ValueError(msg)
    if not 0.0 < level < 1.0 or n_boot < 1:
        msg = f"need 0 < level < 1 and n_boot >= 1, got level={level}, n_boot={n_boot}"
        raise ValueError(msg)
    A = as_cube(Y)
    n, k, R = A.shape
    if n < 2:
        msg = f"rank intervals need >= 2 instances, got {n}"
        raise ValueError(msg)
    point = friedman_ranks_repeats(A)
    inst_idx = np.random.default_rng([seed, 0]).integers(0, n, size=(n_boot, n))
    P = rank_matrix(A[:, :, 0]) if R == 1 else _ranks(A)  # per-instance ranks, reused when runs are kept
    boot = np.empty((n_boot, k))
    for c, done in enumerate(range(0, n_boot, _BLOCK)):
        idx = inst_idx[done:done + _BLOCK]
        if scheme == "instances" or R == 1:
            boot[done:done + len(idx)] = P[idx].mean(axis=1)
        else:
            runs = np.random.default_rng([seed, 1, c]).integers(0, R, size=(len(idx), n, k, R))
            drawn = np.take_along_axis(A[idx], runs, axis=3)  # (block, n, k, R)
            boot[done:done + len(idx)] = _ranks(drawn).mean(axis=1)
    qa, qb = expanded_levels(n, level) if expand else ((1.0 - level) / 2.0, (1.0 + level) / 2.0)
    lo, hi = np.quantile(boot, qa, axis=0), np.quantile(boot, qb, axis=0)
    D = boot[:, :, None] - boot[:, None, :]
    dlo, dhi = np.quantile(D, qa, axis=0), np.quantile(D, qb, axis=0)
    return RankIntervals(ranks=point, lo=lo, hi=hi, diff_lo=dlo, diff_hi=dhi, level=level, n_boot=n_boot, seed=seed,
                         scheme=scheme, n=n, k=k, R=R)
