"""Statistics against published reference values, independent scipy computations and hand-computed cases."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats as sps

from uavcore.records import RunRecord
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


def _exact_wilcoxon_p(d: np.ndarray) -> float:
    """Two-sided exact signed-rank p-value by counting, independent of scipy: the number of subsets of the
    ranks {1..n} with each rank sum (dynamic programming), p = 2 P(T <= min(W+, W-)) capped at 1."""
    d = d[d != 0]
    n = d.size
    ranks = np.argsort(np.argsort(np.abs(d))) + 1  # no ties in |d| for continuous data
    w_plus = int(ranks[d > 0].sum())
    t = min(w_plus, n * (n + 1) // 2 - w_plus)
    counts = [1] + [0] * (n * (n + 1) // 2)
    for k in range(1, n + 1):
        for w in range(len(counts) - 1, k - 1, -1):
            counts[w] += counts[w - k]
    return min(1.0, 2.0 * sum(counts[: t + 1]) / 2.0**n)


def test_exact_wilcoxon_oracle_matches_the_published_table() -> None:
    # the critical values of the two-sided test at alpha = 0.05 (e.g. Wilcoxon's table as in Siegel 1956):
    # n = 10: T <= 8 rejects; n = 20: T <= 52 rejects
    def p_of(n: int, t: int) -> float:
        d = -np.arange(1.0, n + 1)  # all negative: W+ = 0 ...
        pos = []
        for k in range(n, 0, -1):  # ... then flip ranks to positive until W+ = t
            if sum(pos) + k <= t:
                pos.append(k)
        d[[k - 1 for k in pos]] *= -1
        assert sum(pos) == t
        return _exact_wilcoxon_p(d)

    assert p_of(10, 8) <= 0.05 < p_of(10, 9)
    assert p_of(20, 52) <= 0.05 < p_of(20, 53)
    assert p_of(4, 0) == pytest.approx(0.125)  # the smallest p of 4 pairs


def test_wilcoxon_vs_best_against_an_exact_oracle_and_holm() -> None:
    rng = np.random.default_rng(3)
    base = rng.uniform(100, 200, size=(30, 1))
    F = base + rng.normal(0, 5, size=(30, 4)) + np.array([0.0, 3.0, 8.0, 0.5])
    rows = wilcoxon_vs_best(F)
    best = int(np.argmin(sps.rankdata(F, axis=1).mean(axis=0)))
    assert all(r.best == best for r in rows) and [r.method for r in rows] == [j for j in range(4) if j != best]
    ps = [_exact_wilcoxon_p(F[:, r.method] - F[:, best]) for r in rows]
    np.testing.assert_allclose([r.pvalue for r in rows], ps, rtol=1e-9)
    # Holm by hand: sorted p times (m, m-1, ...), running max, capped at 1
    order = np.argsort(ps)
    adj = np.maximum.accumulate(np.minimum(1.0, np.array(ps)[order] * (len(ps) - np.arange(len(ps)))))
    expect = np.empty(len(ps))
    expect[order] = adj
    np.testing.assert_allclose([r.pvalue_holm for r in rows], expect)
    assert [r.reject for r in rows] == [bool(p <= 0.05) for p in expect]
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


def test_unanimous_ranks_do_not_report_an_infinite_f() -> None:
    F = np.array([[1.0, 2.0, 3.0], [1.5, 2.5, 3.5], [0.5, 0.7, 0.9], [4.0, 5.0, 6.0]])
    ft = friedman_test(F)
    assert ft.unanimous and np.isnan(ft.iman_davenport) and ft.statistic == pytest.approx(8.0)
    from uavcore.records import RunRecord
    from uavcore.stats import Results
    from uavcore.stats.tables import summary_table

    runs = [RunRecord(run_id=f"{m}{i}", source="sweep", instance_id=f"uav56-v1/{i:02d}", instance_digest="",
                      n_waypoints=5, budget=150, base_budget=10, optimizer=m, f=F[i, j], nfev=150,
                      config={"repeat": 0}, history=np.array([[150, F[i, j]]]))
            for i in range(4) for j, m in enumerate("ABC")]
    notes = " ".join(summary_table(Results(runs), 5, 10).notes)
    assert "F = inf" not in notes and "p = 0;" not in notes and "rank the methods identically" in notes
    assert "2/2^4 = 0.125" in notes  # 4 instances: no Wilcoxon test can reach alpha


def test_few_instances_note() -> None:
    from uavcore.stats.tables import few_instances_note

    assert "0.125" in few_instances_note(4, 0.05) and few_instances_note(6, 0.05) is None
    assert "0.0625" in few_instances_note(5, 0.05)


def test_nemenyi_critical_values_match_demsar_table() -> None:
    from uavcore.stats.anytime import cd_groups, critical_difference, nemenyi_q

    demsar_q005 = [1.960, 2.343, 2.569, 2.728, 2.850, 2.949, 3.031, 3.102, 3.164]  # Demsar 2006, Table 5a
    np.testing.assert_allclose([nemenyi_q(k) for k in range(2, 11)], demsar_q005, atol=1e-3)
    # Demsar's worked example: 4 methods on 14 data sets, CD = 2.569 * sqrt(4 * 5 / (6 * 14)) = 1.25
    assert critical_difference(4, 14) == pytest.approx(1.25, abs=5e-3)
    assert cd_groups([1.0, 1.5, 3.0, 3.2], 1.0) == [(0, 1), (2, 3)]
    assert cd_groups([1.0, 2.0, 3.0], 5.0) == [(0, 1, 2)]


def _hist_rec(m: str, inst: int, hist: list[tuple[int, float]]) -> RunRecord:
    h = np.array(hist, dtype=float)
    return RunRecord(run_id=f"{m}|{inst}", source="sweep", instance_id=f"uav56-v1/{inst:02d}", instance_digest="",
                     n_waypoints=1, budget=12, base_budget=4, optimizer=m, f=float(h[-1, 1]), nfev=12,
                     config={"repeat": 0}, history=h)


def test_anytime_views_on_a_tiny_record_set_computed_by_hand() -> None:
    """2 methods x 2 instances, budget 12, targets 1, 0.5, 0.1 (relative errors to the best final cost).

    f* = 100 on instance 0 (A's final), 40 on instance 1 (B's final). Relative errors of the improvements:
    A/0: t1 2.0, t4 0.5, t8 0     -> hits (tau 1, 0.5, 0.1) at 4, 4, 8
    B/0: t2 1.0, t6 0.2           -> 2, 6, never
    A/1: t1 0.25, t10 0.125       -> 1, 1, never
    B/1: t3 1.0, t5 0             -> 3, 5, 5
    ERT = (evaluations until the hit, or all 12) / hits: A: 5/2, 5/2, (8 + 12)/1; B: 5/2, 11/2, (12 + 5)/1.
    ECDF (6 pairs per method): A reaches 2 by t=1, 4 by t=4, 5 by t=8; B 1 by t=2, 2 by 3, 4 by 5, 5 by 6.
    """
    from uavcore.stats import Results
    from uavcore.stats.anytime import anytime_group, ecdf, ert, hitting_times

    runs = [_hist_rec("A", 0, [(1, 300.0), (4, 150.0), (8, 100.0)]), _hist_rec("B", 0, [(2, 200.0), (6, 120.0)]),
            _hist_rec("A", 1, [(1, 50.0), (10, 45.0)]), _hist_rec("B", 1, [(3, 80.0), (5, 40.0)])]
    g = anytime_group(Results(runs), 1, 4, targets=(1.0, 0.5, 0.1))
    assert g is not None and g.methods == ["A", "B"] and g.budget == 12 and g.grid.tolist() == list(range(1, 13))
    np.testing.assert_allclose(g.ert, [[2.5, 2.5, 20.0], [2.5, 5.5, 17.0]])
    assert g.successes.tolist() == [[2, 2, 1], [2, 2, 1]]
    at = {t: k for k, t in enumerate(g.grid.tolist())}
    assert [g.ecdf[0, at[t]] * 6 for t in (1, 3, 4, 8, 12)] == pytest.approx([2, 2, 4, 5, 5])
    assert [g.ecdf[1, at[t]] * 6 for t in (1, 2, 3, 5, 6, 12)] == pytest.approx([0, 1, 2, 4, 5, 5])
    # fixed budget: median over the two instances; infinite values (no evaluation yet) are kept, not dropped
    assert g.fb_median[0, at[4]] == pytest.approx((0.5 + 0.25) / 2) and g.fb_median[0, at[12]] == pytest.approx(0.0625)
    assert np.isinf(g.fb_median[1, at[1]]) and np.isinf(g.fb_median[1, at[2]])  # B/1 has no evaluation before t=3
    assert g.fb_inf[1, at[2]] == 0.5 and g.fb_median[1, at[12]] == pytest.approx(0.1)
    # the building blocks on their own
    assert hitting_times(np.array([[2, 200.0], [6, 120.0]]), 100.0, (1.0, 0.5, 0.1)).tolist() == [2, 6, np.inf]
    assert ert(np.array([[1.0, np.inf]]), np.array([12])).tolist() == [1.0, np.inf]
    assert ecdf(np.array([1.0, 5.0, np.inf]), np.array([1, 5, 12])).tolist() == pytest.approx([1 / 3, 2 / 3, 2 / 3])
