"""Statistics against published reference values, independent scipy computations and hand-computed cases."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats as sps

from uavcore.stats import (
    friedman_ranks,
    friedman_test,
    holm,
    mean_relative_error,
    rank_matrix,
    relative_error,
    wilcoxon_vs_best,
    wins,
)

# Demšar (2006), "Statistical comparisons of classifiers over multiple data sets", Table 6:
# AUC of C4.5, C4.5+m, C4.5+cf, C4.5+m+cf on 14 data sets (as in scipy's test_stats.py).
DEMSAR = np.array([
    [0.763, 0.599, 0.954, 0.628, 0.882, 0.936, 0.661, 0.583, 0.775, 1.0, 0.94, 0.619, 0.972, 0.957],
    [0.768, 0.591, 0.971, 0.661, 0.888, 0.931, 0.668, 0.583, 0.838, 1.0, 0.962, 0.666, 0.981, 0.978],
    [0.771, 0.590, 0.968, 0.654, 0.886, 0.916, 0.609, 0.563, 0.866, 1.0, 0.965, 0.614, 0.9751, 0.946],
    [0.798, 0.569, 0.967, 0.657, 0.898, 0.931, 0.685, 0.625, 0.875, 1.0, 0.962, 0.669, 0.975, 0.970],
]).T  # instances x methods; higher AUC is better, so score -AUC (lower is better)


def test_demsar_friedman_reference() -> None:
    res = friedman_test(-DEMSAR)
    # scipy's reference (tie-corrected; Demšar reports 9.28 without the tie correction)
    assert res.statistic == pytest.approx(10.2283464566929, rel=1e-12)
    assert res.pvalue == pytest.approx(0.0167215803284414, rel=1e-10)
    # Demšar's average ranks: 3.143, 2.000, 2.893, 1.964
    np.testing.assert_allclose(res.ranks, [3.142857, 2.0, 2.892857, 1.964286], atol=1e-6)
    # without tie correction the statistic is Demšar's 9.28
    n, k = DEMSAR.shape
    R = res.ranks
    chi2_plain = 12 * n / (k * (k + 1)) * (np.sum(R**2) - k * (k + 1) ** 2 / 4)
    assert chi2_plain == pytest.approx(9.28, abs=0.005)
    # Iman-Davenport from the tie-corrected statistic
    assert res.iman_davenport == pytest.approx((n - 1) * res.statistic / (n * (k - 1) - res.statistic))


@pytest.mark.parametrize("seed", range(5))
def test_friedman_matches_scipy_with_ties(seed: int) -> None:
    rng = np.random.default_rng(seed)
    F = rng.integers(0, 5, size=(20, 6)).astype(float)  # many ties
    res = friedman_test(F)
    ref = sps.friedmanchisquare(*F.T)
    assert res.statistic == pytest.approx(ref.statistic, rel=1e-12)
    assert res.pvalue == pytest.approx(ref.pvalue, rel=1e-10)
    np.testing.assert_allclose(rank_matrix(F), sps.rankdata(F, axis=1))
    np.testing.assert_allclose(friedman_ranks(F), sps.rankdata(F, axis=1).mean(axis=0))


def test_friedman_rejects_too_few_methods() -> None:
    with pytest.raises(ValueError, match="3 methods"):
        friedman_test(np.ones((5, 2)))


def test_holm_hand_computed() -> None:
    # m = 4: sorted p = 0.01, 0.02, 0.03, 0.5 -> 4*0.01, 3*0.02, 2*0.03, 1*0.5 = 0.04, 0.06, 0.06, 0.5
    p = [0.03, 0.5, 0.01, 0.02]
    np.testing.assert_allclose(holm(p), [0.06, 0.5, 0.04, 0.06])
    # monotonicity: 0.04*3 = 0.12 would be < 0.2 from the first step -> max-accumulated to 0.2; capped at 1
    np.testing.assert_allclose(holm([0.1, 0.04, 0.9]), [0.2, 0.12, 0.9])
    np.testing.assert_allclose(holm([0.6, 0.7]), [1.0, 1.0])
    assert holm([]).size == 0
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        holm([0.1, 1.5])


def test_holm_rejections_at_alpha() -> None:
    # classic example: p = 0.01, 0.04, 0.03, 0.005 at alpha 0.05: sorted 0.005*4=0.02, 0.01*3=0.03,
    # 0.03*2=0.06 -> stop; reject the first two only
    adj = holm([0.01, 0.04, 0.03, 0.005])
    assert (adj <= 0.05).tolist() == [True, False, False, True]


def test_relative_error_and_wins() -> None:
    F = np.array([[2.0, 3.0, 2.0], [10.0, 5.0, 20.0], [0.0, 1.0, 0.5]])
    R = relative_error(F)
    np.testing.assert_allclose(R, [[0, 0.5, 0], [1.0, 0, 3.0], [0, 1.0, 0.5]])  # zero best: absolute error
    assert wins(F).tolist() == [2, 1, 1]  # ties both win
    np.testing.assert_allclose(mean_relative_error(F), [1 / 3, 0.5, 3.5 / 3])
    # an external reference best (e.g. best over all budgets)
    np.testing.assert_allclose(relative_error(F[:2], best=[1.0, 5.0])[0], [1.0, 2.0, 1.0])
    with pytest.raises(ValueError, match="exceed"):
        relative_error(F, best=[3.0, 5.0, 0.0])
    with pytest.raises(ValueError, match="NaN"):
        relative_error([[np.nan, 1.0]])
    # failed runs (inf) are worst and have infinite relative error
    G = np.array([[1.0, np.inf], [2.0, 1.0]])
    assert np.isinf(relative_error(G)[0, 1]) and wins(G).tolist() == [1, 1]


def test_wilcoxon_vs_best_matches_scipy_and_holm() -> None:
    rng = np.random.default_rng(3)
    base = rng.uniform(100, 200, size=(30, 1))
    F = base + rng.normal(0, 5, size=(30, 4)) + np.array([0.0, 3.0, 8.0, 0.5])
    rows = wilcoxon_vs_best(F)
    best = int(np.argmin(sps.rankdata(F, axis=1).mean(axis=0)))
    assert all(r.best == best for r in rows) and [r.method for r in rows] == [j for j in range(4) if j != best]
    ps = [sps.wilcoxon(F[:, r.method], F[:, best]).pvalue for r in rows]
    np.testing.assert_allclose([r.pvalue for r in rows], ps, rtol=1e-12)
    np.testing.assert_allclose([r.pvalue_holm for r in rows], holm(ps))
    assert [r.reject for r in rows] == [bool(p <= 0.05) for p in holm(ps)]
    for r in rows:
        d = F[:, r.method] - F[:, best]
        assert (r.better, r.worse, r.ties) == (int((d < 0).sum()), int((d > 0).sum()), int((d == 0).sum()))


def test_wilcoxon_identical_columns_and_failures() -> None:
    F = np.array([[1.0, 1.0, 2.0], [2.0, 2.0, 3.0], [3.0, 3.0, np.inf], [4.0, 4.0, 5.0]])
    rows = {r.method: r for r in wilcoxon_vs_best(F)}
    same = rows[1] if 1 in rows else rows[0]
    assert same.pvalue == 1.0 and same.ties == 4 and not same.reject
    worst = rows[2]
    assert worst.worse == 4 and 0 < worst.pvalue < 1
