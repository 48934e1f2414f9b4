"""The study's statistics (docs/requirements.md: Benchmark), numpy + scipy only.

:mod:`uavcore.stats.core` works on a result matrix ``F[instances, methods]`` (lower is
better): relative errors, wins, Friedman ranks and test, Holm, Wilcoxon vs the best.
:mod:`uavcore.stats.tables` builds the study's tables from run records.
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
    "FriedmanResult", "Results", "Table", "WilcoxonRow", "as_matrix", "base_budget_of", "friedman_ranks",
    "friedman_test", "holm", "improvement_table", "mean_relative_error", "rank_matrix", "relative_error",
    "runtime_table", "summary_table", "variable_dimension_by_method", "variable_dimension_table",
    "wilcoxon_vs_best", "wins",
]
