"""The study's statistics (docs/requirements.md: Benchmark), numpy + scipy only.

:mod:`uavcore.stats.core` works on a result matrix ``F[instances, methods]`` (lower is
better): relative errors, wins, Friedman ranks and test, Holm, Wilcoxon vs the best.
:mod:`uavcore.stats.repeats` does the same for cells with several runs (ranks, test, CD, bootstrap
rank intervals); :mod:`uavcore.stats.tables` builds the study's tables from run records.
"""

from uavcore.stats.core import (
    FriedmanResult,
    WilcoxonRow,
    as_matrix,
    friedman_ranks,
    friedman_test,
    holm,
    mean_relative_error,
    rank_matrix,
    relative_error,
    wilcoxon_vs_best,
    wins,
)
from uavcore.stats.repeats import (
    RankIntervals,
    critical_difference_repeats,
    friedman_ranks_repeats,
    friedman_test_repeats,
    rank_intervals,
    replicate_rank_matrix,
)
from uavcore.stats.tables import (
    Results,
    Table,
    improvement_table,
    runtime_table,
    summary_table,
    variable_dimension_by_method,
    variable_dimension_table,
)
from uavcore.study.admission import base_budget_of

__all__ = [
    "FriedmanResult", "RankIntervals", "Results", "Table", "WilcoxonRow", "as_matrix", "base_budget_of",
    "critical_difference_repeats", "friedman_ranks", "friedman_ranks_repeats", "friedman_test",
    "friedman_test_repeats", "holm", "improvement_table", "mean_relative_error", "rank_intervals", "rank_matrix",
    "relative_error", "replicate_rank_matrix", "runtime_table", "summary_table", "variable_dimension_by_method",
    "variable_dimension_table", "wilcoxon_vs_best", "wins",
]
