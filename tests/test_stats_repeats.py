"""Friedman ranks, test, critical difference and bootstrap rank intervals with repeats (uavcore.stats.repeats)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy import stats as sps

from uavcore.stats.anytime import critical_difference
from uavcore.stats.core import friedman_ranks, friedman_test, rank_matrix
from uavcore.stats.repeats import (
    critical_difference_repeats,
    expanded_levels,
    friedman_ranks_repeats,
    friedman_test_repeats,
    rank_intervals,
    replicate_rank_matrix,
)


def _table(n: int = 9, k: int = 4, R: int = 3, seed: int = 5, ties: bool = False) -> np.ndarray:
    rng = np.random.default_rng(seed)
    Y = rng.normal(0, 1, (n, 1, 1)) + np.linspace(0, 1, k)[None, :, None] + rng.normal(0, 1, (n, k, R))
    if ties:
        Y = np.round(Y, 0)
        Y[0, 1, :] = np.inf  # failed runs rank last, tied with each other
    return Y


def test_one_run_is_todays_friedman_bit_for_bit() -> None:
    for ties in (False, True):
        F = _table(R=1, ties=ties)[:, :, 0]
        assert np.array_equal(replicate_rank_matrix(F[:, :, None]), rank_matrix(F))
        assert np.array_equal(friedman_ranks_repeats(F[:, :, None]), friedman_ranks(F))
        a, b = friedman_test_repeats(F[:, :, None]), friedman_test(F)
        assert (a.statistic, a.pvalue, a.iman_davenport) == (b.statistic, b.pvalue, b.iman_davenport)
        assert np.array_equal(a.ranks, b.ranks)
        assert critical_difference_repeats(4, 9, 1) == pytest.approx(critical_difference(4, 9), rel=1e-15)
        ref = sps.friedmanchisquare(*F.T)
        assert a.statistic == pytest.approx(ref.statistic, rel=1e-12) and a.pvalue == pytest.approx(ref.pvalue)


@pytest.mark.parametrize("ties", [False, True])
def test_ranks_against_rankdata_and_every_choice_of_one_run(ties: bool) -> None:
    """The rank with repeats is the mean, over every way of picking one run per method, of the
    one-run Friedman rank (computed here with scipy's rankdata on each choice)."""
    Y = _table(n=3, k=3, R=3, ties=ties)
    n, k, R = Y.shape
    want = np.zeros((n, k))
    for picks in itertools.product(range(R), repeat=k):
        F = Y[:, np.arange(k), list(picks)]
        want += sps.rankdata(F, axis=1)
    want /= R**k
    np.testing.assert_allclose(replicate_rank_matrix(Y), want, rtol=0, atol=1e-12)
    # and it is the joint ranking of all k R runs, averaged and mapped onto 1..k
    joint = sps.rankdata(Y.reshape(n, k * R), axis=1).reshape(n, k, R).mean(axis=2)
    np.testing.assert_allclose(replicate_rank_matrix(Y), (joint + (R - 1) / 2) / R, atol=1e-12)
    assert np.allclose(replicate_rank_matrix(Y).sum(axis=1), k * (k + 1) / 2)


def test_mack_skillings_statistic() -> None:
    """No ties: the textbook form 12 / (k (N + n)) sum S_j^2 - 3 (N + n); ties: the permutation variance."""
    Y = _table(n=8, k=4, R=3)
    n, k, R = Y.shape
    joint = sps.rankdata(Y.reshape(n, k * R), axis=1).reshape(n, k, R)
    S = joint.mean(axis=2).sum(axis=0)
    N = n * k * R
    ms = 12.0 / (k * (N + n)) * float(np.sum(S**2)) - 3.0 * (N + n)
    ft = friedman_test_repeats(Y)
    assert ft.statistic == pytest.approx(ms, rel=1e-12)
    assert ft.pvalue == pytest.approx(sps.chi2.sf(ms, k - 1), rel=1e-12)
    np.testing.assert_allclose(ft.ranks, friedman_ranks_repeats(Y), atol=1e-12)
    # with ties the statistic uses the variance of the midranks; it stays a chi-square-sized number
    Yt = _table(n=8, k=4, R=3, ties=True)
    assert 0 <= friedman_test_repeats(Yt).statistic < 100


def test_mack_skillings_level_under_the_null() -> None:
    """Under H0 (all methods alike) the test rejects at about its level (400 tables, 5 %)."""
    rng = np.random.default_rng(11)
    p = [friedman_test_repeats(rng.normal(0, 1, (10, 4, 3))).pvalue for _ in range(400)]
    assert 0.02 <= np.mean(np.array(p) <= 0.05) <= 0.09


def test_critical_difference_with_repeats() -> None:
    # Var(S_u - S_v) = k (N + n) / 6 without ties: CD on the 1..k scale
    k, n, R = 12, 56, 5
    q = critical_difference(k, 1) / math.sqrt(k * (k + 1) / 6.0)
    assert critical_difference_repeats(k, n, R) == pytest.approx(q * math.sqrt(k * (n * k * R + n) / 6.0) / (n * R))
    assert critical_difference_repeats(k, n, R) < critical_difference_repeats(k, n, 1)
    with pytest.raises(ValueError):
        critical_difference_repeats(3, 0, 2)


def test_intervals_are_deterministic_and_contain_the_estimate() -> None:
    Y = _table(n=12, k=4, R=3)
    for scheme in ("instances", "two-stage"):
        a = rank_intervals(Y, n_boot=300, seed=3, scheme=scheme)
        b = rank_intervals(Y, n_boot=300, seed=3, scheme=scheme)
        assert np.array_equal(a.lo, b.lo) and np.array_equal(a.hi, b.hi) and np.array_equal(a.diff_hi, b.diff_hi)
        assert np.all(a.lo <= a.ranks + 1e-12) and np.all(a.ranks <= a.hi + 1e-12)
        np.testing.assert_allclose(a.ranks, friedman_ranks_repeats(Y))
        assert np.allclose(np.diag(a.diff_lo), 0) and np.allclose(a.diff_lo, -a.diff_hi.T)
    c = rank_intervals(Y, n_boot=300, seed=4)
    assert not np.array_equal(c.lo, a.lo) or not np.array_equal(c.hi, a.hi)
    with pytest.raises(ValueError):
        rank_intervals(Y, scheme="seeds")


def test_two_stage_is_wider_and_resolved_pairs() -> None:
    # two methods far apart, two alike
    rng = np.random.default_rng(2)
    Y = np.array([0.0, 0.0, 3.0])[None, :, None] + rng.normal(0, 1, (20, 3, 4))
    one = rank_intervals(Y, n_boot=1000, seed=0, scheme="instances")
    two = rank_intervals(Y, n_boot=1000, seed=0, scheme="two-stage")
    assert np.all((two.hi - two.lo) >= (one.hi - one.lo) - 0.02)
    assert set(one.resolved_pairs()) == {(0, 2), (1, 2)} or set(one.resolved_pairs()) == {(1, 2), (0, 2)}


def test_expanded_levels() -> None:
    """Hesterberg's expanded percentile interval: z' = sqrt(n / (n - 1)) t_{n-1}; plain percentiles otherwise."""
    a, b = expanded_levels(56)
    z = math.sqrt(56 / 55) * sps.t.ppf(0.975, 55)
    assert a == pytest.approx(sps.norm.cdf(-z)) and b == pytest.approx(1 - a) and 0.02 < a < 0.025
    assert expanded_levels(6)[0] < expanded_levels(20)[0] < expanded_levels(1000)[0] < 0.025
    Y = _table(n=12, k=4, R=3)
    wide, plain = rank_intervals(Y, n_boot=400, seed=1), rank_intervals(Y, n_boot=400, seed=1, expand=False)
    assert np.all(wide.lo <= plain.lo) and np.all(wide.hi >= plain.hi)
    boot_lo = plain.lo  # the plain interval is the 2.5 % .. 97.5 % quantiles of the same resamples
    assert np.all(boot_lo <= plain.ranks)
    with pytest.raises(ValueError):
        rank_intervals(Y[:1])


def _true_ranks(mu: np.ndarray, s_inst: float, s_run: float) -> np.ndarray:
    """Expected one-run rank with Y = a_i + mu_j + b_ij + e_ijr (normal b, e): 1 + sum_l P(Y_l < Y_j)."""
    d = mu[:, None] - mu[None, :]
    P = sps.norm.cdf(d / math.sqrt(2 * s_inst**2 + 2 * s_run**2))
    np.fill_diagonal(P, 0.0)
    return 1.0 + P.sum(axis=1)


def _coverage(scheme: str, tables: int, s_inst: float, s_run: float, n: int = 28, k: int = 5, R: int = 3,
              n_boot: int = 400) -> float:
    rng = np.random.default_rng(2026)
    mu = np.linspace(0.0, 1.5, k)
    truth = _true_ranks(mu, s_inst, s_run)
    hits = 0
    for t in range(tables):
        Y = (rng.normal(0, 3, (n, 1, 1)) + mu[None, :, None] + rng.normal(0, s_inst, (n, k, 1))
             + rng.normal(0, s_run, (n, k, R)))
        ri = rank_intervals(Y, n_boot=n_boot, seed=t, scheme=scheme)
        hits += int(np.sum((ri.lo <= truth) & (truth <= ri.hi)))
    return hits / (tables * k)


def test_coverage_fast_deterministic() -> None:
    """40 simulated tables x 5 methods (fixed seeds, so the number is fixed): the 95 % intervals
    contain the true mean rank about 95 % of the time. Band chosen wide for 200 correlated trials."""
    assert 0.88 <= _coverage("instances", 40, s_inst=0.7, s_run=0.7) <= 0.99


@pytest.mark.slow
@pytest.mark.parametrize(("s_inst", "s_run"), [(0.0, 1.0), (1.0, 0.5), (0.7, 0.7)])
def test_coverage_simulation(s_inst: float, s_run: float) -> None:
    """400 tables x 5 methods per setting: the (expanded percentile) instance bootstrap covers about
    95 %. The band 0.91 .. 0.98 is over 3 binomial standard errors from 0.945 even if the 5 methods
    of a table were fully correlated (400 trials), about 7 if independent (2000). The two-stage
    bootstrap covers at least as often (it counts the run-to-run spread twice)."""
    one = _coverage("instances", 400, s_inst, s_run)
    assert 0.91 <= one <= 0.98, one
    two = _coverage("two-stage", 200, s_inst, s_run)
    assert two >= one - 0.02, (one, two)
